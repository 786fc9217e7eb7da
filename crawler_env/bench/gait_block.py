"""Sections 7 and 9 of ``crawler bench``: the gait block (planning time, a gait in closed
loop) and the batch backends (process pool and Ray)."""

from __future__ import annotations

import time

import numpy as np

from crawler_env.bench.common import (
    BenchConfig,
    Row,
    status,
)

TARGET_PLAN_MEDIAN_S = 0.050


TARGET_PLAN_P95_S = 0.200


TARGET_GAIT_REAL_TIME = 50.0  # simulated seconds per wall-clock second


TARGET_RAY_OVERHEAD = 1.20  # Ray over the process pool, same work


def bench_planner(cfg: BenchConfig) -> list[Row]:
    """Section 7a-b: planning time of the gait block's planner on the held-out tasks."""
    from controllers.gait.planner import plan_configuration_change
    from crawler_env.model.params import RobotParams
    from crawler_env.runs.evaluation import held_out_tasks

    tasks = [t.corrector_task(np.ones(3)) for t in held_out_tasks(5 if cfg.quick else 25)]
    hinge = RobotParams().hinge_range_rad
    plan_configuration_change(tasks[0], hinge)  # warm-up
    times = []
    for task in tasks:
        start = time.perf_counter()
        plan_configuration_change(task, hinge)
        times.append(time.perf_counter() - start)
    median, p95 = float(np.median(times)), float(np.percentile(times, 95))
    note = f"{len(tasks)} held-out tasks (every region), one plan each"
    return [
        Row(
            "7a",
            "planner, median per task",
            1e3 * median,
            "ms",
            median / TARGET_PLAN_MEDIAN_S,
            "time / target",
            "<= 50 ms",
            status(median <= TARGET_PLAN_MEDIAN_S),
            note,
        ),
        Row(
            "7b",
            "planner, 95th percentile",
            1e3 * p95,
            "ms",
            p95 / TARGET_PLAN_P95_S,
            "time / target",
            "<= 200 ms",
            status(p95 <= TARGET_PLAN_P95_S),
            note,
        ),
    ]


def bench_gaits(cfg: BenchConfig) -> list[Row]:
    """Section 7c: a gait in closed loop (``crawler crawl --gait inchworm``), simulated time
    per wall-clock second of its control loop."""
    from crawler_env.runs.crawl import run_gait

    cycles = 1 if cfg.quick else 4
    rates = []
    for _ in range(cfg.repeats):
        result = run_gait("inchworm", cycles=cycles)  # the gait block's stage time and settle
        rates.append(float(result.t_s[-1]) / result.wall_time_s)
    rate = float(np.median(rates))
    return [
        Row(
            "7c",
            "gait in closed loop, `crawler crawl --gait inchworm`",
            rate,
            "sim s / s",
            rate / TARGET_GAIT_REAL_TIME,
            "rate / target",
            ">= 50",
            status(rate >= TARGET_GAIT_REAL_TIME),
            f"{cycles} cycles, median of {cfg.repeats}",
        )
    ]


def bench_optimizer(cfg: BenchConfig) -> list[Row]:
    """Section 7d: ``crawler optimize-gait``'s throughput, gait evaluations (3 cycles each in
    closed loop) per minute in one process."""
    from crawler_env.sweeps.optimize_gait import optimize

    try:
        import cma  # noqa: F401
    except ImportError:
        return [
            Row(
                "7d",
                "optimize-gait, gait evaluations per minute",
                None,
                "1/min",
                status="SKIP",
                note="needs the cma package (the optimize extra)",
            )
        ]
    budget = 12 if cfg.quick else 40
    start = time.perf_counter()
    result = optimize("inchworm", "speed", budget=budget)
    wall = time.perf_counter() - start
    rate = 60.0 * len(result.evaluations) / wall
    return [
        Row(
            "7d",
            "optimize-gait, gait evaluations per minute",
            rate,
            "1/min",
            note=f"inchworm template, {len(result.evaluations)} evaluations in 1 process",
        )
    ]


def bench_backends(cfg: BenchConfig) -> list[Row]:
    """Section 9: ``crawler compare`` with its defaults (three controllers on the held-out
    set and the p = 1 map; ``--quick``: 8 episodes and the small map, the analytic controller)
    in 1 process, on a process pool of 2, on a local Ray instance of 2 CPUs started for the run
    (``--ray``: its start and shutdown included) and on one already running with its workers
    up (what ``--ray-address`` finds on a cluster)."""
    from crawler_env.runs.batch import Backend, session
    from crawler_env.runs.evaluation import compare

    kwargs = (
        {"controllers": ["analytic"], "episodes": 8, "grid": "small"}
        if cfg.quick
        else {"controllers": ["analytic", "planner", "rl"]}
    )

    def timed(backend: Backend) -> float:
        start = time.perf_counter()
        compare(backend=backend, progress=False, **kwargs)
        return time.perf_counter() - start

    try:
        import ray  # noqa: F401
    except ImportError:
        cold_s = warm_s = None
    else:
        ray2 = Backend("ray", workers=2)
        cold_s = timed(ray2)  # `crawler compare --ray`: the instance started for the run
    one, two = timed(Backend("local")), timed(Backend("process", workers=2))
    if cold_s is not None:
        with session(ray2):  # a running instance, as a cluster's `--ray-address` finds it
            timed(ray2)  # its workers' first imports
            warm_s = timed(ray2)
    note = "`crawler compare`" + (" --quick sizes" if cfg.quick else " defaults")
    rows = [
        Row("9a", "crawler compare, 1 process", one, "s", note=note),
        Row(
            "9b",
            "crawler compare, process pool of 2",
            two,
            "s",
            one / two,
            "speed-up over 1 worker",
            note=note,
        ),
    ]
    if cold_s is None:
        rows += [
            Row(
                key,
                name,
                None,
                "s",
                status="SKIP",
                note="ray is not installed (pip install 'telescopic-crawler[cluster]')",
            )
            for key, name in (
                ("9c", "crawler compare on a running Ray instance"),
                ("9d", "crawler compare --ray"),
            )
        ]
        return rows
    assert warm_s is not None  # timed on the running instance above
    rows += [
        Row(
            "9c",
            "crawler compare on a running Ray instance of 2 CPUs",
            warm_s,
            "s",
            warm_s / two,
            "Ray / process pool",
            "<= 1.2",
            status(warm_s / two <= TARGET_RAY_OVERHEAD),
            note + "; the instance and its workers up, as on a cluster",
        ),
        Row(
            "9d",
            "crawler compare --ray (a local instance of 2 CPUs)",
            cold_s,
            "s",
            cold_s / two,
            "Ray / process pool",
            note=note + "; Ray's start and "
            f"shutdown included: {cold_s - warm_s:.1f} s more than on a running one",
        ),
    ]
    return rows
