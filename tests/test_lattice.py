"""The lattice planner: least-time sequences of the gait library's primitives."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from controllers.gait.lattice import LatticeSettings, PrimitiveCosts, plan
from controllers.gait.primitives import Primitive
from crawler_env.model.params import RobotParams
from crawler_env.runs.crawl import gait_settings

BL = float(sum(RobotParams().l0_m))


@pytest.fixture(scope="module")
def costs() -> PrimitiveCosts:
    return PrimitiveCosts(gait_settings(RobotParams(), 1.3, 0.2))


def _move(e, p: Primitive):
    from controllers.gait.lattice import _move

    return _move(e, p.distance_m + p.dx_m, p.dy_m, p.dpsi_rad)


def test_a_goal_ahead_is_crawled_to_and_one_behind_crawled_back_to(costs):
    ahead = plan((1.5 * BL, 0.0, 0.0), costs)
    assert ahead.complete and ahead.primitives[-1].kind == "approach"
    assert all(p.kind == "crawl" and p.distance_m > 0 for p in ahead.primitives[:-1])
    behind = plan((-1.5 * BL, 0.0, 0.0), costs)
    assert all(p.kind == "crawl" and p.distance_m < 0 for p in behind.primitives[:-1])
    # the plan's time is the sum of its primitives' (the approach: two steps)
    near = LatticeSettings().near_bl * BL
    step = costs.duration_s(Primitive("step", dx_m=0.5 * near))
    total = sum(costs.duration_s(p) for p in ahead.primitives[:-1]) + 2 * step
    assert ahead.duration_s == pytest.approx(total)


def test_the_plan_lands_the_robot_in_the_approach_region(costs):
    for goal in [(0.9, 0.4, 0.5), (-0.7, 0.8, -2.0), (0.1, -1.1, 3.0)]:
        p = plan(goal, costs)
        e = goal
        for q in p.primitives[:-1]:
            e = _move(e, q)
        assert p.complete and math.hypot(e[0], e[1]) <= LatticeSettings().near_bl * BL + 1e-9


def test_the_plan_is_no_slower_than_any_short_sequence_of_its_primitives(costs):
    """A* with an admissible heuristic: against every sequence of up to three of the
    lattice's primitives that ends in the approach region, the plan is as fast or faster
    (within the lattice's rounding)."""
    lattice = LatticeSettings()
    goal = (0.05 * BL, 0.45 * BL, math.radians(30.0))
    best = plan(goal, costs, lattice)
    crawl = 0.4 * BL
    moves = [Primitive("crawl", distance_m=s * k * crawl) for k in (0.25, 0.5, 0.75, 1.0)
             for s in (1, -1)]  # fmt: skip
    moves += [Primitive("step", dpsi_rad=s * math.radians(d)) for d in (15, 30, 45)
              for s in (1, -1)]  # fmt: skip
    moves += [Primitive("step", dy_m=s * d * BL) for d in (0.1, 0.2) for s in (1, -1)]
    near = lattice.near_bl * BL
    step = costs.duration_s(Primitive("step", dx_m=0.5 * near))
    turn = costs.duration_s(Primitive("step", dpsi_rad=math.radians(lattice.approach_turn_deg)))
    for n in (1, 2, 3):
        for seq in itertools.product(moves, repeat=n):
            e = goal
            for q in seq:
                e = _move(e, q)
            if math.hypot(e[0], e[1]) > near:
                continue
            turns = max(0, math.ceil((abs(math.degrees(e[2])) - 45.0) / 45.0 - 1e-9))
            t = sum(costs.duration_s(q) for q in seq) + turns * turn + 2 * step
            assert best.duration_s <= t + 0.5, (seq, t, best)


def test_the_heuristic_s_rates_are_the_fastest_crawl_and_turn(costs):
    crawl = max(
        k * 0.4 * BL / costs.duration_s(Primitive("crawl", distance_m=k * 0.4 * BL))
        for k in (0.25, 0.5, 0.75, 1.0)
    )
    assert costs.crawl_speed_m_s == pytest.approx(crawl)
    # the minimum-time crawl is faster than the quintic's 2 stages of 1.5 s
    assert costs.crawl_speed_m_s > 0.4 * BL / 3.0
    assert 0.0 < costs.turn_rate_rad_s <= math.radians(45.0) / 2.6


def test_bad_input_is_refused_naming_the_value(costs):
    with pytest.raises(ValueError, match=r"dpsi_rad must be finite, got nan"):
        plan((0.1, 0.2, float("nan")), costs)
    with pytest.raises(ValueError, match="weight"):
        LatticeSettings(weight=0.5)
    with pytest.raises(ValueError, match=r"turns_deg\[0\]"):
        LatticeSettings(turns_deg=(120.0,))
    with pytest.raises(ValueError, match="crawl_shares needs at least one"):
        LatticeSettings(crawl_shares=())


def test_a_search_cut_short_still_gives_a_first_primitive(costs):
    p = plan((-1.2, 1.4, 2.5), costs, LatticeSettings(max_expansions=5))
    assert not p.complete and p.primitives and p.expansions == 5


@pytest.mark.slow
def test_the_planner_reaches_held_out_goals_faster_than_goto_within_the_slip_bound():
    """``stages-planned`` on 6 of the held-out goals of ``CrawlerGoal-v0``: every goal at the
    tight level, each episode's fixed-support slip within 1 % of l^0, and the mean time to
    goal below goto's on the same goals."""
    from crawler_env.runs.evaluate import evaluate_on

    def run(controller: str) -> dict:
        return evaluate_on("CrawlerGoal-v0", controller, episodes=6)["overall"]

    planned, goto = run("stages-planned"), run("gait")
    assert planned["success_rate"] == 1.0 and planned["max_slip_fixed_rel"] <= 0.01
    assert planned["time_to_goal_s"] < goto["time_to_goal_s"], (planned, goto)
    assert np.isfinite(planned["cost_of_transport"])
