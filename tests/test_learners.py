"""The learners that reach goals: SAC+HER through ``crawler train``, the stage learner, and
the comparison of every goal-reaching controller."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import crawler_env
from crawler_env.control.registry import STAGES
from crawler_env.control.stage_env import ScriptedChooser, StagePolicy
from crawler_env.envs.goal import CrawlerGoalDictEnv
from crawler_env.rl.train import TrainArgs, latest_checkpoint, train

LOOSE = "CrawlerGoalDictLoose-v0"
BL = 0.6


def _her_args(run_dir, **kw) -> TrainArgs:
    return TrainArgs(
        **{
            "algo": "sac",
            "env": LOOSE,
            "n_envs": 1,
            "n_processes": 1,
            "total_timesteps": 3100,
            "eval_freq": 0,
            "checkpoint_freq": 3050,
            "batch_size": 64,
            "net_arch": (32, 32),
            "buffer_size": 10_000,
            "run_dir": str(run_dir),
            "progress_bar": False,
            **kw,
        }
    )


@pytest.mark.slow
def test_crawler_train_runs_sac_with_her_on_the_dict_env_and_resumes(tmp_path):
    """HER's replay buffer and MultiInputPolicy from the Dict space; config.json records the
    Dict's sizes; the run's policy loads and acts on a Dict observation; a checkpoint
    resumes (HER refilling its buffer first)."""
    from crawler_env.control.rl_policy import load_policy

    run = tmp_path / "her"
    summary = train(_her_args(run, reward_type="dense"))
    assert summary["num_timesteps"] == 3100
    config = json.loads((run / "config.json").read_text())
    assert config["observation_size"] == {"achieved_goal": 4, "desired_goal": 4, "observation": 35}
    assert config["env_kwargs"]["reward_type"] == "dense"
    import zipfile

    data = json.loads(zipfile.ZipFile(run / "model.zip").read("data"))
    assert "HerReplayBuffer" in data["replay_buffer_class"][":type:"] + str(
        data["replay_buffer_class"]
    )
    assert data["policy_class"][":type:"] and "MultiInputPolicy" in str(data["policy_class"])
    policy = load_policy(run)
    assert set(policy.obs_mean) == {"observation"}  # the goals are not scaled
    env = crawler_env.make(LOOSE, reward_type="dense")
    obs, _ = env.reset(seed=0)
    action, _ = policy.predict(obs)
    assert action.shape == (9,) and np.all(np.abs(action) <= 1.0)
    with pytest.raises(ValueError, match="dict"):
        policy.predict(obs["observation"])
    checkpoint = latest_checkpoint(run)
    assert checkpoint is not None and checkpoint.name.endswith("_3050_steps.zip")
    resumed = train(_her_args(run, resume=str(checkpoint), total_timesteps=3200))
    assert resumed["num_timesteps"] == 3200


def test_stage_rewards_reach_the_env_and_the_run_config_and_bad_ones_are_refused():
    from crawler_env.rl.train import env_kwargs_of

    args = TrainArgs(
        algo="sac",
        env=STAGES,
        action_mode="absolute",
        stage_rewards="w_time=0.3, slip_free_rel=0.006",
    )
    kwargs = env_kwargs_of(args)
    assert kwargs == {"action_mode": "absolute", "w_time": 0.3, "slip_free_rel": 0.006}
    env = crawler_env.make(STAGES, **kwargs)
    assert env.unwrapped.rewards.w_time == 0.3
    assert env.unwrapped.rewards.slip_free_rel == 0.006
    env.close()
    for text, message in (
        ("w_tim=1", r"'w_tim=1' is not KEY=VALUE with KEY one of \['w_progress'"),
        ("w_time", r"'w_time' is not KEY=VALUE"),
        ("w_time=fast", r"w_time='fast' is not a number"),
        ("w_slip=-1", r"w_slip=-1.0 is outside the allowed range \[0, 1e\+?0?6\]"),
    ):
        with pytest.raises(ValueError, match=message):
            TrainArgs(algo="sac", env=STAGES, action_mode="absolute", stage_rewards=text)
    with pytest.raises(ValueError, match="applies to the CrawlerStages envs, not to CrawlerGoal"):
        TrainArgs(env="CrawlerGoal-v0", stage_rewards="w_time=1")


def test_a_policy_for_another_env_is_refused_naming_both(tmp_path):
    """A Box policy (the shipped goal PPO) loaded for the Dict env, or the other way round."""
    import shutil

    from crawler_env.control.rl_policy import load_policy, shipped_policy_dir

    run = tmp_path / "ppo_goal"
    shutil.copytree(shipped_policy_dir("CrawlerGoal-v0"), run)
    config = json.loads((run / "config.json").read_text())
    config["env_id"] = LOOSE
    (run / "config.json").write_text(json.dumps(config))
    with pytest.raises(
        ValueError,
        match=r"for observations \(39,\); CrawlerGoalDictLoose-v0, which the run's config.json "
        r"names, has \{achieved_goal: 4, desired_goal: 4, observation: 35\}",
    ):
        load_policy(run)


def test_the_stage_policy_drives_crawler_goal_and_reaches_a_goal_behind_by_crawling_back():
    """The scripted chooser (goto's rules with backward crawling) through ``StagePolicy``:
    a goal 1.5 BL behind is reached without turning round."""
    from crawler_env.runs.rollout import rollout

    env = crawler_env.make("CrawlerGoal-v0", action_mode="absolute")
    controller = StagePolicy(ScriptedChooser(), env)
    episode = rollout(env, controller, seed=0, options={"goal": (-0.9, 0.1, 0.0)}, history=False)
    assert episode.success
    assert "crawl" in controller.primitives
    assert episode.final_info["time_s"] < 30.0
    assert episode.final_info["max_slip_fixed_m"] / 0.2 < 0.01
    # it never turned round: the heading stayed within the tolerance of the start's
    assert abs(episode.final_info["heading_deg"]) <= 3.0


# --- the comparison ------------------------------------------------------------------------------


def test_compare_goals_measures_every_ladder_level_from_one_episode(tmp_path, cli_with):
    """The gait block on CrawlerGoal-v0 reaches the tight level, so every looser one too,
    and each sooner than the next."""
    main = cli_with("compare_goals_cmd")
    args = ["compare-goals", "--controllers", "gait", "--goals", "2", "--map-step", "3"]
    assert main([*args, "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "compare_goals.json").read_text())
    s = data["summaries"]["gait"]
    assert s["env_id"] == "CrawlerGoal-v0" and s["episodes"] == 2
    assert s["success_by_level"] == {"loose": 1.0, "medium": 1.0, "tight": 1.0}
    t = s["time_to_goal_by_level_s"]
    assert 0 < t["loose"] <= t["medium"] <= t["tight"] == pytest.approx(s["time_to_goal_s"])
    assert (
        "| gait | CrawlerGoal-v0 | 100% / 100% / 100% |"
        in (tmp_path / "compare_goals.md").read_text()
    )
    assert (tmp_path / "goal_success_maps.png").stat().st_size > 0
    assert len(data["maps"]["gait"]) == 4


def test_compare_goals_refuses_an_unknown_controller_and_writes_nothing(tmp_path, cli_with, capsys):
    main = cli_with("compare_goals_cmd")
    out = tmp_path / "o"
    assert main(["compare-goals", "--controllers", "gait,analytic", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "unknown ['analytic']" in err and "'sac-her'" in err and "'stages'" in err
    assert not out.exists()


def test_compare_goals_gifs_where_nothing_can_render_is_refused_before_the_run(
    tmp_path, cli_with, capsys, monkeypatch
):
    import mujoco

    def no_context(*args, **kwargs):
        raise mujoco.FatalError("an OpenGL platform library has not been loaded")

    monkeypatch.setattr(mujoco, "Renderer", no_context)
    out = tmp_path / "cg"
    argv = ["compare-goals", "--controllers", "gait", "--goals", "1", "--gifs", "--out", str(out)]
    assert cli_with("compare_goals_cmd")(argv) == 2
    assert "cannot render the GIFs here" in capsys.readouterr().err
    assert not out.exists()


# --- the stage learner ---------------------------------------------------------------------------


def _stage_return(policy, episodes: int = 2) -> float:
    env = crawler_env.make(STAGES, goal=(1.5, 0.0, 0.0), episode_time_s=15.0)
    total = 0.0
    for k in range(episodes):
        obs, _ = env.reset(seed=100 + k)
        done = False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(policy(obs))
            total += reward
            done = terminated or truncated
    return total / episodes


@pytest.mark.slow
def test_sac_on_the_stage_env_learns_to_crawl_to_a_goal_ahead():
    """400 decisions of SAC from scratch: the deterministic policy's return beats the random
    policy's on the same goal (1.5 BL ahead, 15 s)."""
    from stable_baselines3 import SAC

    env = crawler_env.make(STAGES, goal=(1.5, 0.0, 0.0), episode_time_s=15.0)
    rng = np.random.default_rng(0)
    random_return = _stage_return(lambda obs: rng.uniform(-1, 1, 6).astype(np.float32))
    model = SAC("MlpPolicy", env, seed=0, learning_starts=100, gradient_steps=2, batch_size=128)
    model.learn(400)
    learned = _stage_return(lambda obs: model.predict(obs, deterministic=True)[0])
    assert learned > random_return + 5.0, (learned, random_return)


def test_demonstrations_fill_the_replay_buffer_and_are_refused_elsewhere(tmp_path):
    """``crawler train --demonstrations``: the scripted chooser's transitions are in SAC's
    buffer before training, unnormalised; PPO or an env without a demonstrator is refused."""
    from stable_baselines3 import SAC
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from crawler_env.rl.train import make_env_fn, store_demonstrations

    args = TrainArgs(
        algo="sac", env=STAGES, action_mode="absolute", n_envs=2,
        n_processes=1, demonstrations=2, eval_freq=0, checkpoint_freq=0,
    )  # fmt: skip
    venv = VecNormalize(
        DummyVecEnv([make_env_fn(k, 0, {"action_mode": "absolute"}, args.env) for k in range(2)])
    )
    model = SAC("MlpPolicy", venv, buffer_size=1000)
    stored = store_demonstrations(model, venv, args)
    assert stored == model.replay_buffer.size() * 2 >= 4
    goal = model.replay_buffer.observations[: model.replay_buffer.size(), 0, :2]
    assert np.abs(goal).max() > 0.25  # the goal in BL, not a normalised value near 0
    demo = ScriptedChooser()
    first = model.replay_buffer.observations[0, 0]
    assert np.allclose(model.replay_buffer.actions[0, 0], demo.predict(first)[0])
    with pytest.raises(ValueError, match="--demonstrations applies to SAC"):
        store_demonstrations(model, venv, TrainArgs(env="CrawlerGoal-v0", demonstrations=1))


def test_a_resumed_run_continues_the_learning_curve_of_the_run_it_resumes(tmp_path):
    """The evaluations up to the checkpoint's steps are taken over, the later ones (of the
    interrupted run, past the checkpoint) dropped."""
    from types import SimpleNamespace

    from crawler_env.rl.train import continue_evaluations

    npz = tmp_path / "evaluations.npz"
    np.savez(
        npz,
        timesteps=np.array([100, 200, 300]),
        results=np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]]),
        ep_lengths=np.array([[10, 10], [9, 9], [8, 8]]),
        successes=np.array([[0, 0], [0, 1], [1, 1]], dtype=bool),
    )
    callback = SimpleNamespace()
    assert continue_evaluations(callback, npz, 200) == 2
    assert callback.evaluations_timesteps == [100, 200]
    assert callback.evaluations_results == [[1.0, 2.0], [3.0, 4.0]]
    assert callback.evaluations_successes == [[False, False], [False, True]]
    assert continue_evaluations(SimpleNamespace(), tmp_path / "none.npz", 200) == 0


@pytest.mark.slow
def test_her_learns_the_goal_conditioned_value_a_reached_goal_above_a_far_one():
    """SAC+HER, 1,500 steps on 1 s episodes: the critic, trained on relabelled goals alone
    (no drawn goal is reached), values the goal the robot is at above one 2 BL away, for the
    same state and action (the random policy's critic does not)."""
    import torch
    from stable_baselines3 import SAC, HerReplayBuffer

    env = crawler_env.make(LOOSE, episode_time_s=1.0)
    model = SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
        learning_starts=100,
        batch_size=128,
        gamma=0.9,
        policy_kwargs={"net_arch": [64, 64]},
        seed=0,
    )

    def gap() -> float:
        obs, _ = env.reset(seed=7)
        at = {k: v.copy() for k, v in obs.items()}
        at["desired_goal"] = obs["achieved_goal"].copy()
        far = {k: v.copy() for k, v in obs.items()}
        far["desired_goal"] = obs["achieved_goal"] + np.array([2.0, 0.0, 0.0, 0.0])
        action = torch.zeros((1, 9))
        with torch.no_grad():
            q = [
                min(c.item() for c in model.critic(model.policy.obs_to_tensor(o)[0], action))
                for o in (at, far)
            ]
        return q[0] - q[1]

    untrained = gap()
    model.learn(total_timesteps=1500)
    learned = gap()
    assert learned > untrained + 0.3 and learned > 10 * abs(untrained), (untrained, learned)


def _se2(goals: np.ndarray, angle_rad: float, shift: tuple[float, float]) -> np.ndarray:
    """Goals (..., 4) moved by a rotation of the plane and a shift [BL]."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    x, y, gc, gs = np.moveaxis(goals, -1, 0)
    return np.stack(
        (c * x - s * y + shift[0], s * x + c * y + shift[1], c * gc - s * gs, s * gc + c * gs),
        axis=-1,
    )


def test_the_robot_frame_features_are_the_goal_seen_from_the_robot_whichever_way_it_faces():
    """From a robot at (1, 0) heading +y, a goal at (1, 1) heading -x is 1 BL ahead and 90° to
    the left; the features do not change when the plane turns and shifts under both goals,
    nor with the world-frame link angles φ."""
    import torch

    from crawler_env.rl.goal_features import RobotFrameGoalExtractor, robot_frame_goal

    achieved = torch.tensor([[1.0, 0.0, 0.0, 1.0]], dtype=torch.float64)
    desired = torch.tensor([[1.0, 1.0, -1.0, 0.0]], dtype=torch.float64)
    assert np.allclose(robot_frame_goal(achieved, desired).numpy(), [[1.0, 0.0, 0.0, 1.0]])

    env = crawler_env.make(LOOSE)
    extractor = RobotFrameGoalExtractor(env.observation_space)
    rng = np.random.default_rng(0)
    headings = rng.uniform(-np.pi, np.pi, (2, 64))
    a = np.stack((*rng.uniform(-3, 3, (2, 64)), np.cos(headings[0]), np.sin(headings[0])), -1)
    d = np.stack((*rng.uniform(-3, 3, (2, 64)), np.cos(headings[1]), np.sin(headings[1])), -1)
    obs = rng.normal(size=(64, 35))

    def features(a, d, obs):
        batch = {"observation": obs, "achieved_goal": a, "desired_goal": d}
        with torch.no_grad():
            return extractor({k: torch.as_tensor(v, dtype=torch.float32) for k, v in batch.items()})

    base = features(a, d, obs)
    assert base.shape == (64, 35 - 3 + 4) and extractor.features_dim == 36
    moved_obs = obs.copy()
    moved_obs[:, CrawlerGoalDictEnv.observation_structure["phi"]] += 1.0
    for angle, shift in ((0.7, (0.0, 0.0)), (-2.5, (1.5, -0.4)), (np.pi, (-2.0, 2.0))):
        moved = features(_se2(a, angle, shift), _se2(d, angle, shift), moved_obs)
        assert torch.allclose(moved, base, atol=2e-5), angle
    # and they do change with the goal as the robot sees it
    assert not torch.allclose(features(a, _se2(d, 0.3, (0.0, 0.0)), obs), base, atol=1e-3)
    with pytest.raises(ValueError, match="needs the keys observation, achieved_goal"):
        RobotFrameGoalExtractor(
            gym.spaces.Dict({"observation": env.observation_space["observation"]})
        )


def test_goal_frame_robot_trains_saves_and_loads_an_equivariant_policy(tmp_path):
    """``crawler train --goal-frame robot`` (here with SAC's gSDE, its noise drawn every 4
    vector steps): config.json records it, the run's policy loads with its extractor and acts
    the same for goals moved with the plane; a non-Dict env or an unknown frame is refused."""
    from crawler_env.control.rl_policy import load_policy
    from crawler_env.rl.goal_features import RobotFrameGoalExtractor

    run = tmp_path / "her_robot"
    args = _her_args(
        run,
        goal_frame="robot",
        use_sde=True,
        train_freq=4,
        gradient_steps=2,
        frame_skip=50,
        total_timesteps=700,
        checkpoint_freq=0,
    )
    train(args)
    assert json.loads((run / "config.json").read_text())["goal_frame"] == "robot"
    policy = load_policy(run)
    assert isinstance(policy.model.policy.actor.features_extractor, RobotFrameGoalExtractor)
    model = policy.model
    assert model.use_sde and model.train_freq.frequency == 4 and model.gradient_steps == 8
    env = crawler_env.make(LOOSE, frame_skip=50)
    obs, _ = env.reset(seed=3)
    action, _ = policy.predict(obs)
    moved = dict(obs)
    for key in ("achieved_goal", "desired_goal"):
        moved[key] = _se2(obs[key], 1.1, (0.5, -0.7))
    assert np.allclose(policy.predict(moved)[0], action, atol=1e-5)
    with pytest.raises(ValueError, match="goal_frame='robot' needs a CrawlerGoalDict env"):
        TrainArgs(env="CrawlerGoal-v0", goal_frame="robot")
    with pytest.raises(
        ValueError, match=r"goal_frame must be one of \['world', 'robot'\], got 'body'"
    ):
        TrainArgs(env=LOOSE, goal_frame="body")
