"""The benchmark suite: every section of ``crawler bench`` in one run, and its report.

Every comparison is measured in the same run and interleaved: each round runs every case of a
section once, in order (A, B, A, B, ...), after one untimed warm-up round. A value is the
median over the rounds; a ratio is the median of the per-round ratios, so the slow drifts of
a shared machine cancel. The method of each row is written into ``BENCHMARKS.md`` (``METHOD``).
"""

from __future__ import annotations

import datetime
import math
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, cast

from crawler_env import ENV_ID, make
from crawler_env.bench import corrector as corrector_rows
from crawler_env.bench import env as env_rows
from crawler_env.bench import gait_block as gait_rows
from crawler_env.bench import sweep as sweep_rows
from crawler_env.bench import training as training_rows
from crawler_env.bench.common import (
    BenchConfig,
    BenchReport,
    Row,
    cpu_times,
    load_average,
    machine_info,
    steal_share,
)
from crawler_env.bench.env import DEMO_ENV_KWARGS, SWIMMER_ID, record_demo
from crawler_env.common.io import atomic_open

if TYPE_CHECKING:
    from crawler_env.envs.base import CrawlerEnv

_SECTIONS = 10


METHOD = """\
- **Interleaving.** Each section runs its cases once per round, in order (A, B, A, B, ...), after
  one untimed warm-up round. Values are medians over the rounds; ratios are medians of the
  per-round ratios.
- **1 Raw physics.** `mujoco.mj_step(model, data, nstep=frame_skip)` on a fresh `MjData` of the
  env's model, from the state after `reset` of the demo task, setting `data.ctrl` before each
  call: either the reset setpoints held (at rest) or the controls recorded from the closed-loop
  demo maneuver (replay). Rate = physics steps (`frame_skip` per control step) per second.
- **2 Env step.** Both envs via `gymnasium.make` (with their default wrappers). Ours replays the
  actions recorded from the demo maneuver; Swimmer-v5 takes seeded uniform random actions.
  Each env.step is timed, and inside it the env's own physics call: the instance's
  `_step_mujoco_simulation` (which `MujocoEnv.do_simulation` calls: `mj_step(nstep=
  frame_skip)` + `mj_rnePostConstraint`, in both envs) is wrapped by a timer for the round. Python
  overhead of a step = its env.step time − its physics time (timing the same physics on a
  copy of the state after the step would run on a cache the env's call had just warmed, about
  30 µs faster for our model). Each round
  reports the medians over its steps (robust to the preemptions of a shared machine, which
  hit single steps); env.step rate = 1 / median step time.
- **3 Vector env.** `gymnasium.make_vec(ID, num_envs=n, vectorization_mode="async")`, seeded
  random actions, autoreset included; rate = env steps (n per vector step) per second. Beside
  them the training's `crawler_env.rl.vec_env.ShardedVecEnv` in `TrainArgs`' default layout (16
  envs, one process per core, the caller's among them), seeded random actions; its ratio is to
  make_vec's 2 workers.
- **4 Corrector.** `crawler_env.bench.suite.corrector_timings(quick)`, the corrector's own timings
  (medians over its own repeats, not interleaved: nothing to compare with but the targets): one
  1,000-sample `plan` of its busiest paper task (φ* = 30°, Δl_1m = 0.16, p = 1: stages 2, 1, 3,
  1, 2), the Fig. 9 set (p = 0.5, 1, 2 × φ* = 10°..170° at 1°, boundaries to 1e-4), the
  Fig. 10 sweep (p = 0.2..2 at 0.1) and a 3-sample `plan` of the same task: the fixed cost of
  the block's numpy calls, under any number of samples.
- **5 Closed loop.** `crawler_env.runs.maneuver.run_maneuver` of the demo task (what `crawler demo`
  runs), simulated time over its own `wall_time_s` (the control loop, without env creation and
  planning); beside it the same actions replayed open loop through `env.step`, and
  `AnalyticController.predict` alone on the recorded observations; and, interleaved with it,
  the C controller's `ctl_step` (`controllers/c`, double, built at first use; SKIP without a C
  compiler) called through ctypes on the same observations converted to its measurement
  structs before the clock starts, and its `EmbeddedController.predict` (the conversions
  included).
- **6 Training.** `crawler_env.rl.train.train` with its `TrainArgs` defaults but
  `total_timesteps`, run for n and 2n env steps in a temporary directory: rate = Δsteps / Δwall
  of the two runs (steps and wall time as `train` reports them), so start-up cancels.
- **7 Gait block.** `controllers.gait.planner.plan_configuration_change` once per held-out task (25
  per region; 5 with `--quick`) after a warm-up plan: median and 95th percentile; then
  `crawler_env.runs.crawl.run_gait("inchworm")` over 4 cycles (1 with `--quick`), simulated time
  over its control loop's wall time, median over the rounds.
- **8 Locomotion training.** As section 6, on `CrawlerLocomotion-v0`.
- **9 Batch backends.** `crawler_env.runs.evaluation.compare` with the command's defaults (the
  analytic, planner and RL controllers on the held-out set and the p = 1 map, one batch;
  `--quick`: 8 episodes, the small map, the analytic controller), once each: on a local Ray
  instance of 2 CPUs started for the call (what `--ray` pays), in this process, on a process
  pool of 2, then twice on one Ray instance kept running (`batch.session`), timing the second:
  its workers have imported the package, as on a running cluster (`--ray-address`).
- **10 Robustness sweep.** `crawler_env.sweeps.robustness.bench_sweep_level`: one level of
  `crawler robustness` (masses at ±30 %) with every controller of its defaults on its default
  tasks, on a process pool of 2 workers, pool start included; the default sweep's time is
  projected as that × the number of its levels (nominal included).
"""


def run_benchmarks(cfg: BenchConfig, progress: Callable[[str], None] | None = None) -> BenchReport:
    """Run every section; ``progress`` receives one line per section."""
    say = progress or (lambda _msg: None)
    report = BenchReport(
        config=cfg,
        machine=machine_info(),
        started=datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
    )
    start = time.perf_counter()
    cpu_start = cpu_times()
    env = make(ENV_ID, **DEMO_ENV_KWARGS)
    try:
        say(f"[bench 1/{_SECTIONS}] raw physics (recording the demo maneuver first)")
        rec = record_demo(env)
        u = cast("CrawlerEnv", env.unwrapped)
        report.rows += env_rows.bench_physics(u.model, rec, u.frame_skip, cfg)
        say(f"[bench 2/{_SECTIONS}] env.step: ours vs {SWIMMER_ID}")
        report.rows += env_rows.bench_env_step(env, rec, cfg)
        say(f"[bench 3/{_SECTIONS}] vector env, 1 and 2 async workers")
        report.rows += env_rows.bench_vector(cfg)
        say(f"[bench 4/{_SECTIONS}] corrector")
        report.rows += corrector_rows.bench_corrector(cfg)
        say(f"[bench 5/{_SECTIONS}] closed loop, `crawler demo` maneuver")
        report.rows += env_rows.bench_closed_loop(env, rec, cfg)
    finally:
        env.close()
    say(f"[bench 6/{_SECTIONS}] PPO training")
    report.rows += training_rows.bench_training(cfg)
    say(f"[bench 7/{_SECTIONS}] gait block: planner and gaits")
    report.rows += (
        gait_rows.bench_planner(cfg) + gait_rows.bench_gaits(cfg) + gait_rows.bench_optimizer(cfg)
    )
    say(f"[bench 8/{_SECTIONS}] PPO training on the locomotion and goal envs, the stage env")
    report.rows += training_rows.bench_locomotion_training(cfg)
    say(f"[bench 9/{_SECTIONS}] batch backends: process pool and Ray")
    report.rows += gait_rows.bench_backends(cfg)
    say(f"[bench 10/{_SECTIONS}] robustness sweep: one level, projected to the default levels")
    report.rows += sweep_rows.bench_sweep_level(cfg)
    report.wall_s = time.perf_counter() - start
    if hasattr(os, "getloadavg"):  # other processes on the machine, the main source of noise
        report.machine["load average (1, 5, 15 min) at end"] = load_average()
    steal = steal_share(cpu_start, cpu_times())
    if steal is not None:  # a virtual machine's host taking the CPUs: the other source
        report.machine["CPU steal during the run"] = f"{100 * steal:.1f} % of CPU time"
    return report


def _fmt(x: float | None, digits: int = 3) -> str:
    if x is None or not math.isfinite(x):
        return "–"
    return f"{x:,.0f}" if abs(x) >= 10**digits else f"{x:.{digits}g}"


_COLUMNS = ("#", "measurement", "value", "unit", "ratio", "ratio of", "target", "status", "note")


def _cells(row: Row) -> tuple[str, ...]:
    return (
        row.key,
        row.name,
        _fmt(row.value),
        row.unit,
        _fmt(row.ratio),
        row.ratio_of,
        row.target,
        row.status,
        row.note,
    )


def format_table(rows: list[Row]) -> str:
    """The rows as a plain-text table (the notes left out)."""
    cells = [_COLUMNS[:-1], *(_cells(r)[:-1] for r in rows)]
    width = [max(len(c[i]) for c in cells) for i in range(len(cells[0]))]
    return "\n".join(
        "  ".join(c.ljust(w) for c, w in zip(line, width, strict=True)).rstrip() for line in cells
    )


def markdown(report: BenchReport, command: str) -> str:
    """``BENCHMARKS.md``: the table, the method, the machine and the exact command."""
    cfg = report.config
    lines = [
        "# Benchmarks",
        "",
        f"Measured by `crawler bench` (`crawler_env/bench/`) on {report.started}, "
        f"{report.wall_s:.0f} s in all{' (--quick sizes)' if cfg.quick else ''}: "
        f"{cfg.repeats} interleaved rounds per section after a warm-up round. PASS/MISS "
        "compare with the targets; INFO rows have none.",
        "",
        "## Results",
        "",
        "| " + " | ".join(_COLUMNS) + " |",
        "|" + "|".join("---" for _ in _COLUMNS) + "|",
    ]
    lines += ["| " + " | ".join(_cells(r)) + " |" for r in report.rows]
    lines += ["", "## How it is measured", "", METHOD.rstrip(), "", "## Machine", ""]
    lines += [f"- {k}: {v}" for k, v in report.machine.items()]
    lines += ["", "## Command", "", "```", command, "```", ""]
    return "\n".join(lines)


def write_markdown(report: BenchReport, path: str | os.PathLike[str], command: str) -> Path:
    """Write ``markdown(report, command)`` to ``path`` atomically."""
    with atomic_open(path, encoding="utf-8") as fh:
        fh.write(markdown(report, command))
    return Path(path)
