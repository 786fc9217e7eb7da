"""The benchmark suite: report structure, options and the training hook, not speed."""

from __future__ import annotations

import dataclasses
import math
import re
import sys
import types

import pytest

from crawler_env.bench import common, training

pytestmark = pytest.mark.slow  # the benchmark's quick run

ROW_KEYS = (
    "1a",
    "1b",
    "2a",
    "2b",
    "2c",
    "2d",
    "2e",
    "2f",
    "2g",
    "3a",
    "3b",
    "3c",
    "4a",
    "4b",
    "4d",
    "5a",
    "5b",
    "5c",
    "5d",
    "5e",
    "6a",
    "7a",
    "7b",
    "7c",
    "7d",
    "8a",
    "8b",
    "8c",
    "9a",
    "9b",
    "9c",
    "9d",
    "10a",
    "10b",
)
STATUSES = {"PASS", "MISS", "INFO", "SKIP"}


@pytest.fixture
def bench_main(cli_with):
    """``crawler_env.cli.main`` with only the ``bench`` subcommand registered."""
    return cli_with("bench_cmd")


def _table(md: str) -> dict[str, dict[str, str]]:
    lines = [ln for ln in md.splitlines() if ln.startswith("| ")]
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    rows = [
        dict(zip(header, (c.strip() for c in ln.strip("|").split("|")), strict=True))
        for ln in lines[1:]
    ]
    return {r["#"]: r for r in rows}


@pytest.mark.slow
def test_quick_run_writes_every_row_machine_and_command(bench_main, tmp_path, capsys):
    out = tmp_path / "B.md"
    assert bench_main(["bench", "--quick", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    md = out.read_text(encoding="utf-8")
    rows = _table(md)
    assert set(ROW_KEYS) <= set(rows)
    for key, row in rows.items():
        assert row["status"] in STATUSES, key
        if row["status"] != "SKIP":
            value = float(row["value"].replace(",", ""))
            assert math.isfinite(value) and value > 0, (key, row)
        if row["ratio"] != "–":
            ratio = float(row["ratio"].replace(",", ""))
            assert math.isfinite(ratio) and ratio > 0, (key, row)
    for key in ("2e", "2g", "4a", "4b", "5a"):  # the rows with targets are judged
        assert rows[key]["status"] in {"PASS", "MISS"}, key
    assert rows["6a"]["status"] == rows["8a"]["status"] == rows["8b"]["status"] == "SKIP"
    assert rows["7c"]["status"] in {"PASS", "MISS"}  # the gait block against real time
    assert "## Machine" in md and "mujoco: " in md and "OPENBLAS" in md and "CPU: " in md
    assert re.search(
        r"```\ncrawler bench --quick --repeats 3 --steps 100 "
        r"--training-steps 0 --out \S+B\.md\n```",
        md,
    )
    assert "2e" in captured.out and "[bench 10/10]" in captured.err


@pytest.mark.parametrize(
    "argv", [["--repeats", "-1"], ["--repeats", "0"], ["--steps", "3"], ["--training-steps", "-5"]]
)
def test_bad_options_are_one_line_errors_with_exit_2(bench_main, argv, tmp_path, capsys):
    assert bench_main(["bench", *argv, "--out", str(tmp_path / "B.md")]) == 2
    err = capsys.readouterr().err
    assert (
        err.startswith(f"crawler bench: error: {argv[0]}={argv[1]} is outside the allowed range")
        and err.count("\n") == 1
    )
    assert not (tmp_path / "B.md").exists()


def test_missing_output_folder_fails_before_measuring(bench_main, tmp_path, capsys):
    assert bench_main(["bench", "--quick", "--out", str(tmp_path / "no" / "B.md")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_help_explains_every_option(bench_main, capsys):
    with pytest.raises(SystemExit) as exc:
        bench_main(["bench", "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    for option in ("--quick", "--repeats", "--steps", "--training-steps", "--out"):
        assert option in text


def test_config_validation_names_the_field():
    with pytest.raises(ValueError, match="repeats"):
        common.BenchConfig(repeats=0)
    assert common.BenchConfig.preset(True, repeats=5).repeats == 5
    assert common.BenchConfig.preset(True).training_steps == 0


def test_training_row_is_skipped_when_the_module_is_missing(monkeypatch):
    monkeypatch.setitem(sys.modules, "crawler_env.rl.train", None)  # import raises
    assert common.measure_training_throughput(100) is None
    (row,) = training.bench_training(common.BenchConfig(training_steps=100))
    assert row.status == "SKIP" and "not available" in row.note
    for key in ("8a", "8b"):
        (row,) = training._training_row(common.BenchConfig(training_steps=100), key, "env")
        assert row.key == key and row.status == "SKIP" and "not available" in row.note


def test_training_row_calls_train_with_its_defaults(monkeypatch):
    @dataclasses.dataclass(frozen=True)
    class TrainArgs:
        total_timesteps: int = 1_000_000
        seed: int = 7

    calls = []

    def train(args: TrainArgs) -> dict:
        calls.append(args)  # 1 s of start-up, then 1,000 steps per second
        steps = args.total_timesteps + 24
        return {"trained_steps": steps, "wall_time_s": 1.0 + steps / 1000.0}

    fake = types.ModuleType("crawler_env.rl.train")
    fake.TrainArgs, fake.train = TrainArgs, train
    monkeypatch.setitem(sys.modules, "crawler_env.rl.train", fake)
    rate = common.measure_training_throughput(1000)
    assert [a.total_timesteps for a in calls] == [1000, 2000]
    assert all(a.seed == 7 for a in calls)  # every other field keeps its default
    assert rate == pytest.approx(1000.0)  # the start-up cancels
    (row,) = training.bench_training(common.BenchConfig(training_steps=1000))
    assert row.status in {"PASS", "MISS"} and row.value > 0
    # The row says what the host took meanwhile: /proc/stat before and after (here 25 of 200
    # jiffies stolen), or nothing where there is no /proc/stat.
    readings = iter([[0] * 10, [100, 0, 50, 25, 0, 0, 0, 25, 0, 0]])
    monkeypatch.setattr(training, "cpu_times", lambda: next(readings))
    (row,) = training.bench_training(common.BenchConfig(training_steps=1000))
    assert row.note.endswith("; CPU steal 12.5 % during this row")
    monkeypatch.setattr(training, "cpu_times", lambda: None)
    (row,) = training.bench_training(common.BenchConfig(training_steps=1000))
    assert "steal" not in row.note


def test_steal_share_reads_proc_stat_deltas():
    before = [100, 0, 50, 800, 0, 0, 0, 50, 0, 0]
    after = [200, 0, 100, 900, 0, 0, 0, 100, 0, 0]  # 300 jiffies, 50 of them stolen
    assert common.steal_share(before, after) == pytest.approx(50 / 300)
    assert common.steal_share(None, after) is None
    assert common.steal_share(before, before) is None
