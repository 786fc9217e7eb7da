"""The fastest gaits: the friction bound, the minimum-time law, periodic gaits, gait files,
the optimiser, and the shipped optimised gaits in physics."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from controllers.gait.bound import (
    LumpedChain,
    first_moment_range,
    min_time_s,
    min_time_stage,
    straight_speed_bound,
)
from controllers.gait.catalogue import GAITS
from controllers.gait.periodic import PeriodicGait, Phase
from controllers.gait.stages import ChainState
from controllers.gait.templates import SHIPPED, TEMPLATES, gait_from_description
from controllers.paper.angle_laws import bang_bang
from crawler_env.model.params import RobotParams, load_robot_file
from crawler_env.runs.crawl import gait_settings, run_gait
from crawler_env.runs.gait_file import (
    GaitFile,
    gait_file_from_dict,
    read_gait_file,
    run_gait_file,
    write_gait_file,
)

X, F = True, False
SLIP_BOUND = 0.005


def _chain(**kw) -> LumpedChain:
    base = dict(
        mass_kg=(0.25, 0.35, 0.35, 0.15),
        load_n=(2.7, 2.7, 2.7, 2.7),
        f_max=0.6,
        f_min=0.1,
        l_min_m=(0.15,) * 3,
        l_max_m=(0.25,) * 3,
    )
    base.update(kw)
    return LumpedChain(**base)


# --- the bound's derivation on closed-form cases --------------------------------------------------


def test_min_time_is_the_bang_bang_time_of_a_double_integrator():
    # Y'' = A1 up to the switch, -A2 after: rest to rest over dY in T = sqrt(2 dY (1/A1 + 1/A2))
    dy, a1, a2 = 0.15, 0.8, 2.4
    t = min_time_s(dy, a1, a2)
    t1 = t * a2 / (a1 + a2)
    v = a1 * t1
    assert v - a2 * (t - t1) == pytest.approx(0.0, abs=1e-12)  # at rest at the end
    assert 0.5 * a1 * t1**2 + v * (t - t1) - 0.5 * a2 * (t - t1) ** 2 == pytest.approx(dy)


def test_bang_bang_law_has_its_accelerations_and_ends_at_rest():
    share = 0.7
    tau = np.linspace(0.0, 1.0, 2001)
    s = bang_bang(tau, share)
    assert s[0] == 0.0 and s[-1] == pytest.approx(1.0)
    assert np.all(np.diff(s) >= -1e-15)
    acc = np.gradient(np.gradient(s, tau), tau)
    assert acc[200] == pytest.approx(2.0 / share, rel=1e-3)
    assert acc[1800] == pytest.approx(-2.0 / (1.0 - share), rel=1e-3)


def test_min_time_stage_with_one_fixed_support_is_the_closed_form():
    c = _chain()
    d = (0.0, 0.1, 0.2, 0.3)  # the reach: O1 fixed, every link from l_min to l_max
    t, share = min_time_stage(c, (X, F, F, F), d, 1.0)
    y = 0.35 * 0.1 + 0.35 * 0.2 + 0.15 * 0.3
    a1, a2 = 0.6 * 2.7 - 0.1 * 8.1, 0.6 * 2.7 + 0.1 * 8.1
    assert t == pytest.approx(math.sqrt(2 * y * (1 / a1 + 1 / a2)))
    assert share == pytest.approx(a2 / (a1 + a2))


def test_min_time_stage_refuses_a_support_that_cannot_hold_the_drag():
    with pytest.raises(ValueError, match="cannot hold the drag"):
        min_time_stage(_chain(f_max=0.2), (X, F, F, F), (0, 0.1, 0.1, 0.1), 1.0)


def test_first_moment_range_is_the_strokes_weighted_by_what_they_move():
    c = _chain()
    # O1 fixed: link i moves every support ahead of it by its stroke
    assert first_moment_range(c, (X, F, F, F)) == pytest.approx(
        0.1 * (0.35 + 0.35 + 0.15) + 0.1 * (0.35 + 0.15) + 0.1 * 0.15
    )
    # O1 and O3 fixed: only O2 inside the span (by the smaller stroke) and O4 outside
    assert first_moment_range(c, (X, F, X, F)) == pytest.approx(0.1 * 0.35 + 0.1 * 0.15)
    # three fixed, O4 free: link 3's stroke times m4
    assert first_moment_range(c, (X, X, X, F)) == pytest.approx(0.1 * 0.15)


def test_speed_bound_is_the_best_pattern_of_the_closed_form():
    c = _chain()
    b = straight_speed_bound(c)
    m = sum(c.mass_kg)
    expected = max(math.sqrt(r["first_moment_kgm"] * r["force_n"]) / (2 * m) for r in b["patterns"])
    assert b["speed_m_s"] == pytest.approx(expected)
    assert len(b["patterns"]) == 14  # every pattern of one to three fixed supports
    # the head fixed moves the most first moment (the heavy tail end travels 3 strokes)
    assert b["pattern"] == [False, False, False, True]
    y = 0.1 * (0.25 + 0.35 + 0.35) + 0.1 * (0.25 + 0.35) + 0.1 * 0.25
    a = 0.6 * 2.7 + 0.1 * 8.1
    assert b["speed_m_s"] == pytest.approx(math.sqrt(y * a) / (2 * m))


def test_speed_bound_grows_with_friction_and_shrinks_with_mass():
    b = straight_speed_bound(_chain())["speed_m_s"]
    assert straight_speed_bound(_chain(f_max=0.8))["speed_m_s"] > b
    heavy = (0.5, 0.7, 0.7, 0.3)
    # twice the masses and their loads: the same friction per mass, the same speed
    assert straight_speed_bound(_chain(mass_kg=heavy, load_n=(5.4,) * 4))[
        "speed_m_s"
    ] == pytest.approx(b)
    # twice the masses on the same loads: half the accelerations, 1/sqrt(2) of the speed
    assert straight_speed_bound(_chain(mass_kg=heavy))["speed_m_s"] == pytest.approx(
        b / math.sqrt(2)
    )


def test_no_gait_run_beats_the_bound():
    from crawler_env.cli.gait_bound_cmd import bound_report

    bound = bound_report(RobotParams())["speed_bound_body_lengths_per_s"]
    for name in ("inchworm", "inchworm-fast"):
        s = run_gait(name, cycles=3).summary()
        assert s["speed_body_lengths_per_s"] < bound


# --- periodic gaits ------------------------------------------------------------------------------


def _settings():
    return gait_settings(RobotParams(), 1.3, 0.2)


def test_a_periodic_inchworm_with_the_quintic_law_is_the_hand_written_one():
    t = TEMPLATES["inchworm-quintic"]
    gait_file = GaitFile("iq", RobotParams(), t.describe(t.defaults))
    mine = run_gait_file(gait_file, cycles=3).summary()
    theirs = run_gait("inchworm", cycles=3).summary()
    assert mine["displacement_m"] == pytest.approx(theirs["displacement_m"], rel=1e-9)
    assert mine["max_slip_fixed_rel"] == pytest.approx(theirs["max_slip_fixed_rel"], rel=1e-9)
    assert mine["sim_time_s"] == pytest.approx(theirs["sim_time_s"])


def test_a_cycle_that_starts_holding_a_span_sets_the_lengths_up_first_at_the_minimum_time():
    t = TEMPLATES["pairs"]
    gait = gait_from_description(t.describe(t.defaults), _settings(), 1)
    from controllers.gait.stages import ChainState

    mid = 0.5 * (np.asarray(_settings().l_min_m) + np.asarray(_settings().l_max_m))
    first = gait.stage(0, ChainState(np.zeros(2), mid, np.zeros(3)))
    assert first is not None and first.name == "set up"
    assert first.fixed == (True, False, False, False)
    assert first.l_target_m == pytest.approx(gait.lengths_m(gait.phases[-1]))
    assert 0.05 <= first.duration_s < 1.3 and first.settle_s == 0.0


def test_a_phase_that_changes_a_held_span_is_refused():
    with pytest.raises(ValueError, match="holds O1 and O3"):
        PeriodicGait(
            _settings(),
            (Phase((X, F, X, F), (1, 1, 1)), Phase((F, X, F, X), (0, 0, 0))),
        )


def test_the_backward_gait_mirrors_the_forward_one():
    t = TEMPLATES["inchworm"]
    d = t.describe(t.defaults)
    fwd = run_gait_file(GaitFile("f", RobotParams(), d), cycles=2)
    back = run_gait_file(GaitFile("b", RobotParams(), {**d, "direction": "backward"}), cycles=2)
    dx_f = fwd.pose[-1, 0] - fwd.pose[0, 0]
    dx_b = back.pose[-1, 0] - back.pose[0, 0]
    assert dx_f > 0.3 and dx_b < -0.3
    assert abs(dx_b) == pytest.approx(dx_f, rel=0.1)


def test_coast_and_lead_switch_the_pads_inside_a_stage():
    from controllers.gait.stages import Stage

    s = Stage(
        modes=(X, F, F, F),
        phi_target_rad=(0.0, 0.0, 0.0),
        duration_s=1.0,
        settle_s=0.2,
        coast_s=0.1,
        lead_s=0.05,
        next_fixed=(F, F, F, X),
    )
    assert s.friction_schedule() == [
        (0.0, (X, F, F, F)),
        (1.0, (F, F, F, F)),
        (1.1, (X, F, F, F)),
        (pytest.approx(1.25), (F, F, F, X)),
    ]
    with pytest.raises(ValueError, match="next_fixed"):
        Stage(modes=(X, F, F, F), phi_target_rad=(0.0, 0.0, 0.0), lead_s=0.1)


def test_a_coasting_stage_counts_no_slip_of_its_freed_supports():
    phases = (
        Phase((X, F, F, F), (1, 1, 1), law="min-time", friction_use=0.7, coast_s=0.2),
        Phase((F, F, F, X), (0, 0, 0), law="min-time", friction_use=0.7),
    )
    d = {"kind": "periodic", "phases": [_phase_dict(p) for p in phases]}
    r = run_gait_file(GaitFile("coast", RobotParams(), d), cycles=2)
    assert r.stopped is None
    # during the coast every pad is free and the chain glides: O1, fixed before and after,
    # moves by more than its stage's slip, which counts only the steps it was fixed
    coasting = np.flatnonzero(r.fixed.sum(axis=1) == 0)
    runs = np.split(coasting, np.flatnonzero(np.diff(coasting) > 1) + 1)
    assert len(runs) == 2  # one coast in each cycle's reach
    l0 = float(np.mean(RobotParams().l0_m))
    for run in runs:
        glide = float(np.hypot(*(r.supports_m[run[-1], 0] - r.supports_m[run[0] - 1, 0]))) / l0
        stage = r.stages[int(r.stage_of_step[run[0]])]
        assert glide > 0.002 and stage.max_slip_fixed_rel < 0.5 * glide


def _phase_dict(p: Phase) -> dict:
    import dataclasses

    d = dataclasses.asdict(p)
    d["fixed"], d["lengths"] = list(p.fixed), list(p.lengths)
    return d


# --- gait files ----------------------------------------------------------------------------------


def _file_dict() -> dict:
    t = TEMPLATES["inchworm"]
    return GaitFile("test-gait", RobotParams(), t.describe(t.defaults), {"note": 1}).to_dict()


def test_gait_file_round_trip(tmp_path):
    d = _file_dict()
    path = write_gait_file(gait_file_from_dict(d), tmp_path / "g.json")
    back = read_gait_file(path)
    assert back.to_dict() == d
    a = run_gait_file(back, cycles=2).summary()
    b = run_gait_file(gait_file_from_dict(d), cycles=2).summary()
    assert a["displacement_m"] == b["displacement_m"]  # deterministic


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda d: d.pop("gait"), "missing field 'gait'"),
        (lambda d: d.update(colour="red"), "unknown field 'colour'"),
        (lambda d: d["gait"]["phases"][0].pop("law"), "phase 0: missing field 'law'"),
        (lambda d: d["gait"]["phases"][0].update(speed=1), "phase 0: unknown field 'speed'"),
        (
            lambda d: d["gait"]["phases"][1].update(law="quintic", duration_s=-1.0),
            r"phase 1: duration_s.*-1",
        ),
        (
            lambda d: d["gait"]["phases"][1].update(law="quintic", duration_s=float("nan")),
            "phase 1: duration_s",
        ),
        (lambda d: d["gait"]["phases"][0].update(lengths=[1.2, 1, 1]), r"lengths\[0\]"),
        (lambda d: d["gait"]["phases"][0].update(settle_s=float("inf")), "settle_s"),
        (lambda d: d["robot"].update(f_max=-1), "f_max"),
        (lambda d: d["robot"].update(wings=2), "unknown field 'wings'"),
        (lambda d: d.update(version=7), "version 7"),
    ],
)
def test_a_bad_gait_file_is_refused_in_one_line(change, match):
    d = _file_dict()
    change(d)
    with pytest.raises(ValueError, match=match) as info:
        gait_file_from_dict(d)
    assert "\n" not in str(info.value)


def test_a_gait_file_for_another_robot_is_refused():
    gf = gait_file_from_dict(_file_dict())
    with pytest.raises(ValueError, match=r"made for f_max = 0\.6, the run.s robot has 0\.4"):
        run_gait_file(gf, robot=RobotParams(f_max=0.4))


def test_crawl_refuses_a_bad_gait_file_with_exit_code_2_and_writes_nothing(tmp_path, capsys):
    from crawler_env.cli import main

    d = _file_dict()
    d["gait"]["phases"][0]["lengths"] = [0.5, 0.5, 2.0]
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(d))
    out = tmp_path / "out"
    assert main(["crawl", "--gait-file", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "lengths[2]" in err[0]
    assert not out.exists()


def test_crawl_refuses_stage_times_beside_a_gait_file(tmp_path, capsys):
    from crawler_env.cli import main

    path = write_gait_file(gait_file_from_dict(_file_dict()), tmp_path / "g.json")
    out = tmp_path / "out"
    argv = ["crawl", "--gait-file", str(path), "--settle", "0.1", "--out", str(out)]
    assert main(argv) == 2
    assert "do not go with --gait-file" in capsys.readouterr().err
    assert not out.exists()


def test_robot_file_json_and_toml(tmp_path):
    (tmp_path / "r.toml").write_text("f_max = 0.4\nlink_mass_kg = [0.6, 0.6, 0.6]\n")
    (tmp_path / "r.json").write_text('{"f_max": 0.4, "link_mass_kg": [0.6, 0.6, 0.6]}')
    a, b = load_robot_file(tmp_path / "r.toml"), load_robot_file(tmp_path / "r.json")
    assert a == b and a.f_max == 0.4 and a.link_mass_kg == (0.6, 0.6, 0.6)
    (tmp_path / "bad.toml").write_text("legs = 6\n")
    with pytest.raises(ValueError, match="unknown field 'legs'"):
        load_robot_file(tmp_path / "bad.toml")


def test_a_description_names_an_unknown_kind():
    with pytest.raises(ValueError, match=r"gait\.kind"):
        gait_from_description({"kind": "hop"}, _settings(), 1)


# --- the optimiser and the shipped gaits --------------------------------------------------------


def test_optimize_smoke_finds_a_feasible_gait_that_meets_the_bound_again():
    from crawler_env.sweeps import optimize_gait as opt

    result = opt.optimize("inchworm", "speed", budget=12, seed=3)
    assert len(result.evaluations) >= 10 and not result.interrupted
    best = result.best
    assert best is not None and best.feasible
    assert best.measures["slip"] <= SLIP_BOUND
    gf = result.gait_file("smoke")
    assert gf is not None
    again = run_gait_file(gf, cycles=3).summary()  # the file runs as it was measured
    assert again["max_slip_fixed_rel"] == pytest.approx(best.measures["slip"], rel=1e-9)


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--objective", "turn-rate"], "does not fit the inchworm template"),
        (["--budget", "10", "--robust"], "below two candidates' evaluations (18"),
        (["--budget", "1"], "--budget=1 is outside"),
        (["--start", "missing.json"], "cannot read it"),
        (["--floor", "0.2"], "--robust-level and --floor go with --robust"),
        (["--robust", "--robust-level", "1.5"], "--robust-level=1.5 is outside"),
    ],
)
def test_optimize_gait_bad_options_are_one_line_exit_2_and_write_nothing(
    argv, words, tmp_path, capsys
):
    from crawler_env.cli import main

    out = tmp_path / "opt"
    assert main(["optimize-gait", "--gait", "inchworm", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err
    assert not out.exists()


def test_the_robust_set_is_the_nominal_plant_and_the_corners_on_an_uneven_floor():
    from crawler_env.sweeps.optimize_gait import robust_plants

    plants = robust_plants(0.3, 0.2)
    assert plants[0] is None and len(plants) == 9
    corners = {(p.f_max_scale[0], p.f_min_scale[0], p.link_mass_scale[0]) for p in plants[1:]}
    assert corners == {(a, b, c) for a in (0.7, 1.3) for b in (0.7, 1.3) for c in (0.7, 1.3)}
    assert all(p.floor_friction_rel == 0.2 and p.support_mass_scale[0] == p.link_mass_scale[0]
               for p in plants[1:])  # fmt: skip
    with pytest.raises(ValueError, match="robust level"):
        robust_plants(0.95)


def test_optimize_refuses_an_objective_its_template_cannot_serve():
    from crawler_env.sweeps import optimize_gait as opt

    with pytest.raises(ValueError, match="turn-rate"):
        opt.optimize("inchworm", "turn-rate", budget=10)


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_shipped_optimised_gaits_keep_the_slip_bound_in_physics(name):
    assert name in GAITS
    s = run_gait(name, cycles=3).summary()
    assert s["stopped"] is None
    assert s["max_slip_fixed_rel"] <= SLIP_BOUND
    if name.startswith("inchworm"):
        assert s["speed_body_lengths_per_s"] >= 0.25
    elif name.startswith("caterpillar"):
        assert s["speed_body_lengths_per_s"] >= 0.13
    else:
        rate = abs(s["heading_change_deg_per_cycle"]) * 3 / s["sim_time_s"]
        assert rate >= 15.0


@pytest.mark.slow
def test_the_robust_gait_keeps_its_speed_and_the_slip_bound_on_every_corner_and_floor():
    """``caterpillar-robust`` (two neighbouring supports fixed in every phase) on the nominal
    plant and the 8 corners ±30 % of f_max, f_min and the masses, each on the uneven floor
    of ±10 %: at least 90 % of its nominal speed and every fixed support within 1 % of l^0
    on each; ``inchworm-fast`` loses the slip bound there."""
    from controllers.gait.templates import SHIPPED_DIR
    from crawler_env.runs.gait_file import read_gait_file
    from crawler_env.sweeps.optimize_gait import Candidate, measure, robust_plants

    def on_plants(file: str) -> list[dict]:
        found = json.loads((SHIPPED_DIR / file).read_text())["found"]
        values = tuple(sorted(found["values"].items()))
        robot = read_gait_file(SHIPPED_DIR / file).robot
        return [
            measure(Candidate(found["template"], values, robot, plant))
            for plant in robust_plants(0.3, 0.1)
        ]

    robust = on_plants("caterpillar-robust.json")
    nominal = robust[0]["speed"]
    assert nominal >= 0.13 and robust[0]["slip"] <= SLIP_BOUND
    for m in robust:
        assert m["stopped"] is None
        assert m["speed"] >= 0.9 * nominal and m["slip"] <= 0.01, m
    assert max(m["slip"] for m in on_plants("inchworm-fast.json")) > 0.01


# --- minimum-time goal seeking ------------------------------------------------------------------


def test_goto_crawls_backward_to_a_goal_behind_and_in_less_time():
    goal = (-0.9, 0.3, 0.0)  # 1.6 BL behind, a little to the left, the same heading
    back = run_gait("goto", goal=goal, max_time_s=60.0)
    forward_only = run_gait("goto-forward", goal=goal, max_time_s=120.0)
    assert back.reached and forward_only.reached
    names = [s.name for s in back.stages]
    assert "pull back" in names and "pull ahead" not in names
    assert back.t_s[-1] < 0.6 * forward_only.t_s[-1]
    # the heading stays near its start: no half turn and back
    heading = np.degrees(np.unwrap(back.pose[:, 2]))
    assert np.max(np.abs(heading - heading[0])) < 45.0
    assert max(s.max_slip_fixed_rel for s in back.stages) <= 0.01


def test_goto_planned_crawls_backward_to_a_goal_behind_faster_than_the_rules():
    """The least-time planner as goto: the goal 1.6 BL behind is reached tail first, without
    a half turn, in less time than goto's rules take, every fixed support within 1 %."""
    from controllers.gait.lattice import plan
    from controllers.gait.planned_goto import PlannedGoto

    goal = (-0.9, 0.3, 0.0)
    made = {}

    def factory(settings, goal_in_frame):
        made["gait"] = PlannedGoto(settings, goal=goal_in_frame)
        return made["gait"]

    planned = run_gait("goto-planned", goal=goal, max_time_s=60.0, gait_factory=factory)
    rules = run_gait("goto", goal=goal, max_time_s=60.0)
    assert planned.reached and rules.reached
    names = [s.name for s in planned.stages]
    assert "pull back" in names and "pull ahead" not in names
    crawls = [p for p in made["gait"].primitives if p.kind == "crawl"]
    assert crawls and all(p.distance_m < 0 for p in crawls)  # tail first, every one
    assert made["gait"].primitives[-1].kind == "approach"
    heading = np.degrees(np.unwrap(planned.pose[:, 2]))
    assert np.max(np.abs(heading - heading[0])) < 45.0
    assert planned.t_s[-1] < rules.t_s[-1]
    assert max(s.max_slip_fixed_rel for s in planned.stages) <= 0.01
    # its first primitive is the plan's from the start
    gait = made["gait"]
    start = ChainState(np.zeros(2), np.asarray(RobotParams().l0_m), np.zeros(3))
    fresh = PlannedGoto(gait.settings, goal=(goal[0] + 0.3, goal[1], 0.0))
    first = fresh._next_primitive(start)
    assert first == plan(fresh._rules().error(start), fresh._costs, fresh.lattice).primitives[0]


def test_goto_planned_offers_a_smaller_step_for_a_refused_swing_and_gives_up_on_a_crawl():
    from controllers.gait.planned_goto import PlannedGoto
    from controllers.gait.primitives import Primitive

    settings = gait_settings(RobotParams(), 1.3, 0.2)
    start = ChainState(np.zeros(2), np.asarray(RobotParams().l0_m), np.zeros(3))
    gait = PlannedGoto(settings, goal=(0.3, 0.2, math.radians(40.0)))
    first = gait._start(Primitive("step", dpsi_rad=0.5), start)
    smaller = gait.instead_of(first, start, "motion impossible")
    assert smaller is not None and smaller.name.startswith("step")
    dx, dy, dpsi = gait._rules().error(start)
    assert gait.primitives[-1] == Primitive(
        "step", dx_m=0.25 * dx, dy_m=0.25 * dy, dpsi_rad=0.25 * dpsi
    )
    assert gait.instead_of(smaller, start, "motion impossible") is None  # refused twice
    crawl = gait._start(Primitive("crawl", distance_m=0.1), start)
    assert gait.instead_of(crawl, start, "motion impossible") is None


def test_goto_planned_least_time_is_below_every_run():
    from controllers.gait.planned_goto import PlannedGoto

    settings = gait_settings(RobotParams(), 1.3, 0.2)
    goal = (-0.9, 0.3, 0.0)
    least = PlannedGoto.least_time_s(settings, math.hypot(goal[0], goal[1]), 0.0)
    run = run_gait("goto-planned", goal=goal, max_time_s=60.0)
    assert 0.0 < least < run.t_s[-1]


def test_goto_chooses_the_direction_of_least_turning():
    from controllers.gait.catalogue import Goto

    half = 0.5 * math.pi
    # a goal ahead with the same heading: forward turns not at all, backward twice by 180°
    assert Goto.turning_rad(0.0, 0.0, True) == pytest.approx(0.0)
    assert Goto.turning_rad(0.0, 0.0, False) == pytest.approx(2 * math.pi)
    # a goal behind with the same heading: backward turns not at all
    assert Goto.turning_rad(math.pi, 0.0, False) == pytest.approx(0.0)
    assert Goto.turning_rad(math.pi, 0.0, True) == pytest.approx(2 * math.pi)
    # behind, heading a quarter turn: backward turns 90°, forward 180° and then 90°
    assert Goto.turning_rad(math.pi, half, False) == pytest.approx(half)
    assert Goto.turning_rad(math.pi, half, True) == pytest.approx(3 * half)


@pytest.mark.slow
def test_ctrl_c_keeps_the_best_gait_found_so_far(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "opt"
    cmd = [sys.executable, "-m", "crawler_env.cli", "optimize-gait", "--gait", "inchworm"]
    proc = subprocess.Popen(
        [*cmd, "--budget", "400", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    time.sleep(15.0)  # the imports and a generation or two
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-2000:]
    assert "keeping the best gait found so far" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] and 0 < summary["evaluations"] < 400
    best = read_gait_file(out / "inchworm-opt.json")
    assert best.found["measured"]["slip"] <= SLIP_BOUND
