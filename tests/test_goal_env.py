"""The goal task as a goal-conditioned env: the GoalEnv contract, HER, the tolerance ladder."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import crawler_env
from crawler_env.envs.goal import TOLERANCES, CrawlerGoalDictEnv, goal_errors

LOOSE = "CrawlerGoalDictLoose-v0"
LADDER = {"CrawlerGoalDictLoose-v0": "loose", "CrawlerGoalDictMedium-v0": "medium"}
LADDER["CrawlerGoalDict-v0"] = "tight"


def _rollout(env: gym.Env, actions: np.ndarray, **reset):
    obs, _ = env.reset(**reset)
    seen, rewards, ended = [obs], [], []
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        seen.append(obs)
        rewards.append(reward)
        ended.append(terminated)
        assert info["reward_goal"] == reward and info["is_success"] == terminated
        if terminated or truncated:
            break
    return seen, np.array(rewards), ended


@pytest.mark.parametrize("reward_type", ["sparse", "dense"])
def test_compute_reward_is_vectorised_and_equals_the_steps_reward(reward_type):
    env = crawler_env.make(LOOSE, reward_type=reward_type)
    actions = np.random.default_rng(0).uniform(-1, 1, (40, 9)).astype(np.float32)
    seen, rewards, _ = _rollout(env, actions, seed=0)
    achieved = np.array([o["achieved_goal"] for o in seen[1:]])
    desired = np.array([o["desired_goal"] for o in seen[1:]])
    assert np.all(desired == desired[0])  # fixed within the episode
    batch = env.unwrapped.compute_reward(achieved, desired, [{}] * len(achieved))
    assert batch.shape == (len(rewards),) and np.array_equal(batch, rewards)
    if reward_type == "sparse":
        assert set(rewards) == {-1.0}  # the goal is 2 BL away
    else:
        assert np.allclose(rewards, -np.linalg.norm(achieved - desired, axis=1))
    two_axes = env.unwrapped.compute_reward(achieved[None], desired[None], None)
    assert np.array_equal(two_axes, rewards[None])
    assert not env.unwrapped.compute_truncated(achieved, desired, None).any()


def test_the_step_s_success_is_compute_terminated_on_goals_near_the_tolerance():
    """The step decides success on Python floats; on 2,000 pairs of goals drawn around the
    tolerance's edge (distance and heading) it agrees with the vectorised
    ``compute_terminated`` on every one."""
    env = crawler_env.make(LOOSE).unwrapped
    rng = np.random.default_rng(3)
    n = 2000
    desired = np.c_[rng.uniform(-2, 2, (n, 2)), np.zeros((n, 2))]
    g = rng.uniform(-np.pi, np.pi, n)
    desired[:, 2], desired[:, 3] = np.cos(g), np.sin(g)
    r = env.goal_tol_bl * rng.uniform(0.9, 1.1, n)
    a = rng.uniform(-np.pi, np.pi, n)
    h = g + env.goal_tol_heading_rad * rng.uniform(-1.1, 1.1, n)
    achieved = np.c_[desired[:, 0] + r * np.cos(a), desired[:, 1] + r * np.sin(a),
                     np.cos(h), np.sin(h)]  # fmt: skip
    batch = env.compute_terminated(achieved, desired, None)
    assert 0.2 < batch.mean() < 0.8  # both sides of the edge
    assert [env._reached(x, y) for x, y in zip(achieved, desired, strict=True)] == batch.tolist()


def test_the_goal_in_the_world_frame_is_the_pose_of_the_info():
    env = crawler_env.make(LOOSE)
    obs, info = env.reset(seed=2)
    bl = env.unwrapped.body_length_m
    gx, gy, gh_deg = info["goal"]
    assert np.allclose(obs["desired_goal"], [gx / bl, gy / bl, *_cos_sin(gh_deg)])
    obs, _, _, _, info = env.step(env.action_space.sample())
    x, y, h = info["x_m"], info["y_m"], info["heading_deg"]
    assert np.allclose(obs["achieved_goal"], [x / bl, y / bl, *_cos_sin(h)])
    distance, heading = goal_errors(obs["achieved_goal"], obs["desired_goal"])
    assert distance == pytest.approx(info["distance_to_goal_bl"])
    assert math.degrees(heading) == pytest.approx(info["heading_error_deg"])
    assert obs["observation"].shape == (35,)


def _cos_sin(heading_deg: float) -> tuple[float, float]:
    return math.cos(math.radians(heading_deg)), math.sin(math.radians(heading_deg))


def test_a_relabelled_goal_gets_the_reward_the_env_gives_for_that_goal():
    """Replaying an episode with one of its achieved goals as the goal: the observations are
    the same, and the env's rewards are ``compute_reward`` of the achieved goals against it."""
    env = crawler_env.make(LOOSE, reset_noise_scale=0.0)
    actions = np.random.default_rng(1).uniform(-1, 1, (60, 9)).astype(np.float32)
    seen, _, _ = _rollout(env, actions, seed=0, options={"goal": (1.2, 0.5, 90.0)})
    bl = env.unwrapped.body_length_m
    k = 50
    gx, gy, c, s = seen[k]["achieved_goal"]
    relabel = (gx * bl, gy * bl, math.degrees(math.atan2(s, c)))
    again, rewards, ended = _rollout(env, actions, seed=0, options={"goal": relabel})
    desired = again[0]["desired_goal"]
    assert np.allclose(desired, seen[k]["achieved_goal"], atol=1e-12)
    for a, b in zip(seen, again, strict=False):
        assert np.array_equal(a["observation"], b["observation"])
        assert np.array_equal(a["achieved_goal"], b["achieved_goal"])
    achieved = np.array([o["achieved_goal"] for o in again[1:]])
    relabelled = env.unwrapped.compute_reward(achieved, seen[k]["achieved_goal"], None)
    assert np.array_equal(relabelled, rewards)
    assert ended[-1] and rewards[-1] == 0.0 and len(rewards) <= k  # it ends on the goal


def test_the_ladder_registers_three_levels_and_crawler_goal_keeps_its_own():
    for env_id, level in LADDER.items():
        made = crawler_env.make(env_id)
        env = made.unwrapped
        tol_bl, tol_deg = TOLERANCES[level]
        assert (env.goal_tol_bl, math.degrees(env.goal_tol_heading_rad)) == pytest.approx(
            (tol_bl, tol_deg)
        )
        assert made.spec.max_episode_steps == 3000
    assert TOLERANCES["tight"] == (0.03, 3.0)
    old = crawler_env.make("CrawlerGoal-v0")
    assert old.observation_space.shape == (39,)
    assert (old.unwrapped.goal_tol_bl, old.unwrapped.config.goal_tol_heading_deg) == (0.03, 3.0)
    # an explicit tolerance replaces the level's; None keeps the config's
    mixed = CrawlerGoalDictEnv(tolerance="loose", goal_tol_heading_deg=5.0)
    assert (mixed.goal_tol_bl, mixed.config.goal_tol_heading_deg) == (0.30, 5.0)
    assert CrawlerGoalDictEnv(goal_tol_bl=0.2).config.goal_tol_bl == 0.2


@pytest.mark.parametrize(("env_id", "reached"), [(LOOSE, True), ("CrawlerGoalDict-v0", False)])
def test_a_goal_within_the_tolerance_ends_the_first_step_with_reward_0(env_id, reached):
    """Standing still 0.2 BL behind a goal 20° off: within the loose level, not the tight."""
    env = crawler_env.make(env_id, reset_noise_scale=0.0)
    bl = env.unwrapped.body_length_m
    env.reset(seed=0, options={"goal": (0.2 * bl, 0.0, 20.0)})
    _, reward, terminated, _, info = env.step(np.zeros(9, np.float32))
    assert (terminated, info["is_success"], reward) == (reached, reached, 0.0 if reached else -1.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"goal": (9.0, 0.0, 0.0)}, r"goal=\(9, 0\) is 15 BL from the start; allowed: within 3 BL"),
        ({"goal": (math.nan, 0.0, 0.0)}, r"goal=\(nan, 0.0, 0.0\) must be finite: .* 3 BL"),
        ({"goal": (0.1, 0.0, 400.0)}, r"heading_deg=400.0 is outside the allowed range"),
        ({"goal": "far"}, "goal must be 3 numbers"),
        ({"tolerance": "extreme"}, r"tolerance must be one of \['loose', 'medium', 'tight'\]"),
        ({"tolerance": 0.1}, r"tolerance must be one of .*, got 0.1"),
        ({"goal_tol_bl": math.nan}, r"goal_tol_bl=nan must be finite, in \(0, 3\]"),
        ({"goal_tol_heading_deg": math.inf}, r"goal_tol_heading_deg=inf must be finite"),
        ({"reward_type": "shaped"}, r"reward_type must be one of \['sparse', 'dense'\]"),
        ({"task": "forward"}, "takes no task argument, got 'forward'"),
    ],
)
def test_bad_arguments_are_one_clear_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        crawler_env.make("CrawlerGoalDict-v0", **kwargs)


def test_a_bad_reset_goal_or_goal_shape_is_one_clear_error():
    env = crawler_env.make("CrawlerGoalDict-v0")
    with pytest.raises(ValueError, match=r"must be finite: \(x_m, y_m\) within 3 BL"):
        env.reset(options={"goal": (0.0, math.inf, 0.0)})
    with pytest.raises(ValueError, match="allowed: within 3 BL"):
        env.reset(options={"goal": (5.0, 0.0, 0.0)})
    with pytest.raises(ValueError, match=r"4 entries on its last axis, got shape \(2, 3\)"):
        env.unwrapped.compute_reward(np.zeros((2, 3)), np.zeros((2, 3)), None)


def test_the_noisy_entries_are_where_the_locomotion_observation_has_them():
    """Sensor noise goes through ``observation_structure`` onto the 39-entry vector."""
    from crawler_env.envs.locomotion import CrawlerLocomotionEnv

    for key in ("l_rel", "phi", "theta"):
        assert (
            CrawlerGoalDictEnv.observation_structure[key]
            == CrawlerLocomotionEnv.observation_structure[key]
        )


@pytest.mark.slow
def test_sac_with_her_trains_a_few_hundred_steps_and_relabels_with_the_envs_reward():
    from stable_baselines3 import SAC, HerReplayBuffer

    env = crawler_env.make(LOOSE, episode_time_s=1.0)  # 50 steps an episode
    model = SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
        learning_starts=100,
        batch_size=64,
        policy_kwargs={"net_arch": [32, 32]},
        seed=0,
    )
    model.learn(total_timesteps=300)
    assert model.num_timesteps == 300
    batch = model.replay_buffer.sample(256)
    achieved = batch.next_observations["achieved_goal"].numpy()
    desired = batch.observations["desired_goal"].numpy()
    expected = env.unwrapped.compute_reward(achieved, desired, None)
    assert np.array_equal(batch.rewards.numpy().ravel(), expected.astype(np.float32))
    assert (expected == 0.0).any()  # some relabelled goals are reached
    action, _ = model.predict(env.reset(seed=0)[0], deterministic=True)
    assert action.shape == (9,)
