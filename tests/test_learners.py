"""The learners that reach goals: SAC+HER through ``crawler train``, the stage learner, and
the comparison of every goal-reaching controller."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import crawler_env
from controllers.gait.primitives import Primitive, encode
from crawler_env.control.stage_env import StagePolicy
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


def _expert(obs: np.ndarray) -> np.ndarray:
    """A scripted chooser: crawl straight at the goal, forward or backward (whichever needs
    less turning), turning first by steps; approach once near."""
    gx, gy = obs[0], obs[1]
    d = math.hypot(gx, gy)
    if d > 0.25:
        bearing = math.atan2(gy, gx)
        back = abs(bearing) > math.pi / 2
        aim = bearing - math.copysign(math.pi, bearing) if back else bearing
        if abs(aim) > math.radians(8.0):
            return encode(Primitive("step", dpsi_rad=max(-0.78, min(0.78, aim))), BL)
        return encode(Primitive("crawl", distance_m=(-1.0 if back else 1.0) * (d - 0.1) * BL), BL)
    return encode(Primitive("approach"), BL)


class _Scripted:
    def predict(self, obs, deterministic=True):
        return _expert(np.asarray(obs)), None


def test_the_stage_policy_drives_crawler_goal_and_reaches_a_goal_behind_by_crawling_back():
    from crawler_env.runs.rollout import rollout

    env = crawler_env.make("CrawlerGoal-v0", action_mode="absolute")
    controller = StagePolicy(_Scripted(), env)
    episode = rollout(env, controller, seed=0, options={"goal": (-0.9, 0.1, 0.0)}, history=False)
    assert episode.success
    assert "crawl" in controller.primitives
    assert episode.final_info["time_s"] < 30.0
    assert episode.final_info["max_slip_fixed_m"] / 0.2 < 0.01
    # it never turned round: the heading stayed within the tolerance of the start's
    assert abs(episode.final_info["heading_deg"]) <= 3.0
