"""The crawler command: demo JSON, model summary, one-line errors with exit code 2."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from crawler_env.cli import main

DEMO_KEYS = {
    "target_phi_deg",
    "final_phi_deg",
    "final_l",
    "l0",
    "max_slip_fixed_m",
    "max_slip_fixed_rel",
    "max_tracking_error_l_rel",
    "max_tracking_error_phi_deg",
    "stage_sequence",
    "success",
    "duration_s",
    "wall_time_s",
}


@pytest.mark.slow
def test_demo_json_has_every_key_and_meets_the_targets(tmp_path, capsys):
    rc = main(["demo", "--json", "--no-record", "--out", str(tmp_path)])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and DEMO_KEYS <= set(out)
    assert out["success"] and out["stage_sequence"] == [2, 1, 2]
    assert out["max_slip_fixed_rel"] <= 0.005
    assert (tmp_path / "demo.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "demo.json").read_text())["success"]


def test_demo_refuses_a_region_4_task(tmp_path, capsys):
    rc = main(["demo", "--dl1", "0.05", "--no-record", "--no-plot", "--out", str(tmp_path)])
    assert rc == 1
    assert "motion impossible" in capsys.readouterr().out


def test_model_summary(capsys):
    assert main(["model", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["nq"], out["nv"], out["nu"]) == (13, 13, 5)
    assert out["actuators"] == ["drive_l1", "drive_l2", "drive_l3", "drive_O2", "drive_O3"]


def test_version_names_the_package_mujoco_and_gymnasium(capsys):
    import gymnasium
    import mujoco

    import crawler_env

    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"crawler {crawler_env.__version__} ")
    assert f"MuJoCo {mujoco.__version__}" in out and f"Gymnasium {gymnasium.__version__}" in out


def test_the_version_is_written_once():
    import importlib.metadata
    import tomllib
    from pathlib import Path

    import crawler_env

    root = Path(__file__).resolve().parents[1]
    project = tomllib.loads((root / "pyproject.toml").read_text())
    assert project["project"]["dynamic"] == ["version"] and "version" not in project["project"]
    attr = project["tool"]["setuptools"]["dynamic"]["version"]["attr"]
    assert attr == "crawler_env._version.__version__"
    # the installed distribution's metadata comes from the same place
    assert importlib.metadata.version("telescopic-crawler") == crawler_env.__version__
    # and the changelog has the released version's section, under the unreleased one
    changelog = (root / "CHANGELOG.md").read_text()
    assert changelog.index("## [Unreleased]") < changelog.index(f"## [{crawler_env.__version__}]")


@pytest.mark.parametrize(
    "argv, message",
    [
        (["demo", "--phi-star", "200"], "--phi-star=200"),
        (["demo", "--dl1", "nan"], "--dl1=nan"),
        (["demo", "--p", "-1"], "--p=-1"),
        (["demo", "--time", "0"], "--time"),
        (["model", "--dl1", "0.3"], "--dl1 and --p go together"),
        (["evaluate", "--controller", "analytic", "--episodes", "2"], "--episodes"),
        (["evaluate", "--controller", "analytic", "--model", "x.zip"], "--model applies"),
        (["envelope", "--workers", "0"], "--workers"),
        (["train", "--total-timesteps", "0"], "--total-timesteps=0"),
        (["demo", "--law", "cubic"], "invalid choice"),
        (["no-such-command"], "invalid choice"),
    ],
)
def test_bad_input_is_one_line_and_exit_code_2(argv, message, capsys, tmp_path):
    argv = [*argv, "--out", str(tmp_path)] if argv[0] in ("demo", "envelope") else argv
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse errors
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and message in err and "Traceback" not in err


def test_unwritable_output_folder_is_a_clean_error(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["demo", "--no-record", "--out", str(blocker / "sub")]) == 2
    assert capsys.readouterr().err.count("\n") == 1


@pytest.mark.slow
def test_console_script_runs_in_a_subprocess():
    proc = subprocess.run(
        [sys.executable, "-m", "crawler_env.cli", "--help"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0
    for command in (
        "corrector",
        "regions",
        "figures",
        "demo",
        "envelope",
        "train",
        "evaluate",
        "compare",
        "record",
        "playback",
        "bench",
    ):
        assert command in proc.stdout


def test_every_env_with_a_controller_has_one_evaluation():
    from crawler_env.control.registry import CONTROLLERS
    from crawler_env.envs import ENVS
    from crawler_env.runs.evaluate import EVALUATIONS

    runs_on = {env for entry in CONTROLLERS.values() for env in entry.envs}
    assert runs_on <= set(EVALUATIONS) <= set(ENVS)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("env_id", "controller", "episodes", "success"),
    [
        ("CrawlerReconfigure-v1", "analytic", 4, 0.75),  # one task per region: 4 is singular
        ("CrawlerGoal-v0", "gait", 2, 1.0),
        ("CrawlerGoal-v0", "goto-planned", 2, 1.0),  # the gait goto-planned
        ("CrawlerLocomotion-v0", "gait", 1, None),  # the forward task has no success
        ("CrawlerGoal-v0", "stages-scripted", 2, 1.0),  # primitives through StagePolicy
        ("CrawlerStages-v1", "stages-scripted", 2, 1.0),  # one decision per step
        ("CrawlerStages-v1", "stages-planned", 1, 1.0),  # the lattice planner
        ("CrawlerStagesResidualPlanned-v1", "stages", 1, 1.0),  # the shipped stage policy
        ("CrawlerGoalDictLoose-v0", "sac-her", 2, 1.0),  # the shipped HER policy
    ],
)
def test_evaluate_runs_on_every_env_with_one_summary_shape(
    env_id, controller, episodes, success, capsys
):
    assert (
        main(
            [
                "evaluate",
                "--env",
                env_id,
                "--controller",
                controller,
                "--episodes",
                str(episodes),
                "--json",
            ]
        )
        == 0
    )
    summary = json.loads(capsys.readouterr().out)
    assert summary["env_id"] == env_id and summary["controller"] == controller
    assert len(summary["episodes"]) == summary["overall"]["episodes"] == episodes
    assert summary["overall"].get("success_rate") == success
    if controller not in ("sac-her",):
        assert all(e["max_slip_fixed_rel"] < 0.01 for e in summary["episodes"])


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (
            ["--env", "CrawlerLocomotion-v0", "--controller", "analytic"],
            "the analytic controller runs on CrawlerReconfigure-v1, not on CrawlerLocomotion-v0",
        ),
        (
            ["--env", "CrawlerLocomotion-v0", "--controller", "gait", "--episodes", "3"],
            "--episodes=3 is outside the allowed range [1, 1] for CrawlerLocomotion-v0",
        ),
        (["--env", "CrawlerHold-v0", "--controller", "analytic"], "invalid choice"),
    ],
)
def test_evaluate_refuses_a_controller_or_size_the_env_does_not_take(argv, words, capsys):
    if words == "invalid choice":  # argparse: an env with no evaluation is not offered
        with pytest.raises(SystemExit):
            main(["evaluate", *argv])
    else:
        assert main(["evaluate", *argv]) == 2
    assert words in capsys.readouterr().err
