"""RL baseline: training script smoke run, seeded determinism, loading errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from crawler_env.cli import main
from crawler_env.control.rl_policy import load_policy
from crawler_env.envs.reconfigure import OBS_SIZE
from crawler_env.rl.train import TrainArgs, latest_checkpoint, train
from crawler_env.runs.evaluation import evaluate, held_out_tasks, success_rate_in, summarize

pytestmark = pytest.mark.slow  # training runs in subprocesses

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory) -> Path:
    """The real training script, in a subprocess, for a few thousand steps."""
    run_dir = tmp_path_factory.mktemp("rl") / "run"
    cmd = [
        sys.executable,
        str(ROOT / "scripts" / "train_baseline.py"),
        "--total-timesteps",
        "3072",
        "--n-envs",
        "2",
        "--n-steps",
        "512",
        "--batch-size",
        "256",
        "--eval-freq",
        "2048",
        "--n-eval-episodes",
        "2",
        "--checkpoint-freq",
        "1024",
        "--run-dir",
        str(run_dir),
        "--no-progress-bar",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return run_dir


def test_training_script_writes_a_complete_run_folder(smoke_run):
    for name in (
        "model.zip",
        "vecnormalize.pkl",
        "config.json",
        "learning_curve.csv",
        "learning_curve.png",
        "train_summary.json",
    ):
        assert (smoke_run / name).is_file(), name
    config = json.loads((smoke_run / "config.json").read_text())
    assert config["total_timesteps"] == 3072 and config["observation_size"] == OBS_SIZE
    summary = json.loads((smoke_run / "train_summary.json").read_text())
    assert summary["num_timesteps"] >= 3072 and summary["steps_per_second"] > 0
    assert latest_checkpoint(smoke_run).name == "ppo_crawler_3072_steps.zip"
    curve = (smoke_run / "learning_curve.csv").read_text().splitlines()
    assert curve[0] == "timesteps,mean_eval_return,eval_success_rate" and len(curve) >= 2


def test_trained_policy_loads_and_evaluates_on_every_region(smoke_run):
    policy = load_policy(smoke_run)
    tasks = held_out_tasks(n_per_region=1)
    summary = summarize(evaluate(lambda env: policy, tasks))
    assert summary["overall"]["episodes"] == 4
    assert all(summary["by_region"][r]["episodes"] == 1 for r in ("2", "1", "3", "4"))
    assert np.isfinite(summary["overall"]["mean_max_slip_fixed_rel"])


def _actions_after_training(tmp_path: Path, name: str, tiny: dict) -> np.ndarray:
    train(TrainArgs(total_timesteps=512, seed=3, run_dir=str(tmp_path / name), **tiny))
    policy = load_policy(tmp_path / name)
    obs = np.random.default_rng(0).normal(size=(16, OBS_SIZE))
    return policy.predict(obs, deterministic=True)[0]


def test_two_seeded_runs_give_identical_actions(tmp_path, tiny_train):
    a = _actions_after_training(tmp_path, "a", tiny_train(n_epochs=2))
    b = _actions_after_training(tmp_path, "b", tiny_train(n_epochs=2))
    assert np.array_equal(a, b)


def test_evaluate_json_has_every_metric_for_both_controllers(smoke_run, capsys):
    keys = {
        "episodes",
        "success_rate",
        "mean_final_phi_error_deg",
        "mean_final_l_error_rel",
        "mean_max_slip_fixed_rel",
        "mean_energy_j",
        "mean_episode_time_s",
    }
    for argv in (
        ["evaluate", "--controller", "analytic", "--episodes", "4", "--json"],
        ["evaluate", "--controller", "rl", "--model", str(smoke_run), "--episodes", "4", "--json"],
    ):
        assert main(argv) == 0
        out = json.loads(capsys.readouterr().out)
        assert keys <= set(out["overall"])
        assert set(out["by_region"]) == {"2", "1", "3", "4"}
        for stats in out["by_region"].values():
            assert keys <= set(stats)


def test_analytic_controller_succeeds_or_refuses_never_slips(capsys):
    assert main(["evaluate", "--controller", "analytic", "--episodes", "12", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["by_region"]["4"]["success_rate"] == 0.0  # refused: motion impossible
    for episode in out["episodes"]:
        refused = episode["energy_j"] < 1e-3  # the controller held the robot still
        assert episode["success"] or refused, episode
        assert episode["max_slip_fixed_rel"] < 0.01
    assert sum(e["success"] for e in out["episodes"]) >= 6


def test_bad_model_files_give_clear_errors(tmp_path, smoke_run, capsys):
    with pytest.raises(FileNotFoundError, match="no policy model"):
        load_policy(tmp_path / "missing")
    corrupt = tmp_path / "corrupt"
    corrupt.mkdir()
    (corrupt / "model.zip").write_bytes(b"not a zip file")
    (corrupt / "vecnormalize.pkl").write_bytes((smoke_run / "vecnormalize.pkl").read_bytes())
    with pytest.raises(ValueError, match="not a Stable-Baselines3 model"):
        load_policy(corrupt)
    no_stats = tmp_path / "no_stats"
    no_stats.mkdir()
    (no_stats / "model.zip").write_bytes((smoke_run / "model.zip").read_bytes())
    with pytest.raises(FileNotFoundError, match="no normalisation statistics"):
        load_policy(no_stats)
    (no_stats / "vecnormalize.pkl").write_bytes(b"\x80\x04garbage")
    with pytest.raises(ValueError, match="not valid VecNormalize statistics"):
        load_policy(no_stats)
    # statistics of another observation space (Pendulum's 3 values)
    _pendulum_run(tmp_path / "pendulum")
    (no_stats / "vecnormalize.pkl").write_bytes(
        (tmp_path / "pendulum" / "vecnormalize.pkl").read_bytes()
    )
    with pytest.raises(ValueError, match=r"are for observations \(3,\); CrawlerReconfigure-v1"):
        load_policy(no_stats)
    # the CLI turns each into one line and exit code 2
    assert main(["evaluate", "--controller", "rl", "--model", str(corrupt), "--episodes", "4"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a Stable-Baselines3 model" in err


def _pendulum_run(folder: Path) -> None:
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    folder.mkdir(parents=True, exist_ok=True)
    venv = VecNormalize(DummyVecEnv([lambda: gym.make("Pendulum-v1")]))
    PPO("MlpPolicy", venv, n_steps=64, batch_size=64, device="cpu").save(folder / "model.zip")
    venv.save(str(folder / "vecnormalize.pkl"))


def test_model_trained_for_another_observation_space_is_rejected(tmp_path, smoke_run):
    _pendulum_run(tmp_path)
    # right statistics, wrong model
    (tmp_path / "vecnormalize.pkl").write_bytes((smoke_run / "vecnormalize.pkl").read_bytes())
    with pytest.raises(ValueError, match=r"trained for observations \(3,\)"):
        load_policy(tmp_path)


def test_bad_training_arguments_raise():
    for kwargs, match in [
        ({"total_timesteps": 0}, "total_timesteps"),
        ({"gamma": 1.5}, "gamma"),
        ({"algo": "dqn"}, "algo"),
        ({"net_arch": ()}, "net_arch"),
        ({"n_envs": 4, "n_processes": 5}, r"n_processes=5 .* \[0, 4\] \(at most n_envs=4\)"),
        ({"near_scale": 0.0}, "near_scale"),
        ({"resume": "/nonexistent.zip"}, "does not exist"),
    ]:
        with pytest.raises((ValueError, FileNotFoundError), match=match):
            TrainArgs(**kwargs)


class _RandomPolicy:
    """Uniform random actions, seeded."""

    def __init__(self, seed: int = 0) -> None:
        self.rng = np.random.default_rng(seed)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return self.rng.uniform(-1, 1, 5).astype(np.float32), None


def test_shipped_policy_loads_and_beats_a_random_policy_clearly():
    policy = load_policy()  # crawler_env/control/policies/ppo_crawler, shipped in the package
    tasks = held_out_tasks(n_per_region=2)
    rl_summary = summarize(evaluate(lambda env: policy, tasks, env_kwargs=policy.env_kwargs))
    rand_summary = summarize(
        evaluate(lambda env: _RandomPolicy(), tasks, env_kwargs=policy.env_kwargs)
    )
    rl, rand = rl_summary["overall"], rand_summary["overall"]
    assert rl["mean_final_phi_error_deg"] < 0.5 * rand["mean_final_phi_error_deg"]
    assert rl["mean_max_slip_fixed_rel"] < rand["mean_max_slip_fixed_rel"]
    assert rl["success_rate"] >= rand["success_rate"] + 0.5  # a clear margin
    assert success_rate_in(rl_summary) >= 0.8  # the baseline's target on these 6 region-2/1/3 tasks


def test_validation_tasks_are_disjoint_from_the_held_out_set():
    from crawler_env.runs.evaluation import validation_tasks

    held, val = held_out_tasks(n_per_region=5), validation_tasks(n_per_region=5)
    key = lambda t: (t.phi_star_deg, t.dl1m, t.p)  # noqa: E731
    assert not {key(t) for t in held} & {key(t) for t in val}
    assert [t.region() for t in val] == [r for r in (2, 1, 3, 4) for _ in range(5)]


def test_select_checkpoint_ranks_every_checkpoint_on_validation_tasks(smoke_run):
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "scripts" / "select_checkpoint.py"),
            str(smoke_run),
            "--per-region",
            "1",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    selection = json.loads((smoke_run / "selection.json").read_text())
    assert [r["steps"] for r in selection["rows"]] == [1024, 2048, 3072]
    assert selection["chosen"] in selection["rows"]
    assert all(0.0 <= r["success_213"] <= 1.0 for r in selection["rows"])


def test_learning_rate_anneals_linearly_unless_told_not_to(tmp_path, tiny_train):
    from stable_baselines3 import PPO

    for anneal, expected in ((True, 1.5e-4), (False, 3e-4)):
        run = tmp_path / str(anneal)
        train(
            TrainArgs(
                total_timesteps=256,
                seed=0,
                run_dir=str(run),
                anneal_lr=anneal,
                learning_rate=3e-4,
                **tiny_train(n_epochs=2),
            )
        )
        model = PPO.load(run / "model.zip", device="cpu")
        assert model.lr_schedule(0.5) == pytest.approx(expected)  # half the run remaining


def test_process_count_is_one_per_core_unless_given():
    import os

    assert TrainArgs(n_envs=16).processes == min(16, os.cpu_count() or 1)
    assert TrainArgs(n_envs=1).processes == 1
    assert TrainArgs(n_envs=16, n_processes=3).processes == 3


def test_success_rate_in_counts_only_the_given_regions():
    from crawler_env.runs.evaluation import EpisodeMetrics

    fields = {
        f: 0.0
        for f in (
            "final_phi_error_deg",
            "final_l_error_rel",
            "max_slip_fixed_rel",
            "energy_j",
            "episode_time_s",
        )
    }
    rows = [
        EpisodeMetrics(region=r, phi_star_deg=30.0, dl1m=0.2, p=1.0, success=s, **fields)
        for r, s in ((2, True), (1, False), (3, True), (4, True), (4, False))
    ]
    summary = summarize(rows)
    assert success_rate_in(summary) == pytest.approx(2 / 3)
    assert success_rate_in(summary, (4,)) == 0.5
    assert np.isnan(success_rate_in(summarize(rows[3:])))


def test_steps_to_train_counts_what_the_resumed_checkpoint_has_done(tmp_path):
    import shutil

    shipped = (
        Path(__file__).resolve().parents[1] / "crawler_env/control/policies/ppo_goal/model.zip"
    )
    args = TrainArgs(env="CrawlerGoal-v0", resume=str(shipped), total_timesteps=9_000_000)
    assert args.steps_to_train == 9_000_000 - 8_003_584  # the steps stored in model.zip
    renamed = tmp_path / "ppo_crawler_500_steps.zip"
    shutil.copy(shipped, renamed)
    named = TrainArgs(env="CrawlerGoal-v0", resume=str(renamed), total_timesteps=2_000)
    assert named.steps_to_train == 1_500  # the checkpoint's name says


def test_a_policy_trained_for_another_env_is_refused_naming_both():
    pytest.importorskip("stable_baselines3")
    from crawler_env.control.registry import load_controller
    from crawler_env.control.rl_policy import shipped_policy_dir

    folder = shipped_policy_dir("CrawlerLocomotion-v0")
    with pytest.raises(
        ValueError, match="trained on CrawlerLocomotion-v0, not on CrawlerReconfigure-v1"
    ):
        load_controller("rl", folder)
    assert load_controller("rl", folder, env="CrawlerLocomotion-v0").env_kwargs is not None


def test_every_shipped_policy_records_the_robot_it_was_trained_on():
    import json

    from crawler_env.model.params import RobotParams

    folders = sorted((ROOT / "crawler_env" / "control" / "policies").iterdir())
    assert len(folders) >= 4
    for folder in folders:
        config = json.loads((folder / "config.json").read_text())
        params = config["robot_params"]
        assert RobotParams(
            **{k: tuple(v) if isinstance(v, list) else v for k, v in params.items()}
        ), folder.name
