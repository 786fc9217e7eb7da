"""The learner over the gait block's stages: the primitives, the stage env, its controller."""

from __future__ import annotations

import copy
import math
import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import crawler_env
from controllers.gait.bound import min_time_stage
from controllers.gait.catalogue import GaitSettings, MinTime, at_min_time
from controllers.gait.primitives import (
    ACTION_SIZE,
    CRAWL_FRICTION_USE,
    PRIMITIVES,
    STAGE_LAWS,
    Primitive,
    PrimitiveGait,
    PrimitiveScales,
    decode,
    encode,
)
from controllers.gait.stages import ChainState, body_pose
from crawler_env.control.registry import STAGES, STAGES_RESIDUAL, STAGES_RESIDUAL_PLANNED
from crawler_env.control.stage_env import HEADING_BL_PER_RAD, CrawlerStagesEnv, StageRewards
from crawler_env.model.lumped import lumped_chain
from crawler_env.model.params import RobotParams

BL = float(sum(RobotParams().l0_m))


def _settings(chain: bool = False) -> GaitSettings:
    p = RobotParams()
    return GaitSettings(
        l_min_m=p.l_min_m,
        l_max_m=p.l_max_m,
        body_length_m=BL,
        chain=lumped_chain(p) if chain else None,
    )


def _straight() -> ChainState:
    return ChainState(np.zeros(2), np.asarray(RobotParams().l0_m), np.zeros(3))


# --- the primitives (pure numpy) -----------------------------------------------------------------


@pytest.mark.parametrize(
    "primitive",
    [
        Primitive("crawl", distance_m=0.1),
        Primitive("crawl", distance_m=-0.2),
        Primitive("step", dx_m=0.05, dy_m=-0.1, dpsi_rad=math.radians(30.0)),
        Primitive("approach"),
    ],
)
def test_decode_inverts_encode(primitive):
    assert decode(encode(primitive, BL), BL) == pytest.approx(primitive)


@pytest.mark.parametrize(
    ("action", "match"),
    [
        (np.zeros(ACTION_SIZE + 1), r"has 6 entries"),
        (
            np.r_[np.zeros(ACTION_SIZE - 1), np.nan],
            r"action\[5\]=nan is outside the allowed range \[-1, 1\]",
        ),
        (
            np.r_[1.5, np.zeros(ACTION_SIZE - 1)],
            r"action\[0\]=1.5 is outside the allowed range \[-1, 1\]",
        ),
    ],
)
def test_a_stage_action_outside_its_bounds_is_refused_naming_it(action, match):
    with pytest.raises(ValueError, match=match):
        decode(action, BL)


def test_the_highest_score_picks_the_kind():
    for k, kind in enumerate(PRIMITIVES):
        a = np.zeros(ACTION_SIZE)
        a[k] = 0.5
        assert decode(a, BL).kind == kind


@pytest.mark.parametrize("distance_bl", [0.1, 0.3, -0.25])
def test_a_crawl_primitive_plans_the_distance_along_the_heading(distance_bl):
    """Reach, then pull from where the reach ends: the pose moves by the distance (the
    quasi-static kinematics), both stages on the line, the rear support fixed first."""
    gait = PrimitiveGait(_settings(), Primitive("crawl", distance_m=distance_bl * BL))
    start = _straight()
    first = gait.stage(0, start)
    assert first is not None
    assert first.fixed == (
        (True, False, False, False) if distance_bl > 0 else (False, False, False, True)
    )
    reached = _after(start, first)
    second = gait.stage(1, reached)
    assert second is not None and second.fixed == tuple(reversed(first.fixed))
    end = _after(reached, second)
    x0 = body_pose(start.points())[0]
    x1, y1, h1 = body_pose(end.points())
    assert x1 - x0 == pytest.approx(distance_bl * BL, abs=1e-9)
    assert (y1, h1) == pytest.approx((0.0, 0.0), abs=1e-12)
    assert gait.stage(2, end) is None


def _after(start: ChainState, stage) -> ChainState:
    """The chain at the stage's target with its anchored support held."""
    from controllers.paper.kinematics import chain_points

    pts = chain_points(np.zeros(2), np.asarray(stage.l_target_m), np.asarray(stage.phi_target_rad))
    a = stage.anchors[0] - 1
    o1 = start.points()[a] - pts[a]
    return ChainState(o1, np.asarray(stage.l_target_m), np.asarray(stage.phi_target_rad))


def test_a_stage_s_end_points_are_the_targets_it_was_built_from():
    gait = PrimitiveGait(_settings(), Primitive("step", dx_m=0.02, dy_m=0.03, dpsi_rad=0.4))
    start = _straight()
    swing = gait.stage(0, start)
    assert swing is not None
    end = swing.end_points(start)
    assert np.allclose(end[1:3], start.points()[1:3], atol=1e-12)  # O2, O3 held
    assert np.allclose(np.hypot(*np.diff(end, axis=0).T), swing.l_target_m, atol=1e-12)


def test_the_min_time_crawl_rides_the_cone_and_the_step_keeps_the_quintic():
    """``STAGE_LAWS["min-time"]``: each crawl stage lasts ``bound.min_time_stage``'s T for
    the supports' paths at ``CRAWL_FRICTION_USE`` of the cone (shorter than the gait
    block's 1.3 s); a step's swing keeps the gait block's law and time."""
    settings = _settings(chain=True)
    assert settings.chain is not None
    timing = STAGE_LAWS["min-time"]
    start = _straight()
    crawl = PrimitiveGait(settings, Primitive("crawl", distance_m=0.3 * BL), timing=timing)
    reach = crawl.stage(0, start)
    assert reach is not None
    moved = np.hypot(*(reach.end_points(start) - start.points()).T)
    t, _ = min_time_stage(settings.chain, reach.fixed, moved, CRAWL_FRICTION_USE)
    assert reach.duration_s == pytest.approx(t) and 0.3 < t < settings.stage_time_s
    assert callable(reach.law) and reach.law(np.array([1.0]))[0] == pytest.approx(1.0)
    pull = crawl.stage(1, _after(start, reach))
    assert pull is not None and pull.duration_s < settings.stage_time_s
    step = PrimitiveGait(settings, Primitive("step", dpsi_rad=0.3), timing=timing)
    swing = step.stage(0, start)
    assert swing is not None and swing.law == settings.law
    assert swing.duration_s == pytest.approx(settings.stage_time_s)


def test_the_min_time_law_needs_the_robot_s_masses():
    start = _straight()
    stage = PrimitiveGait(_settings(), Primitive("crawl", distance_m=0.1)).stage(0, start)
    assert stage is not None
    with pytest.raises(ValueError, match=r"masses \(GaitSettings.chain\)"):
        at_min_time(stage, start, _settings(), MinTime())
    with pytest.raises(ValueError, match="friction_use"):
        MinTime(friction_use=1.5)


def test_primitive_scales_are_validated():
    with pytest.raises(ValueError, match="turn_max_deg"):
        PrimitiveScales(turn_max_deg=120.0)


# --- the stage env in physics ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def env():
    e = crawler_env.make(STAGES)
    yield e
    e.close()


def _act(primitive: Primitive) -> np.ndarray:
    return encode(primitive, BL).astype(np.float32)


def test_one_step_is_one_crawl_cycle_in_physics_with_the_supports_held(env):
    obs, info0 = env.reset(seed=3, options={"goal": (1.5, 0.0, 0.0)})
    assert obs.shape == (11,) and info0["decisions"] == 0
    d = 0.3 * BL
    obs, reward, terminated, truncated, info = env.step(_act(Primitive("crawl", distance_m=d)))
    assert info["primitive"] == "crawl"
    assert info["stages"] == ["reach ahead", "pull ahead"]
    # the stages at their minimum time, well under the quintic's 2 · (1.3 + 0.2) s
    assert 2 * 0.3 < info["elapsed_s"] < 0.75 * 2 * (1.3 + 0.2)
    assert info["x_m"] - info0["x_m"] == pytest.approx(d, rel=0.05)
    assert info["max_slip_fixed_rel"] < 0.01
    assert not (terminated or truncated)
    r = StageRewards()
    before = info0["distance_to_goal_bl"] + HEADING_BL_PER_RAD * math.radians(
        info0["heading_error_deg"]
    )
    after = info["distance_to_goal_bl"] + HEADING_BL_PER_RAD * math.radians(
        info["heading_error_deg"]
    )
    want = (
        r.w_progress * (before - after)
        - r.w_time * info["elapsed_s"]
        - r.w_slip * info["max_slip_fixed_rel"]
    )
    assert reward == pytest.approx(want)
    # the observation: the goal in the robot's frame, nearer by the crawl
    assert obs[0] == pytest.approx((1.5 - info["x_m"]) / BL, abs=0.01)


def test_slip_within_slip_free_rel_costs_nothing_and_beyond_it_only_the_excess():
    """The reward's slip term is a hinge at ``slip_free_rel``: the same crawl, the same
    physics, rewards that differ by exactly the slip charged."""
    rewards = {}
    for free in (0.0, 0.1, None):
        e = crawler_env.make(
            "CrawlerStages-v1",
            **({} if free is None else {"slip_free_rel": free}),
        )
        e.reset(seed=3, options={"goal": (1.5, 0.0, 0.0)})
        _, rewards[free], *_, info = e.step(_act(Primitive("crawl", distance_m=0.3 * BL)))
        e.close()
    slip = info["max_slip_fixed_rel"]
    assert 0.0 < slip < 0.01
    assert rewards[None] == rewards[0.0]  # the default charges every slip
    assert rewards[0.1] - rewards[0.0] == pytest.approx(StageRewards().w_slip * slip)
    e = crawler_env.make("CrawlerStages-v1", slip_free_rel=slip / 2)
    e.reset(seed=3, options={"goal": (1.5, 0.0, 0.0)})
    _, half, *_ = e.step(_act(Primitive("crawl", distance_m=0.3 * BL)))
    e.close()
    assert half - rewards[0.0] == pytest.approx(StageRewards().w_slip * slip / 2)
    with pytest.raises(ValueError, match=r"slip_free_rel=0.5 is outside the allowed range"):
        StageRewards(slip_free_rel=0.5)


def test_v0_keeps_every_stage_at_the_quintic():
    """``CrawlerStages-v0`` (the version the first stage policies were trained on): one crawl
    is two stages of 1.3 s and 0.2 s of settle, the supports held."""
    e = crawler_env.make("CrawlerStages-v0")
    assert e.unwrapped.stage_law == "quintic"
    _, info0 = e.reset(seed=3, options={"goal": (1.5, 0.0, 0.0)})
    *_, info = e.step(_act(Primitive("crawl", distance_m=0.3 * BL)))
    assert info["elapsed_s"] == pytest.approx(2 * (1.3 + 0.2), abs=0.05)
    assert info["x_m"] - info0["x_m"] == pytest.approx(0.3 * BL, rel=0.05)
    assert info["max_slip_fixed_rel"] < 0.01
    e.close()


def test_a_backward_crawl_moves_the_robot_backward(env):
    _, info0 = env.reset(seed=3, options={"goal": (-1.0, 0.0, 0.0)})
    _, reward, *_, info = env.step(_act(Primitive("crawl", distance_m=-0.3 * BL)))
    assert info["stages"] == ["reach back", "pull back"]
    assert info["x_m"] - info0["x_m"] == pytest.approx(-0.3 * BL, rel=0.05)
    assert reward > 0  # progress towards the goal behind


def test_approach_reaches_a_near_goal_at_the_tight_tolerance_and_terminates(env):
    env.reset(seed=0, options={"goal": (0.06, 0.04, 10.0)})
    for _ in range(6):
        _, reward, terminated, truncated, info = env.step(_act(Primitive("approach")))
        if terminated:
            break
    assert terminated and info["is_success"] and not truncated
    assert info["distance_to_goal_bl"] <= 0.03 and info["heading_error_deg"] <= 3.0
    assert reward > StageRewards().w_success - 1.0


def test_a_refused_primitive_moves_nothing_and_costs_the_refusal(env, monkeypatch):
    """A first stage the message module refuses (its target leaves the drives' limits): no
    step is taken, and the reward is the refusal's cost alone."""
    import dataclasses

    original = PrimitiveGait._first

    def beyond_the_limits(self, start):
        stage = original(self, start)
        return dataclasses.replace(stage, l_target_m=(0.5, 0.5, 0.5))

    monkeypatch.setattr(PrimitiveGait, "_first", beyond_the_limits)
    _, info0 = env.reset(seed=0, options={"goal": (1.0, 0.0, 0.0)})
    _, reward, terminated, truncated, info = env.step(_act(Primitive("crawl", distance_m=0.1)))
    assert info["refused"] and info["stages"] == []
    assert info["elapsed_s"] == 0.0 and info["x_m"] == info0["x_m"]
    assert reward == pytest.approx(-StageRewards().w_refused)
    assert not (terminated or truncated)


def test_seeded_episodes_are_bitwise_identical():
    runs = []
    for _ in range(2):
        e = crawler_env.make(STAGES)
        obs, _ = e.reset(seed=11)
        rng = np.random.default_rng(5)
        trace = [obs]
        for _ in range(3):
            obs, r, *_ = e.step(rng.uniform(-1, 1, ACTION_SIZE).astype(np.float32))
            trace += [obs, np.array([r])]
        runs.append(np.concatenate(trace))
        e.close()
    assert np.array_equal(runs[0], runs[1])


@pytest.mark.slow
def test_the_stage_env_passes_check_env_and_pickles():
    e = gym.make(STAGES).unwrapped
    check_env(e, skip_render_check=True)
    for clone in (pickle.loads(pickle.dumps(e)), copy.deepcopy(e)):
        a, _ = e.reset(seed=1)
        b, _ = clone.reset(seed=1)
        assert np.array_equal(a, b)
        act = _act(Primitive("crawl", distance_m=0.1))
        assert np.array_equal(e.step(act)[0], clone.step(act)[0])


def test_bad_arguments_are_refused_naming_the_value():
    with pytest.raises(ValueError, match="tolerance"):
        CrawlerStagesEnv(tolerance="lax")
    with pytest.raises(ValueError, match="w_time"):
        CrawlerStagesEnv(w_time=-1.0)
    with pytest.raises(ValueError, match="stage_law"):
        CrawlerStagesEnv(stage_law="fast")
    e = CrawlerStagesEnv()
    e.reset(seed=0)
    with pytest.raises(ValueError, match=r"outside the allowed range \[-1, 1\]"):
        e.step(np.full(ACTION_SIZE, 2.0, np.float32))
    with pytest.raises(ValueError, match="goal"):
        e.reset(options={"goal": (9.0, 0.0, 0.0)})


def test_the_residual_env_at_zero_is_the_scripted_chooser():
    """``CrawlerStagesResidual-v1``: a zero action repeats the scripted chooser's choice,
    bitwise; a residual of +2 on another score picks that primitive instead."""
    from crawler_env.control.stage_env import RESIDUAL_SCALE, ScriptedChooser, residual_action

    residual, plain = crawler_env.make(STAGES_RESIDUAL), crawler_env.make(STAGES)
    chooser = ScriptedChooser()
    a, _ = residual.reset(seed=4)
    b, _ = plain.reset(seed=4)
    for _ in range(3):
        a, ra, *_ = residual.step(np.zeros(ACTION_SIZE, np.float32))
        b, rb, *_ = plain.step(chooser.predict(b)[0])
        assert np.array_equal(a, b) and ra == rb
    obs = np.array([2.0, 0.0, 1.0, 0.0, 0, 0, 0, 0, 0, 0, 0.0])  # far ahead: crawl
    assert decode(chooser.predict(obs)[0], BL).kind == "crawl"
    push = np.zeros(ACTION_SIZE)
    push[0], push[1] = -1.0, 1.0  # away from crawl, towards step
    assert RESIDUAL_SCALE[0] == 2.0
    assert decode(residual_action(chooser, obs, push), BL).kind == "step"


def test_the_planned_residual_env_at_zero_is_the_planner():
    """``CrawlerStagesResidualPlanned-v1``: a zero action runs the lattice planner's choice,
    bitwise as ``CrawlerStages-v1`` driven by ``PlannedChooser``; an unknown base is refused
    naming the allowed ones."""
    from controllers.gait.lattice import PrimitiveCosts
    from crawler_env.control.stage_env import PlannedChooser, base_chooser

    residual = crawler_env.make(STAGES_RESIDUAL_PLANNED)
    plain = crawler_env.make(STAGES)
    assert isinstance(residual.unwrapped.base, PlannedChooser)
    chooser = PlannedChooser(PrimitiveCosts(plain.unwrapped.runner.settings))
    a, _ = residual.reset(seed=4)
    b, _ = plain.reset(seed=4)
    for _ in range(2):
        a, ra, *_, ia = residual.step(np.zeros(ACTION_SIZE, np.float32))
        b, rb, *_, ib = plain.step(chooser.predict(b)[0])
        assert np.array_equal(a, b) and ra == rb and ia["primitive"] == ib["primitive"]
    with pytest.raises(
        ValueError, match=r"residual_base must be one of \['scripted', 'planned'\], got 'nearest'"
    ):
        base_chooser("nearest", residual.unwrapped.runner)
    with pytest.raises(ValueError, match="residual_base"):
        crawler_env.make(STAGES_RESIDUAL_PLANNED, residual_base="nearest")


def test_a_residual_reach_below_a_half_tunes_the_parameters_and_keeps_the_primitive():
    """``residual_reach``: the correction's reach; at 0.25 no action changes the chooser's
    primitive, and each parameter moves by at most a quarter of its range."""
    from crawler_env.control.stage_env import ScriptedChooser, residual_action
    from crawler_env.rl.train import TrainArgs, env_kwargs_of

    chooser = ScriptedChooser()
    obs = np.array([2.0, 0.0, 1.0, 0.0, 0, 0, 0, 0, 0, 0, 0.0])  # far ahead: crawl
    base = chooser.predict(obs)[0]
    rng = np.random.default_rng(0)
    for _ in range(200):
        a = rng.uniform(-1.0, 1.0, ACTION_SIZE)
        out = residual_action(chooser, obs, a, 0.25)
        assert decode(out, BL).kind == "crawl"
        assert np.all(np.abs(out[3:] - base[3:]) <= 0.25 + 1e-12)
    env = crawler_env.make(STAGES_RESIDUAL, residual_reach=0.25)
    assert env.unwrapped.residual_reach == 0.25
    env.close()
    with pytest.raises(
        ValueError, match=r"residual_reach=0.0 is outside the allowed range \(0, 1\]"
    ):
        crawler_env.make(STAGES_RESIDUAL, residual_reach=0.0)
    args = TrainArgs(algo="sac", env=STAGES_RESIDUAL, action_mode="absolute", residual_reach=0.5)
    assert env_kwargs_of(args)["residual_reach"] == 0.5
    with pytest.raises(ValueError, match="--residual-reach applies to the residual stage envs"):
        TrainArgs(algo="sac", env=STAGES, action_mode="absolute", residual_reach=0.5)


def test_a_residual_policy_starts_at_no_correction_and_pays_for_one():
    """``crawler train`` on the residual env zeroes the mean's last layer (the policy starts
    as the scripted chooser); the reward charges ``w_residual`` · mean(a²)."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from crawler_env.rl.train import TrainArgs, _model_and_normalized_env, make_env_fn

    args = TrainArgs(algo="sac", env=STAGES_RESIDUAL, action_mode="absolute", n_envs=1)
    venv = DummyVecEnv([make_env_fn(0, 0, {"action_mode": "absolute"}, args.env)])
    model, venv = _model_and_normalized_env(args, venv)
    action, _ = model.predict(venv.reset(), deterministic=True)
    assert np.array_equal(action, np.zeros((1, ACTION_SIZE), np.float32))
    a = crawler_env.make(STAGES_RESIDUAL, w_residual=0.0)
    b = crawler_env.make(STAGES_RESIDUAL, w_residual=2.0)
    nudge = np.full(ACTION_SIZE, 0.1, np.float32)
    ra = [e.reset(seed=2) and e.step(nudge)[1] for e in (a, b)]
    assert ra[0] - ra[1] == pytest.approx(2.0 * 0.01, rel=1e-6)
