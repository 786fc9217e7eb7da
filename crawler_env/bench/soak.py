"""Soak test: many env steps with resets, reporting resident-memory growth."""

from __future__ import annotations

import gc
import os
import time

import numpy as np

from controllers.validation import check_int
from crawler_env import ENV_ID, make

MAX_STEPS = 10_000_000
"""Most steps of one soak: about 50 min at 3,500 steps/s (memory stays flat)."""


def rss_bytes() -> int:
    """Resident set size of this process (Linux /proc, else ru_maxrss)."""
    try:
        with open(f"/proc/{os.getpid()}/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except OSError:  # pragma: no cover - non-Linux
        import resource

        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def soak(steps: int, seed: int = 0, warmup_steps: int = 2_000, progress: bool = False) -> dict:
    """Run ``steps`` random-action env steps (resetting at episode ends) after a warm-up.

    Memory is read after the warm-up (caches, allocator pools filled) and at the end; growth is
    reported relative to the warm-up reading. ``steps`` in [1, ``MAX_STEPS``], ``warmup_steps``
    in [0, 1e6].
    """
    check_int("steps", steps, 1, MAX_STEPS)
    check_int("warmup_steps", warmup_steps, 0, 1_000_000)
    env = make(ENV_ID, disable_env_checker=True)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    episodes = 0

    def run(n: int, bar=None) -> None:
        nonlocal episodes
        for i in range(n):
            _, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 5).astype(np.float32))
            if terminated or truncated:
                env.reset()
                episodes += 1
            if bar is not None and i % 1000 == 999:
                bar.update(1000)

    run(warmup_steps)
    gc.collect()
    start_rss = rss_bytes()
    start = time.perf_counter()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=steps, desc="soak", unit="step")
    run(steps, bar)
    if bar is not None:
        bar.close()
    wall = time.perf_counter() - start
    gc.collect()
    end_rss = rss_bytes()
    env.close()
    return {
        "steps": steps,
        "episodes": episodes,
        "wall_time_s": wall,
        "steps_per_second": steps / wall,
        "rss_start_mb": start_rss / 2**20,
        "rss_end_mb": end_rss / 2**20,
        "rss_growth_rel": (end_rss - start_rss) / start_rss,
    }


MAX_CRAWL_CYCLES = 1_100
"""Most cycles of one crawl soak: one episode (``MAX_EPISODE_S``) of 3 s cycles."""
MAX_EPISODE_S = 3600.0
"""The longest episode a locomotion env allows."""


def crawl_soak(
    cycles: int = 1000, gait: str = "inchworm", warmup_cycles: int = 50, progress: bool = False
) -> dict:
    """``cycles`` cycles of a straight two-stage gait in one episode: failed stages, the
    pose's drift off the commanded line (the start's heading through the start's pose) over
    the distance, and resident memory from the end of ``warmup_cycles`` to the end.

    The gait controller keeps a log entry per stage; nothing else grows with the run."""
    from controllers.gait.catalogue import GAITS
    from crawler_env import LOCOMOTION_ENV_ID
    from crawler_env.common.budget import progress as progress_bar
    from crawler_env.control.gait_controller import GaitController
    from crawler_env.model.params import RobotParams
    from crawler_env.runs.crawl import STAGES_PER_CYCLE, gait_settings
    from crawler_env.runs.rollout import rollout

    check_int("cycles", cycles, 1, MAX_CRAWL_CYCLES)
    check_int("warmup_cycles", warmup_cycles, 0, cycles - 1)
    if gait not in GAITS or GAITS[gait].seeks_goal:
        raise ValueError(f"gait must be a gait without a goal, got {gait!r}")
    settings = gait_settings(RobotParams(), 1.3, 0.2)
    probe = GAITS[gait](settings, None, cycles)
    cycle_s = probe.nominal_cycle_s() or 3.0
    episode_s = cycles * cycle_s + 60.0
    if episode_s > MAX_EPISODE_S:
        raise ValueError(
            f"cycles={cycles} of {gait} take {episode_s:.0f} s, beyond one episode's "
            f"{MAX_EPISODE_S:.0f} s: at most {int((MAX_EPISODE_S - 60.0) / cycle_s)} cycles"
        )
    env = make(
        LOCOMOTION_ENV_ID,
        action_mode="absolute",
        episode_time_s=episode_s,
        disable_env_checker=True,
    )
    controller = GaitController.for_env(env, lambda goal: GAITS[gait](settings, goal, cycles))
    state: dict = {"start": None, "lateral": 0.0, "rss_warm": None}
    bar = progress_bar(total=cycles, desc="crawl soak", unit="cycle", enabled=progress)

    def hook(env_, obs, action, info) -> None:
        x, y, h = info.get("x_m", 0.0), info.get("y_m", 0.0), info.get("heading_deg", 0.0)
        if state["start"] is None:
            state["start"] = (x, y, np.radians(h))
            return
        x0, y0, h0 = state["start"]
        lateral = -np.sin(h0) * (x - x0) + np.cos(h0) * (y - y0)
        state["lateral"] = max(state["lateral"], abs(float(lateral)))
        state["along"] = float(np.cos(h0) * (x - x0) + np.sin(h0) * (y - y0))
        done_cycles = max(controller.stage_index - 1, 0) // STAGES_PER_CYCLE
        if state["rss_warm"] is None and done_cycles >= warmup_cycles:
            gc.collect()
            state["rss_warm"] = rss_bytes()
        if done_cycles > bar.n:
            bar.update(done_cycles - bar.n)

    begin = time.perf_counter()
    with bar:
        episode = rollout(
            env, controller, history=False, on_step=hook, stop=lambda: controller.done
        )
    wall = time.perf_counter() - begin
    gc.collect()
    end_rss = rss_bytes()
    env.close()
    failed = [s for s in controller.stages if s.impossible]
    along = state.get("along", 0.0)
    warm = state["rss_warm"] or end_rss
    sim_s = float(episode.final_info.get("time_s", 0.0))
    return {
        "gait": gait,
        "cycles": cycles,
        "stages_run": len(controller.stages) - len(failed),
        "failed_stages": len(failed),
        "stopped": controller.stopped,
        "distance_m": along,
        "max_lateral_drift_m": state["lateral"],
        "drift_rel": state["lateral"] / max(abs(along), 1e-9),
        "sim_time_s": sim_s,
        "wall_time_s": wall,
        "real_time_factor": sim_s / wall,
        "rss_warm_mb": warm / 2**20,
        "rss_end_mb": end_rss / 2**20,
        "rss_growth_rel": (end_rss - warm) / warm,
    }
