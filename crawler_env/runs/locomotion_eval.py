"""Evaluation on the locomotion envs: the gait block against the RL policy (``crawler
compare-gaits``).

Both run the same episodes: the forward task (``CrawlerLocomotion-v0``, 20 s) and held-out
goals (``CrawlerGoal-v0``, 60 s) drawn with a fixed seed from the env's own distribution
(distance uniform in [0.25, 3] BL, bearing and heading uniform), and a grid of goal positions
(heading 0) for the success maps. Every episode is a batch item (``crawler_env.runs.batch``).

Measures per episode: success (the env's: within 3 % of BL and 3°), speed in BL/s (forward:
along the initial heading over the episode; goal: the straight-line distance to the goal over
the time taken), BL per switch cycle (displacement over the number of fixed → free → fixed round
trips of the support that switches most: one per cycle of a straight inchworm), cost of transport
E / (m g d), the largest slip of a fixed support relative to l^0, energy and time.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from crawler_env import GOAL_ENV_ID, LOCOMOTION_ENV_ID
from crawler_env.envs.goal import TOLERANCES
from crawler_env.envs.locomotion import GOAL_DISTANCE_BL
from crawler_env.model.params import DEFAULT_BODY_LENGTH_M
from crawler_env.runs.rollout import rollout

if TYPE_CHECKING:
    from crawler_env.envs.base import CrawlerEnv

GOAL_SEED = 20_201_120
"""Seed of the held-out goals (none of training's: those come from the env's own draws)."""
FORWARD_SEEDS = (0,)
"""The forward task starts from the same state every episode (no reset noise): one episode."""
MAP_STEP_BL = 0.8
"""Spacing of the success maps' goal grid (positions with 0.25 <= r <= 3 BL, heading 0)."""


@dataclass(frozen=True)
class LocomotionJob:
    """One episode as a batch item."""

    controller: str
    env_id: str
    goal: tuple[float, float, float] | None  # x_m, y_m, heading_deg (goal task)
    seed: int = 0
    model: str | None = None


@dataclass(frozen=True)
class LocomotionMetrics:
    """What one episode measured (SI units; BL = Σ l_i^0)."""

    controller: str
    env_id: str
    goal: tuple[float, float, float] | None
    success: bool
    time_s: float
    displacement_bl: float  # forward: along the initial heading; goal: from the start
    speed_bl_per_s: float
    switches: int
    switch_cycles: float
    bl_per_switch_cycle: float | None
    cost_of_transport: float | None
    max_slip_fixed_rel: float
    energy_j: float
    final_distance_bl: float | None
    final_heading_error_deg: float | None
    steps: int
    wall_time_s: float
    first_within_s: dict[str, float | None] | None = None
    """Goal task: the first time [s] the pose came within each level of the tolerance ladder
    (``crawler_env.envs.goal.TOLERANCES``), None where it never did."""


_CACHE: dict[tuple, tuple] = {}


def run_job(job: LocomotionJob) -> LocomotionMetrics:
    """Run one ``LocomotionJob`` (the env and the controller built once per process)."""
    from crawler_env.control.registry import load_controller, make_env

    key = (job.controller, job.env_id, job.model)
    if key not in _CACHE:
        spec = load_controller(job.controller, job.model, env=job.env_id)
        env = make_env(job.controller, spec, job.env_id)
        _CACHE[key] = (env, spec.make(env))
    env, controller = _CACHE[key]
    return run_episode(env, controller, job)


def run_episode(env, controller, job: LocomotionJob, on_step=None) -> LocomotionMetrics:
    """One episode of ``controller`` on ``env`` (made for it) and its measures; ``on_step``
    is called as ``rollout``'s hook too."""
    u = env.unwrapped
    modes: list[list[float]] = []
    structure = u.observation_structure.get("support_modes")  # none in the stage env's

    within: dict[str, float | None] = dict.fromkeys(TOLERANCES)

    def record(env_, obs, action, info) -> None:
        if isinstance(obs, dict):  # a goal-conditioned env's
            obs = obs["observation"]
        if structure is not None:
            modes.append(obs[structure].tolist())
        if job.goal is not None and "distance_to_goal_bl" in info:
            for level, (tol_bl, tol_deg) in TOLERANCES.items():
                if within[level] is None and (
                    info["distance_to_goal_bl"] <= tol_bl and info["heading_error_deg"] <= tol_deg
                ):
                    within[level] = float(info["time_s"])
        if on_step is not None:
            on_step(env_, obs, action, info)

    options = None if job.goal is None else {"goal": job.goal}
    if hasattr(controller, "reset"):
        controller.reset()
    episode = rollout(
        env, controller, seed=job.seed, options=options, history=False, on_step=record
    )
    info = episode.final_info
    bl = float(u.l0_m.sum())
    t = float(info["time_s"])  # every goal and locomotion env reports its simulated time
    x0, y0 = episode.reset_info["x_m"], episode.reset_info["y_m"]
    x, y = info["x_m"], info["y_m"]
    if job.goal is None:
        displacement = (x - x0) / bl
        speed = displacement / t
    else:
        displacement = math.hypot(x - x0, y - y0) / bl
        straight = math.hypot(job.goal[0] - x0, job.goal[1] - y0) / bl
        speed = straight / t if info.get("is_success") else 0.0
    m = np.array(modes)
    per_support = np.abs(np.diff(m, axis=0)).sum(axis=0) if len(m) > 1 else np.zeros(4)
    cycles = float(info.get("switch_cycles", per_support.max() / 2.0))  # round trips of the
    # support switching most (the stage env counts them inside its steps)
    cot = info.get("cost_of_transport")
    return LocomotionMetrics(
        controller=job.controller,
        env_id=job.env_id,
        goal=job.goal,
        success=bool(info.get("is_success", False)) if job.goal is not None else displacement > 0,
        time_s=t,
        displacement_bl=float(displacement),
        speed_bl_per_s=float(speed),
        switches=int(info.get("switches", 0)),
        switch_cycles=cycles,
        bl_per_switch_cycle=float(abs(displacement) / cycles) if cycles > 0 else None,
        cost_of_transport=None if cot is None or not math.isfinite(cot) else float(cot),
        max_slip_fixed_rel=float(info.get("max_slip_fixed_m", 0.0)) / float(u.l0_m.mean()),
        energy_j=float(info.get("energy_j", 0.0)),
        final_distance_bl=None if job.goal is None else float(info["distance_to_goal_bl"]),
        final_heading_error_deg=None if job.goal is None else float(info["heading_error_deg"]),
        steps=episode.steps,
        wall_time_s=episode.wall_time_s,
        first_within_s=None if job.goal is None else within,
    )


def held_out_goals(
    n: int, body_length_m: float = DEFAULT_BODY_LENGTH_M, seed: int = GOAL_SEED
) -> list[tuple[float, float, float]]:
    """``n`` goals (x_m, y_m, heading_deg) from the goal env's distribution, seeded."""
    rng = np.random.default_rng(seed)
    goals = []
    for _ in range(n):
        r = float(rng.uniform(*GOAL_DISTANCE_BL)) * body_length_m
        bearing, heading = rng.uniform(-math.pi, math.pi, 2)
        goals.append((r * math.cos(bearing), r * math.sin(bearing), math.degrees(heading)))
    return goals


def map_goals(
    body_length_m: float = DEFAULT_BODY_LENGTH_M, step_bl: float = MAP_STEP_BL
) -> list[tuple[float, float, float]]:
    """The success maps' goals: a square grid of positions within the goal range, heading 0."""
    ticks = np.arange(-3.0, 3.0 + 1e-9, step_bl)
    ticks = ticks - ticks.mean()
    out = []
    for gy in ticks:
        for gx in ticks:
            r = math.hypot(gx, gy)
            if GOAL_DISTANCE_BL[0] <= r <= GOAL_DISTANCE_BL[1]:
                out.append((float(gx * body_length_m), float(gy * body_length_m), 0.0))
    return out


def jobs_for(
    controller: str,
    goals: Sequence[tuple[float, float, float]],
    *,
    forward_model: str | None = None,
    goal_model: str | None = None,
) -> list[LocomotionJob]:
    """The forward episodes (``FORWARD_SEEDS``) and one goal episode per goal for
    ``controller``, each task with its own policy file (None: the shipped one)."""
    return [
        LocomotionJob(controller, LOCOMOTION_ENV_ID, None, seed, forward_model)
        for seed in FORWARD_SEEDS
    ] + [LocomotionJob(controller, GOAL_ENV_ID, goal, 0, goal_model) for goal in goals]


def summarize(episodes: Sequence[LocomotionMetrics]) -> dict:
    """Means over the forward episodes and over the goal episodes of one controller."""

    def mean(values) -> float | None:
        vals = [v for v in values if v is not None]
        return float(np.mean(vals)) if vals else None

    forward = [e for e in episodes if e.goal is None]
    goal = [e for e in episodes if e.goal is not None]
    reached = [e for e in goal if e.success]
    out: dict[str, dict[str, Any]] = {}
    if forward:
        out["forward"] = {
            "episodes": len(forward),
            "speed_bl_per_s": mean(e.speed_bl_per_s for e in forward),
            "bl_per_switch_cycle": mean(e.bl_per_switch_cycle for e in forward),
            "switches": mean(e.switches for e in forward),
            "cost_of_transport": mean(e.cost_of_transport for e in forward),
            "max_slip_fixed_rel": max(e.max_slip_fixed_rel for e in forward),
            "energy_j": mean(e.energy_j for e in forward),
            "time_s": mean(e.time_s for e in forward),
        }
    if goal:
        out["goal"] = {
            "episodes": len(goal),
            "success_rate": len(reached) / len(goal),
            "success_within_slip_rate": sum(e.max_slip_fixed_rel <= 0.01 for e in reached)
            / len(goal),
            "time_to_goal_s": mean(e.time_s for e in reached),
            "speed_bl_per_s": mean(e.speed_bl_per_s for e in reached),
            "bl_per_switch_cycle": mean(e.bl_per_switch_cycle for e in reached),
            "cost_of_transport": mean(e.cost_of_transport for e in reached),
            "max_slip_fixed_rel": max(e.max_slip_fixed_rel for e in goal),
            "mean_max_slip_fixed_rel": mean(e.max_slip_fixed_rel for e in goal),
            "energy_j": mean(e.energy_j for e in reached),
            "final_distance_bl": mean(e.final_distance_bl for e in goal),
            "success_by_level": {
                level: sum(_within(e, level) is not None for e in goal) / len(goal)
                for level in TOLERANCES
            },
            "time_to_goal_by_level_s": {
                level: mean(_within(e, level) for e in goal) for level in TOLERANCES
            },
        }
    return out


def _within(e: LocomotionMetrics, level: str) -> float | None:
    return None if e.first_within_s is None else e.first_within_s.get(level)


def as_dicts(episodes: Sequence[LocomotionMetrics]) -> list[dict]:
    return [asdict(e) for e in episodes]


def _goal_xy(e: LocomotionMetrics) -> list[float]:
    assert e.goal is not None  # a map's episodes are of the goal task
    return [e.goal[0], e.goal[1]]


def plot_maps(
    maps: dict[str, list[LocomotionMetrics]], path, body_length_m: float = DEFAULT_BODY_LENGTH_M
):
    """One panel per controller: each goal of the grid as a dot, reached or not."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from crawler_env.common.io import atomic_path

    fig, axes = plt.subplots(1, len(maps), figsize=(4.6 * len(maps), 4.4), squeeze=False)
    for ax, (name, episodes) in zip(axes[0], maps.items(), strict=True):
        ok = np.array([_goal_xy(e) for e in episodes if e.success]) / body_length_m
        bad = np.array([_goal_xy(e) for e in episodes if not e.success]) / body_length_m
        if len(ok):
            ax.scatter(ok[:, 0], ok[:, 1], s=60, c="tab:green", marker="o", label="reached")
        if len(bad):
            ax.scatter(bad[:, 0], bad[:, 1], s=60, c="tab:red", marker="x", label="missed")
        for r in GOAL_DISTANCE_BL:
            ax.add_patch(plt.Circle((0, 0), r, fill=False, color="0.6", lw=0.8))
        ax.plot([-0.5, 0.5], [0, 0], "k-", lw=3)  # the robot at the start, along +x
        rate = np.mean([e.success for e in episodes])
        ax.set_title(f"{name}: {rate:.0%} of {len(episodes)} goals (heading 0)", fontsize=10)
        ax.set_aspect("equal")
        ax.set_xlim(-3.2, 3.2)
        ax.set_ylim(-3.2, 3.2)
        ax.set_xlabel("goal x [BL]")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("goal y [BL]")
    axes[0][0].legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path


def support_pattern(controller: str, model: str | None = None, seconds: float = 6.0) -> dict:
    """The first ``seconds`` of the forward task: time, support modes (steps, 4) and x."""
    from crawler_env.control.registry import load_controller, make_env

    spec = load_controller(controller, model, env=LOCOMOTION_ENV_ID)
    env = make_env(controller, spec, LOCOMOTION_ENV_ID)
    try:
        ctrl = spec.make(env)
        u = cast("CrawlerEnv", env.unwrapped)
        s = u.observation_structure
        steps = round(seconds / u.dt)
        episode = rollout(env, ctrl, seed=FORWARD_SEEDS[0], max_steps=steps)
        modes = np.array([o[s["support_modes"]] for o in episode.obs])
        x = np.array([episode.reset_info["x_m"]] + [i["x_m"] for i in episode.infos])
        t = np.arange(len(modes)) * u.dt
        return {
            "t_s": t,
            "modes": modes,
            "x_m": x,
            "body_length_m": float(u.l0_m.sum()),
        }
    finally:
        env.close()


def plot_patterns(patterns: dict[str, dict], path):
    """The support-switching pattern of each controller (red: fixed) over its displacement."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from crawler_env.common.io import atomic_path
    from crawler_env.model import consts

    fig, axes = plt.subplots(
        len(patterns), 1, figsize=(9, 2.2 * len(patterns)), sharex=True, squeeze=False
    )
    for ax, (name, p) in zip(axes[:, 0], patterns.items(), strict=True):
        t, modes = p["t_s"], p["modes"]
        for k in range(4):
            fixed = modes[:, k] > 0.5
            ax.fill_between(
                t, k - 0.4, k + 0.4, where=fixed, color=consts.RGBA_FIXED[:3], step="post", lw=0
            )
            ax.fill_between(
                t,
                k - 0.4,
                k + 0.4,
                where=~fixed,
                color=consts.RGBA_FREE[:3],
                alpha=0.35,
                step="post",
                lw=0,
            )
        ax.set_yticks(range(4), [f"O{k + 1}" for k in range(4)])
        ax.invert_yaxis()
        twin = ax.twinx()
        twin.plot(t, (p["x_m"] - p["x_m"][0]) / p["body_length_m"], "k-", lw=1.2)
        twin.set_ylabel("x [BL]")
        ax.set_title(
            f"{name}: supports (red fixed, blue free) and forward displacement", fontsize=10
        )
    axes[-1, 0].set_xlabel("t [s]")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path


def record_forward(
    controller: str,
    rrd_path=None,
    gif_path=None,
    model: str | None = None,
    gif_seconds: float = 8.0,
) -> LocomotionMetrics:
    """One forward episode of ``controller``, written to a Rerun recording (supports coloured
    by mode, their traces) and/or an animated GIF of its first ``gif_seconds``
    (``crawler_env.viz.video``)."""
    from crawler_env.control.registry import load_controller, make_env

    spec = load_controller(controller, model, env=LOCOMOTION_ENV_ID)
    env = make_env(controller, spec, LOCOMOTION_ENV_ID)
    try:
        if rrd_path is not None:
            from crawler_env.viz.recording import RerunRecorder

            env = RerunRecorder(env, rrd_path, recording_name=f"crawler {controller} forward")
        ctrl = spec.make(env)
        job = LocomotionJob(controller, LOCOMOTION_ENV_ID, None, FORWARD_SEEDS[0], model)
        if gif_path is None:
            return run_episode(env, ctrl, job)
        from crawler_env.viz.video import FrameGrabber

        with FrameGrabber(until_s=gif_seconds) as grab:
            metrics = run_episode(env, ctrl, job, on_step=grab)
            grab.save(gif_path)
        return metrics
    finally:
        env.close()


def record_goal(
    controller: str,
    env_id: str,
    goal: tuple[float, float, float],
    gif_path,
    model: str | None = None,
) -> LocomotionMetrics:
    """One goal episode of ``controller`` on ``env_id`` as an animated GIF (the chase camera
    of ``crawler_env.viz.video`` keeps the robot in frame)."""
    from crawler_env.control.registry import load_controller, make_env
    from crawler_env.viz.video import FrameGrabber

    spec = load_controller(controller, model, env=env_id)
    env = make_env(controller, spec, env_id)
    try:
        ctrl = spec.make(env)
        job = LocomotionJob(controller, env_id, goal, 0, model)
        with FrameGrabber(speedup=4.0) as grab:
            metrics = run_episode(env, ctrl, job, on_step=grab)
            grab.save(gif_path)
        return metrics
    finally:
        env.close()
