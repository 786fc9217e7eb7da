"""CrawlerLocomotion-v0 and CrawlerGoal-v0: the agent switches the supports' friction."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common import env_checker as sb3_env_checker

from crawler_env import GOAL_ENV_ID, LOCOMOTION_ENV_ID, make
from crawler_env.envs.locomotion import FRICTION_THRESHOLD
from crawler_env.envs.wrappers import HybridAction
from crawler_env.model.physics import SupportMode

IDS = (LOCOMOTION_ENV_ID, GOAL_ENV_ID)
BL_M = 0.6


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_and_sb3_check_env_pass_without_warnings(env_id):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(gym.make(env_id).unwrapped, skip_render_check=True)
        sb3_env_checker.check_env(gym.make(env_id).unwrapped, warn=True)
    remarks = [str(w.message) for w in caught if "infinity" not in str(w.message)]
    assert not remarks, remarks


def _fixed(env) -> list[bool]:
    return [m is SupportMode.FIXED for m in env.unwrapped.support_modes]


def test_friction_commands_fix_the_supports_above_the_threshold():
    env = make(LOCOMOTION_ENV_ID)
    obs, _ = env.reset(seed=0)
    s = env.unwrapped.observation_structure
    assert _fixed(env) == [True] * 4 and obs[s["support_modes"]].tolist() == [1.0] * 4
    zero = np.zeros(5, np.float32)
    friction = np.float32([0.3, -0.2, FRICTION_THRESHOLD, 1.0])
    obs, *_, info = env.step(np.concatenate((zero, friction)))
    assert _fixed(env) == [True, False, False, True]  # 0 is not above the threshold
    assert obs[s["support_modes"]].tolist() == [1.0, 0.0, 0.0, 1.0]
    assert info["switches"] == 2
    u = env.unwrapped
    mu = u.model.geom_friction[u.idx.support_geoms, 0]
    np.testing.assert_array_equal(
        mu, [u.params.f_max, u.params.f_min, u.params.f_min, u.params.f_max]
    )
    assert obs[s["slip"]][1] == obs[s["slip"]][2] == 0.0  # free supports: no slip observed
    obs, *_, info = env.step(np.concatenate((zero, friction)))
    assert info["switches"] == 2  # the same commands switch nothing


def test_goal_is_observed_in_the_robots_frame():
    env = make(GOAL_ENV_ID)
    obs, info = env.reset(seed=0, options={"goal": (0.0, BL_M, 90.0)})
    g = obs[env.unwrapped.observation_structure["goal"]]
    np.testing.assert_allclose(g, [0.0, 1.0, 0.0, 1.0], atol=1e-9)  # heading 0: frames agree
    assert info["distance_to_goal_bl"] == pytest.approx(1.0)


@pytest.mark.parametrize(
    "options, words",
    [
        ({"goal": (10.0, 0.0, 0.0)}, "within 3 BL"),
        ({"goal": (0.1, math.nan, 0.0)}, "finite"),
        ({"goal": (0.1, 0.0, 720.0)}, "goal heading_deg"),
        ({"target": 1}, "unknown reset option"),
    ],
)
def test_bad_goals_and_options_are_named(options, words):
    env = make(GOAL_ENV_ID)
    with pytest.raises(ValueError, match=words):
        env.reset(seed=0, options=options)


def test_forward_task_takes_no_goal():
    with pytest.raises(ValueError, match="task='goal'"):
        make(LOCOMOTION_ENV_ID).reset(seed=0, options={"goal": (0.1, 0.0, 0.0)})


@pytest.mark.parametrize(
    "action, words",
    [
        (np.full(9, np.nan, np.float32), "finite"),
        (np.zeros(5, np.float32), "shape"),
    ],
)
def test_bad_actions_never_reach_the_simulation(action, words):
    env = make(LOCOMOTION_ENV_ID)
    env.reset(seed=0)
    qpos = env.unwrapped.data.qpos.copy()
    with pytest.raises(ValueError, match=words):
        env.step(action)
    np.testing.assert_array_equal(env.unwrapped.data.qpos, qpos)


@pytest.mark.parametrize("env_id", IDS)
def test_seeded_rollouts_are_bitwise_identical(env_id):
    def run() -> tuple[np.ndarray, list[float]]:
        env = make(env_id)
        env.action_space.seed(5)
        obs, _ = env.reset(seed=3)
        trace, rewards = [obs], []
        for _ in range(150):
            obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
            trace.append(obs)
            rewards.append(reward)
            if terminated or truncated:
                break
        return np.array(trace), rewards

    (a, ra), (b, rb) = run(), run()
    assert a.tobytes() == b.tobytes() and ra == rb


def test_goal_draws_follow_the_documented_distribution():
    env = make(GOAL_ENV_ID)
    r = []
    for seed in range(200):
        env.reset(seed=seed)
        gx, gy, _ = env.unwrapped.goal
        r.append(math.hypot(gx, gy) / BL_M)
    assert 0.25 <= min(r) and max(r) <= 3.0 and np.mean(r) == pytest.approx(1.625, abs=0.15)


def test_goal_spread_narrows_the_draw_and_one_is_the_documented_distribution():
    full, default = make(GOAL_ENV_ID, goal_spread=1.0), make(GOAL_ENV_ID)
    narrow = make(GOAL_ENV_ID, goal_spread=0.2)
    for seed in range(100):
        full.reset(seed=seed)
        default.reset(seed=seed)
        assert full.unwrapped.goal == default.unwrapped.goal  # bit for bit
        narrow.reset(seed=seed)
        gx, gy, heading_rad = narrow.unwrapped.goal
        assert 0.25 <= math.hypot(gx, gy) / BL_M <= 0.25 + 0.2 * 2.75 + 1e-12
        assert abs(math.atan2(gy, gx)) <= 0.2 * math.pi + 1e-12
        assert abs(heading_rad) <= 0.2 * math.pi + 1e-12
    for bad in (0.0, 1.5, math.nan):
        with pytest.raises(ValueError, match="goal_spread"):
            make(GOAL_ENV_ID, goal_spread=bad)


# --- the hybrid action --------------------------------------------------------------------------


def test_hybrid_action_drives_the_same_simulation_as_the_box():
    box = make(LOCOMOTION_ENV_ID)
    hybrid = HybridAction(make(LOCOMOTION_ENV_ID))
    assert isinstance(hybrid.action_space, gym.spaces.Dict)
    assert hybrid.action_space["supports"].n == 4
    a, _ = box.reset(seed=1)
    b, _ = hybrid.reset(seed=1)
    hybrid.action_space.seed(2)
    for _ in range(40):
        act = hybrid.action_space.sample()
        friction = np.where(act["supports"] == 1, 1.0, -1.0).astype(np.float32)
        a, *_ = box.step(np.concatenate((act["drives"], friction)))
        b, *_ = hybrid.step(act)
        assert a.tobytes() == b.tobytes()
    assert _fixed(hybrid) == [bool(x) for x in act["supports"]]


def test_hybrid_action_passes_check_env_and_refuses_bad_actions():
    env = HybridAction(make(LOCOMOTION_ENV_ID))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    # a wrapper is what is checked here: the checker's remark that it is one is expected
    expected = ("infinity", "different from the unwrapped")
    assert not [w for w in caught if not any(e in str(w.message) for e in expected)]
    env.reset(seed=0)
    for bad, words in (
        ({"drives": np.zeros(5)}, "keys"),
        ({"drives": np.zeros(4), "supports": np.zeros(4)}, "shape"),
        ({"drives": np.zeros(5), "supports": np.full(4, 2)}, "0 \\(free\\)"),
    ):
        with pytest.raises(ValueError, match=words):
            env.step(bad)
    with pytest.raises(ValueError, match="CrawlerLocomotion"):
        HybridAction(make("CrawlerReconfigure-v1"))


# --- the gait block against the RL policy ---------------------------------------------------------


@pytest.mark.slow
def test_gait_block_forward_episode_measures_what_crawl_measures():
    from crawler_env.control.gait_controller import STRAIGHT_GAIT
    from crawler_env.runs import locomotion_eval as le
    from crawler_env.runs.crawl import run_gait

    gait = le.run_job(le.LocomotionJob("gait", LOCOMOTION_ENV_ID, None))
    crawl = run_gait(STRAIGHT_GAIT, cycles=12).summary()  # about the env's 20 s
    # one switch cycle of the inchworm's O1 is one gait cycle
    assert gait.bl_per_switch_cycle == pytest.approx(crawl["body_lengths_per_cycle"], rel=0.1)
    assert gait.speed_bl_per_s == pytest.approx(crawl["speed_body_lengths_per_s"], rel=0.05)
    assert gait.max_slip_fixed_rel <= 0.005 and gait.time_s == pytest.approx(20.0)


@pytest.mark.slow
def test_the_optimised_gait_block_crawls_faster_than_the_shipped_policy():
    from crawler_env.runs import locomotion_eval as le

    rl = le.run_job(le.LocomotionJob("rl", LOCOMOTION_ENV_ID, None))
    gait = le.run_job(le.LocomotionJob("gait", LOCOMOTION_ENV_ID, None))
    assert gait.speed_bl_per_s >= 0.25 > rl.speed_bl_per_s > 0.2
    assert gait.max_slip_fixed_rel <= 0.005
    assert rl.switch_cycles > 5 and rl.max_slip_fixed_rel <= 0.01


def test_held_out_goals_are_seeded_and_in_range():
    from crawler_env.runs import locomotion_eval as le

    a, b = le.held_out_goals(50), le.held_out_goals(50)
    assert a == b and a != le.held_out_goals(50, seed=1)
    r = [math.hypot(x, y) / BL_M for x, y, _ in a]
    assert 0.25 <= min(r) and max(r) <= 3.0
    grid = le.map_goals()
    assert grid and all(0.25 <= math.hypot(x, y) / BL_M <= 3.0 and h == 0 for x, y, h in grid)


def test_compare_gaits_writes_table_json_maps_and_patterns(tmp_path, cli_with, capsys):
    import json

    main = cli_with("compare_gaits_cmd")
    assert (
        main(
            [
                "compare-gaits",
                "--controllers",
                "gait",
                "--goals",
                "2",
                "--map-step",
                "3",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    data = json.loads((tmp_path / "compare_gaits.json").read_text())
    s = data["summaries"]["gait"]
    assert s["goal"]["episodes"] == 2 and s["goal"]["success_rate"] == 1.0
    assert s["forward"]["speed_bl_per_s"] > 0.15
    assert "| gait | forward (20 s) |" in (tmp_path / "compare_gaits.md").read_text()
    for png in ("goal_success_maps.png", "support_patterns.png"):
        assert (tmp_path / png).read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "gait_forward.rrd").stat().st_size > 0


def test_compare_gaits_refuses_controllers_of_the_other_task(tmp_path, cli_with, capsys):
    main = cli_with("compare_gaits_cmd")
    assert main(["compare-gaits", "--controllers", "analytic", "--out", str(tmp_path / "o")]) == 2
    assert "allowed: ['rl', 'gait', 'c-gait', 'c-gait-float']" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


# --- training on the locomotion env ------------------------------------------------------------


@pytest.mark.slow
def test_training_on_the_locomotion_env_records_it_loads_and_resumes(tmp_path, tiny_train):
    import json

    from crawler_env.control.rl_policy import load_policy
    from crawler_env.rl.train import TrainArgs, latest_checkpoint, train

    tiny = tiny_train(env=LOCOMOTION_ENV_ID, checkpoint_freq=256, net_arch=(16, 16), seed=4)
    run = tmp_path / "run"
    train(TrainArgs(total_timesteps=256, run_dir=str(run), **tiny))
    config = json.loads((run / "config.json").read_text())
    assert config["env_id"] == LOCOMOTION_ENV_ID and config["action_size"] == 9
    assert config["robot_params"]["f_max"] == 0.6 and config["observation_size"] == 39
    policy = load_policy(run)
    assert policy.env_id == LOCOMOTION_ENV_ID
    action, _ = policy.predict(np.zeros(39))
    assert action.shape == (9,)
    last = latest_checkpoint(run)
    summary = train(TrainArgs(total_timesteps=512, run_dir=str(run), resume=str(last), **tiny))
    assert summary["num_timesteps"] >= 512 and summary["trained_steps"] == 256


@pytest.mark.slow
def test_warm_start_keeps_the_weights_and_re_estimates_only_the_goal_entries(tmp_path):
    import pickle
    import subprocess
    import sys
    from pathlib import Path

    from crawler_env.control.rl_policy import shipped_policy_dir

    root = Path(__file__).resolve().parents[1]
    source = shipped_policy_dir(LOCOMOTION_ENV_ID)
    proc = subprocess.run(
        [
            sys.executable,
            str(root / "scripts" / "warm_start.py"),
            str(source),
            "--env",
            GOAL_ENV_ID,
            "--out",
            str(tmp_path),
            "--steps",
            "300",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    (model,) = tmp_path.glob("warm_start_*_steps.zip")
    assert model.read_bytes() == (source / "model.zip").read_bytes()
    (stats_path,) = tmp_path.glob("warm_start_vecnormalize_*_steps.pkl")
    with open(stats_path, "rb") as fh:
        new = pickle.load(fh).obs_rms
    with open(source / "vecnormalize.pkl", "rb") as fh:
        old = pickle.load(fh).obs_rms
    goal = make(GOAL_ENV_ID).unwrapped.observation_structure["goal"]
    keep = np.ones(39, bool)
    keep[goal] = False
    np.testing.assert_array_equal(new.mean[keep], old.mean[keep])
    assert np.all(new.var[goal] > 0.1) and not np.allclose(new.var[goal], old.var[goal])
    assert "crawler train --env CrawlerGoal-v0 --resume" in proc.stdout
