"""The fixation envelope: when does a support at f_max really stay put (assumption 3)?

The paper assumes a support on its f_max pad is fixed and a support on f_min slides, and says it
did not study when this holds. This module runs the paper's maneuver (default φ* = 30°,
Δl_1m = 0.25, p = 1) in closed loop over a grid of maneuver time T, f_max and f_min (the drag of
the free supports, which the fixed ones must resist) and records the largest slip of O1 and O4.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controllers.validation import check_scalar
from crawler_env.envs.reconfigure import ReconfigurationTask
from crawler_env.io import atomic_open, atomic_path
from crawler_env.params import RobotParams

SLIP_LIMIT_REL = 0.005  # the demo's target: 0.5 % of l^0


@dataclass(frozen=True)
class EnvelopePoint:
    """One closed-loop run of the sweep."""

    maneuver_time_s: float
    f_max: float
    f_min: float
    max_slip_fixed_rel: float
    success: bool


def _run_point(args: tuple[float, float, float, tuple[float, float, float]]) -> EnvelopePoint:
    from crawler_env.maneuver import run_maneuver

    t, f_max, f_min, (phi_star, dl1m, p) = args
    params = RobotParams(f_max=f_max, f_min=f_min)
    result = run_maneuver(ReconfigurationTask.from_paper(phi_star, dl1m, p), maneuver_time_s=t,
                          settle_time_s=1.0, env_kwargs={"robot_params": params})
    s = result.summary()
    return EnvelopePoint(t, f_max, f_min, s["max_slip_fixed_rel"], bool(s["success"]))


def sweep(times_s: Sequence[float], f_maxs: Sequence[float], f_mins: Sequence[float],
          task: tuple[float, float, float] = (30.0, 0.25, 1.0), workers: int = 1,
          progress: bool = True) -> list[EnvelopePoint]:
    """Run every (T, f_max, f_min) with f_min <= f_max; other points are skipped."""
    for name, values, lo in (("times_s", times_s, 0.0), ("f_maxs", f_maxs, 0.0),
                             ("f_mins", f_mins, None)):
        if len(values) == 0:
            raise ValueError(f"{name} must not be empty")
        for v in values:
            check_scalar(name, v, 0.0 if lo is None else lo, None, lo_open=lo is not None)
    grid = [(t, fx, fn, task) for t, fx, fn in itertools.product(times_s, f_maxs, f_mins)
            if fn <= fx]
    if workers > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            results = pool.map(_run_point, grid)
            return list(_progress(results, len(grid), progress))
    return list(_progress(map(_run_point, grid), len(grid), progress))


def _progress(it, total: int, enabled: bool):
    if not enabled:
        return it
    from tqdm import tqdm

    return tqdm(it, total=total, desc="fixation envelope", unit="run")


def write_csv(points: Sequence[EnvelopePoint], path: str | Path) -> Path:
    """CSV with one row per run."""
    with atomic_open(path) as fh:
        fh.write("maneuver_time_s,f_max,f_min,max_slip_fixed_rel,success\n")
        for p in points:
            fh.write(f"{p.maneuver_time_s:g},{p.f_max:g},{p.f_min:g},"
                     f"{p.max_slip_fixed_rel:.6g},{int(p.success)}\n")
    return Path(path)


def plot(points: Sequence[EnvelopePoint], path: str | Path) -> Path:
    """One panel per f_min: slip of the fixed supports over (T, f_max), 0.5 % contour."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    f_mins = sorted({p.f_min for p in points})
    times = sorted({p.maneuver_time_s for p in points})
    f_maxs = sorted({p.f_max for p in points})
    fig, axes = plt.subplots(1, len(f_mins), figsize=(4.2 * len(f_mins) + 1.5, 4.4),
                             squeeze=False, sharey=True, layout="constrained")
    norm = LogNorm(vmin=1e-4, vmax=0.5)
    image = None
    for ax, f_min in zip(axes[0], f_mins, strict=True):
        grid = np.full((len(f_maxs), len(times)), np.nan)
        for p in points:
            if p.f_min == f_min:
                grid[f_maxs.index(p.f_max), times.index(p.maneuver_time_s)] = max(
                    p.max_slip_fixed_rel, 1e-4)
        image = ax.pcolormesh(times, f_maxs, grid, norm=norm, cmap="magma_r", shading="nearest")
        if np.isfinite(grid).sum() > 3:
            cs = ax.contour(times, f_maxs, grid, levels=[SLIP_LIMIT_REL], colors="cyan",
                            linewidths=2)
            ax.clabel(cs, fmt={SLIP_LIMIT_REL: "0.5 % l⁰"}, fontsize=8)
        for p in points:
            if p.f_min == f_min and not p.success:
                ax.plot(p.maneuver_time_s, p.f_max, "x", color="white", ms=6)
        ax.set_title(f"f_min = {f_min:g}")
        ax.set_xlabel("maneuver time T [s]")
    axes[0][0].set_ylabel("f_max of the fixed pads [–]")
    fig.colorbar(image, ax=axes[0].tolist(), label="max slip of O1, O4 / l⁰ (× = maneuver failed)")
    fig.suptitle("Fixation envelope: where assumption (3) of the paper holds "
                 "(φ* = 30°, Δl₁ₘ = 0.25, p = 1)")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return Path(path)
