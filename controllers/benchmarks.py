"""Timings of the reference-input block, reusable by a benchmark suite (pure numpy)."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from controllers.corrector import paper_task, plan
from controllers.regions import boundary_sweep, phi_grid_deg

FIG9_P = (0.5, 1.0, 2.0)


def _median_s(fn: Callable[[], object], repeats: int, inner: int = 1) -> float:
    """Median over ``repeats`` of the time of one call, each repeat averaging ``inner`` calls."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(inner):
            fn()
        times.append((time.perf_counter() - start) / inner)
    return float(np.median(times))


def bench_corrector(quick: bool = False) -> dict[str, dict[str, float]]:
    """Time one 1,000-sample trajectory, the Fig. 9 set, the Fig. 10 sweep and a 3-sample plan.

    The 3-sample plan (the fewest ``plan`` takes) is the fixed cost of the block's numpy calls,
    the floor under any trajectory.

    Fig. 9 set: p = 0.5, 1, 2 × φ* = 10°..170° at 1° (161 values), boundaries to 1e-4.
    Fig. 10 sweep: p = 0.2..2 at 0.1 (19 values) on the same grid.

    Returns:
        {name: {"median_s", "target_s" (NaN when none), "repeats"}}.
    """
    task = paper_task(30.0, 0.16, 1.0)          # the busiest case: stages 2, 1, 3, 1, 2
    grid = phi_grid_deg(10.0, 170.0, 1.0)
    p_fig10 = np.round(np.arange(0.2, 2.0 + 1e-9, 0.1), 10)
    reps = (3, 1, 1) if quick else (15, 3, 2)
    plan(task, 1000)                            # warm-up
    cases = {
        "trajectory_1000": (lambda: plan(task, 1000), 1e-4, reps[0], 20),
        "fig9_set": (lambda: boundary_sweep(np.array(FIG9_P), grid), 0.5, reps[1], 1),
        "fig10_sweep": (lambda: boundary_sweep(p_fig10, grid), float("nan"), reps[2], 1),
        "trajectory_3": (lambda: plan(task, 3), float("nan"), reps[0], 20),
    }
    return {name: {"median_s": _median_s(fn, repeats, inner), "target_s": target,
                   "repeats": float(repeats)}
            for name, (fn, target, repeats, inner) in cases.items()}
