"""The benchmark's shared types and measures, below its sections: the sizes of a run
(``BenchConfig``), a row of the table (``Row``) and its status rule (``status``), the report,
interleaved rounds and paired ratios, the training-throughput measure, the machine."""

from __future__ import annotations

import contextlib
import dataclasses
import importlib
import importlib.metadata
import os
import platform
import tempfile
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar, TypeVar

import numpy as np

from controllers.validation import check_int

TARGET_TRAINING = 2500.0  # PPO env steps per second


@dataclass(frozen=True)
class BenchConfig:
    """Sizes of one benchmark run.

    Attributes:
        repeats: Timed rounds per section (values are medians over them), in [1, 100].
        steps: Control steps per timed block of sections 1-3 and 5, in [10, 10000] (the env
            blocks are capped at one episode: 500 steps for the demo, 1,000 for Swimmer-v5;
            the vector-env blocks are not, about 2 ms per step and round).
        training_steps: n of the training row (runs n and 2n PPO steps), in [0, 1e6] (3e6
            steps are 20 min); 0 skips the row.
        quick: The ``--quick`` preset (recorded in the report).

    ``seconds`` estimates the run's wall time (the largest sizes: about 80 min).
    """

    repeats: int = 7
    steps: int = 500
    training_steps: int = 16384
    quick: bool = False

    BOUNDS: ClassVar[dict[str, tuple[int, int]]] = {
        "repeats": (1, 100),
        "steps": (10, 10_000),
        "training_steps": (0, 1_000_000),
    }

    def __post_init__(self) -> None:
        for name, (low, high) in self.BOUNDS.items():
            check_int(name, getattr(self, name), low, high)

    @property
    def seconds(self) -> float:
        """Estimated wall time of the run on 2 cores [s] (fixed set-up, rounds, training)."""
        # measured: 11 s for 3 rounds of 1,000 steps, 14 s for 7 of 500, without training
        rounds = (self.repeats + 1) * (0.8 + 2e-3 * self.steps)
        training = 3 * self.training_steps / TARGET_TRAINING + 10.0 if self.training_steps else 0.0
        gaits = 2.0 + 0.5 * self.repeats  # section 7: the planner's tasks, a crawl per round
        backends = 20.0 if self.quick else 140.0  # section 9: five `compare` runs
        sweep = 3.0 if self.quick else 40.0  # section 10, one level of the sweep
        stage_env = 1.0 + 0.005 * self.steps  # row 8c: steps / 25 decisions at ~13/s
        # training: rows 6a, 8a, 8b
        return 5.0 + rounds + 3 * training + gaits + backends + sweep + stage_env

    @classmethod
    def preset(cls, quick: bool = False, **overrides: int | None) -> BenchConfig:
        """The full or ``--quick`` sizes, with any non-None ``overrides`` applied."""
        sizes: dict = {"repeats": 3, "steps": 100, "training_steps": 0} if quick else {}
        sizes.update({k: v for k, v in overrides.items() if v is not None})
        return cls(quick=bool(quick), **sizes)


@dataclass(frozen=True)
class Row:
    """One line of the results table."""

    key: str
    name: str
    value: float | None  # None: not measured (status SKIP)
    unit: str
    ratio: float | None = None
    ratio_of: str = ""  # what the ratio divides, e.g. "ours / Swimmer-v5"
    target: str = ""
    status: str = "INFO"  # PASS, MISS, INFO or SKIP
    note: str = ""


@dataclass
class BenchReport:
    """Rows, machine and timing of one run."""

    config: BenchConfig
    rows: list[Row] = field(default_factory=list)
    machine: dict[str, str] = field(default_factory=dict)
    started: str = ""
    wall_s: float = 0.0


_Key = TypeVar("_Key")


def interleave(
    cases: Mapping[_Key, Callable[[], float | tuple[float, ...]]], repeats: int
) -> dict[_Key, np.ndarray]:
    """Run every case once per round, in order, after a warm-up round; return each one's values."""
    for case in cases.values():
        case()
    values: dict[_Key, list[float | tuple[float, ...]]] = {name: [] for name in cases}
    for _ in range(repeats):
        for name, case in cases.items():
            values[name].append(case())
    return {name: np.array(v) for name, v in values.items()}


def paired_ratio(a: np.ndarray, b: np.ndarray) -> float:
    """Median over the rounds of a / b."""
    return float(np.median(np.asarray(a) / np.asarray(b)))


def median(x: np.ndarray) -> float:
    """The median of ``x`` as a float."""
    return float(np.median(x))


def status(ok: bool) -> str:
    """The status rule of every row with a target: PASS when it is met, else MISS."""
    return "PASS" if ok else "MISS"


def median_time_s(fn: Callable[[], object], repeats: int, inner: int = 1) -> float:
    """Median over ``repeats`` of the time of one call, each repeat averaging ``inner`` calls."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(inner):
            fn()
        times.append((time.perf_counter() - start) / inner)
    return float(np.median(times))


def measure_training_throughput(total_timesteps: int, env: str | None = None) -> float | None:
    """PPO env steps per second of ``crawler_env.rl.train`` with its defaults (on ``env``, its
    default when None); None if it is missing.

    Contract: ``crawler_env.rl.train`` has a ``TrainArgs`` dataclass with a ``total_timesteps``
    field and ``train(args)``. It runs for n and 2n steps in a temporary working directory (so
    relative output folders land there) and returns Δsteps / Δwall between the two runs, so
    start-up costs cancel. The steps and wall time are the ones ``train`` reports when it
    returns a summary with ``trained_steps`` and ``wall_time_s`` (or a model with
    ``num_timesteps``: Stable-Baselines3 rounds up to whole rollouts), else n and the call's time.
    """
    try:
        module = importlib.import_module("crawler_env.rl.train")
    except ModuleNotFoundError as exc:
        if exc.name != "crawler_env.rl.train":
            raise
        return None
    if total_timesteps < 1:
        raise ValueError(f"total_timesteps must be >= 1, got {total_timesteps}")
    runs = []
    with tempfile.TemporaryDirectory(prefix="crawler-bench-") as tmp:
        for n in (total_timesteps, 2 * total_timesteps):
            folder = Path(tmp, f"steps_{n}")  # a fresh working directory per run
            folder.mkdir()
            with contextlib.chdir(folder):
                args = dataclasses.replace(module.TrainArgs(), total_timesteps=n)
                if env is not None:
                    args = dataclasses.replace(args, env=env)
                start = time.perf_counter()
                try:
                    result = module.train(args)
                except KeyboardInterrupt:  # its checkpoints go with the temporary folder
                    raise KeyboardInterrupt("during the training row") from None
                runs.append(_steps_and_wall(result, n, time.perf_counter() - start))
    (n1, t1), (n2, t2) = runs
    if n2 > n1 and t2 > t1:
        return (n2 - n1) / (t2 - t1)
    return n2 / t2  # timing noise swamped the difference: the plain rate, start-up included


def _steps_and_wall(result: object, n: int, wall_s: float) -> tuple[int, float]:
    if isinstance(result, Mapping) and {"trained_steps", "wall_time_s"} <= result.keys():
        return int(result["trained_steps"]), float(result["wall_time_s"])
    return int(getattr(result, "num_timesteps", n)), wall_s


def cpu_times() -> list[int] | None:
    """The aggregate ``cpu`` line of /proc/stat (jiffies), None where there is none."""
    with contextlib.suppress(OSError, ValueError, IndexError):
        return [int(x) for x in Path("/proc/stat").read_text().splitlines()[0].split()[1:]]
    return None


def steal_share(before: list[int] | None, after: list[int] | None) -> float | None:
    """Share of CPU time the hypervisor took (``steal``, 8th field) between two readings."""
    if not before or not after or len(before) < 8 or len(after) < 8:
        return None
    total = sum(after[:8]) - sum(before[:8])  # user..steal; guest time is inside user
    return (after[7] - before[7]) / total if total > 0 else None


def machine_info() -> dict[str, str]:
    """CPU, cores, Python, library versions and BLAS threading variables, as seen from here."""
    cpu = platform.processor() or platform.machine()
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
    info = {
        "CPU": cpu,
        "cores": f"{os.cpu_count()} logical, {usable} usable by this process",
        "platform": platform.platform(),
        "Python": f"{platform.python_implementation()} {platform.python_version()}",
    }
    for dist in ("numpy", "mujoco", "gymnasium", "torch", "stable-baselines3"):
        try:
            info[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            info[dist] = "not installed"
    blas = sorted(k for k in os.environ if k.startswith("OPENBLAS"))
    for key in (*blas, "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        info[key] = os.environ.get(key, "unset")
    if not blas:
        info["OPENBLAS_*"] = "none set"
    if hasattr(os, "getloadavg"):
        info["load average (1, 5, 15 min) at start"] = load_average()
    return info


def load_average() -> str:
    """The 1, 5 and 15 min load averages, as text."""
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())
