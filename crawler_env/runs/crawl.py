"""Gaits in closed-loop physics: ``crawler crawl`` and ``crawler goto`` run here.

A run is one ``CrawlerLocomotion`` episode driven by the gait controller; the result holds
the pose and the supports at every step, the stages as the gait block ran them, and the
measures a gait is judged by: displacement per cycle in body lengths (BL = Σ l_i^0), speed,
heading change, slip of every fixed support in every stage, energy and cost of transport,
against the quasi-static prediction of the kinematics.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, cast

import gymnasium as gym
import numpy as np

from controllers.gait.catalogue import (
    GAITS,
    SETTLE_RANGE_S,
    SETTLE_S,
    STAGE_TIME_RANGE_S,
    STAGE_TIME_S,
    GaitSettings,
)
from controllers.gait.stages import Gait, GoalGait
from controllers.validation import check_scalar
from crawler_env import GOAL_ENV_ID, LOCOMOTION_ENV_ID, make
from crawler_env.common.io import atomic_path
from crawler_env.control.gait_controller import GaitController
from crawler_env.model import consts, physics
from crawler_env.model.lumped import lumped_chain
from crawler_env.model.params import DEFAULT_BODY_LENGTH_M
from crawler_env.runs.rollout import StepHook, rollout

if TYPE_CHECKING:
    from crawler_env.control.embedded_gait import EmbeddedGaitController
    from crawler_env.envs.locomotion import CrawlerLocomotionEnv

GOTO_TOL_BL = 0.01
"""``crawler goto`` reaches the goal to 1 % of BL ..."""
GOTO_TOL_DEG = 1.0
"""... and 1° of heading."""
STAGES_PER_CYCLE = 2
CRAWL_CONTROLLERS = {"gait": "", "c-gait": "double", "c-gait-float": "float"}
"""The gait blocks ``run_gait`` runs: Python's, and the C library's (its precision)."""


@dataclass
class StageResult:
    """One stage as it ran."""

    name: str
    fixed: tuple[bool, ...]
    duration_s: float
    max_slip_fixed_rel: float  # largest slip of a fixed support in this stage / l^0
    friction_use: float  # largest |F_t| / (f_max N) of a fixed support: its holding margin
    impossible: bool
    message: str
    planning_s: float = 0.0  # the gait block and the reference-input block, before it ran


@dataclass
class CrawlResult:
    """A gait's episode (SI units)."""

    gait: str
    cycles: int
    body_length_m: float
    mass_kg: float
    gravity_m_s2: float
    t_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    pose: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # x, y, heading
    supports_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 4, 2)))
    fixed: np.ndarray = field(default_factory=lambda: np.zeros((0, 4), dtype=bool))
    stage_of_step: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    stages: list[StageResult] = field(default_factory=list)
    energy_j: float = 0.0
    predicted_cycle_m: float | None = None  # the kinematics' displacement per cycle
    predicted_turn_deg: float | None = None  # and heading change per cycle
    wall_time_s: float = 0.0
    reached: bool | None = None
    goal: tuple[float, float, float] | None = None
    replans: int = 0
    stopped: str | None = None  # why the gait ended before its last stage (a stage refused)

    @property
    def displacement_m(self) -> float:
        """How far the pose moved from the start."""
        return float(np.hypot(*(self.pose[-1, :2] - self.pose[0, :2])))

    def summary(self) -> dict:
        """The JSON object of ``crawler crawl --json``."""
        bl, moved, t = self.body_length_m, self.displacement_m, float(self.t_s[-1])
        heading = np.unwrap(self.pose[:, 2])
        return {
            "gait": self.gait,
            "cycles": self.cycles,
            "displacement_m": moved,
            "body_lengths_per_cycle": moved / bl / self.cycles,
            "speed_body_lengths_per_s": moved / bl / t,
            "heading_change_deg_per_cycle": math.degrees(heading[-1] - heading[0]) / self.cycles,
            "predicted_body_lengths_per_cycle": None
            if self.predicted_cycle_m is None
            else self.predicted_cycle_m / bl,
            "predicted_heading_change_deg_per_cycle": self.predicted_turn_deg,
            "max_slip_fixed_rel": max((s.max_slip_fixed_rel for s in self.stages), default=0.0),
            "energy_j": self.energy_j,
            "cost_of_transport": physics.cost_of_transport(
                self.energy_j, self.mass_kg, self.gravity_m_s2, moved
            ),
            "stages": [
                {
                    "name": s.name,
                    "fixed": list(s.fixed),
                    "duration_s": s.duration_s,
                    "max_slip_fixed_rel": s.max_slip_fixed_rel,
                    "friction_use": s.friction_use,
                    "impossible": s.impossible,
                    "message": s.message,
                }
                for s in self.stages
            ],
            "stopped": self.stopped,
            "sim_time_s": t,
            "wall_time_s": self.wall_time_s,
        }


def gait_settings(
    params,
    stage_time_s: float,
    settle_s: float,
    turn_rate_rad_per_s: float = GaitSettings.turn_rate_rad_per_s,
) -> GaitSettings:
    """The gait block's settings for a robot (its pads' switching times and its lumped chain
    included)."""
    settings = GaitSettings(
        l_min_m=params.l_min_m,
        l_max_m=params.l_max_m,
        stage_time_s=stage_time_s,
        settle_s=settle_s,
        turn_rate_rad_per_s=turn_rate_rad_per_s,
        body_length_m=params.body_length_m,
        switch_engage_s=params.switch_engage_s,
        switch_release_s=params.switch_release_s,
    )
    return dataclasses.replace(settings, chain=lumped_chain(params))  # checked first


def run_gait(
    gait: str,
    *,
    cycles: int = 2,
    stage_time_s: float = STAGE_TIME_S,
    settle_s: float = SETTLE_S,
    goal: tuple[float, float, float] | None = None,
    max_time_s: float | None = None,
    env_kwargs: dict | None = None,
    record: str | os.PathLike[str] | None = None,
    walls: list[np.ndarray] | None = None,
    turn_rate_rad_per_s: float = GaitSettings.turn_rate_rad_per_s,
    on_step: StepHook | None = None,
    gait_factory: Callable[[GaitSettings, tuple[float, float, float]], Gait] | None = None,
    gait_block: str = "gait",
    seeks_goal: bool = True,
) -> CrawlResult:
    """Run ``gait`` (a name of ``controllers.gait.catalogue.GAITS``) for ``cycles`` cycles, or, for
    ``goto``, until the goal (x_m, y_m, heading_deg) is reached or ``max_time_s``.

    ``turn_rate_rad_per_s``: a swing lasts at least |Δψ| / this (``GaitSettings``).
    ``on_step``: called as ``rollout``'s hook after reset and every step (a video's frames).
    ``gait_factory``: a goal-seeking gait of one's own, made from the settings and the goal
    in the controller's frame (``gait`` is then its label); like ``goto``, it runs on
    ``CrawlerGoal`` until its ``reached`` or ``max_time_s``; with ``seeks_goal=False`` it is
    a gait without a goal (a gait file's), run on ``CrawlerLocomotion`` until it is done or
    ``max_time_s``.

    ``record``: a ``.rrd`` file to write the episode to (the stages as events, the gait
    block's references as the ghost, ``walls`` drawn).

    ``gait_block``: one of ``CRAWL_CONTROLLERS``: the Python gait block ("gait") or the C
    library's ("c-gait", "c-gait-float": ``crawler_env.control.embedded_gait``)."""
    if gait_block not in CRAWL_CONTROLLERS:
        raise ValueError(f"unknown controller {gait_block!r}; allowed: {list(CRAWL_CONTROLLERS)}")
    if gait_factory is None and gait not in GAITS:
        raise ValueError(f"unknown gait {gait!r}; allowed: {sorted(GAITS)}")
    seeks = seeks_goal if gait_factory is not None else GAITS[gait].seeks_goal
    check_scalar("stage_time_s", stage_time_s, *STAGE_TIME_RANGE_S)
    check_scalar("settle_s", settle_s, *SETTLE_RANGE_S)
    # Room for the slowest stage a gait can ask for (a half turn at the settings' turn
    # rate); the run ends when the gait block says done.
    check_scalar("turn_rate_rad_per_s", turn_rate_rad_per_s, 0.0, 100.0, lo_open=True)
    longest_stage_s = max(stage_time_s, math.pi / turn_rate_rad_per_s)
    params = (env_kwargs or {}).get("robot_params")
    switch_s = 0.0 if params is None else max(*params.switch_engage_s, *params.switch_release_s)
    cycle_s = STAGES_PER_CYCLE * (switch_s + longest_stage_s + settle_s)
    episode_s = max_time_s if max_time_s is not None else cycles * cycle_s + 2 * settle_s
    if params is not None:  # the pads' times against the stage's, before any work
        gait_settings(params, stage_time_s, settle_s, turn_rate_rad_per_s)
    kwargs = {"action_mode": "absolute", "episode_time_s": episode_s, **(env_kwargs or {})}
    if seeks:  # the episode ends where the gait block's tolerances are met
        kwargs.update(goal_tol_bl=GOTO_TOL_BL, goal_tol_heading_deg=GOTO_TOL_DEG)
    env = make(GOAL_ENV_ID if seeks else LOCOMOTION_ENV_ID, **kwargs)
    holder: dict = {}
    try:
        if record is not None:
            env = _recorder(env, record, holder, walls, f"crawler {gait}")
        u = cast("CrawlerLocomotionEnv", env.unwrapped)
        settings = gait_settings(u.params, stage_time_s, settle_s, turn_rate_rad_per_s)
        made: dict[str, Gait] = {}

        def make_gait(goal_in_frame):
            made["gait"] = (
                gait_factory(settings, goal_in_frame)
                if gait_factory is not None
                else GAITS[gait](settings, goal_in_frame, cycles)
            )
            return made["gait"]

        controller: GaitController | EmbeddedGaitController
        if gait_block == "gait":
            controller = GaitController.for_env(env, make_gait)
        else:
            from crawler_env.control.embedded_gait import EmbeddedGaitController

            controller = EmbeddedGaitController.for_env(
                env, make_gait, precision=CRAWL_CONTROLLERS[gait_block]
            )
        holder["controller"] = controller
        result = CrawlResult(
            gait=gait,
            cycles=cycles,
            body_length_m=float(u.l0_m.sum()),
            mass_kg=u.total_mass_kg,
            gravity_m_s2=physics.gravity_m_s2(u.model),
        )
        rows: list[tuple] = []

        def log_step(env_, obs, action, info) -> None:
            rows.append(
                (
                    info.get("time_s", 0.0),
                    (
                        info.get("x_m", math.nan),
                        info.get("y_m", math.nan),
                        math.radians(info.get("heading_deg", math.nan)),
                    ),
                    u.support_positions_m(),
                    [m == "fixed" for m in u.support_modes],
                    info.get("slip_m", np.zeros(4)),
                    controller.stage_index - 1,
                    physics.friction_use(u.model, u.data),
                )
            )
            if on_step is not None:
                on_step(env_, obs, action, info)

        options = None if goal is None else {"goal": goal}
        episode = rollout(
            env,
            controller,
            options=options,
            history=False,
            on_step=log_step,
            stop=lambda: controller.done,
        )
        info = episode.final_info
        result.wall_time_s = episode.wall_time_s
        t, pose, supports, fixed, slip, stage, use = (list(c) for c in zip(*rows, strict=True))
        uses = np.array(use)
        result.t_s, result.pose = np.array(t), np.array(pose)
        result.supports_m, result.fixed = np.array(supports), np.array(fixed)
        result.stage_of_step = np.array(stage)
        result.energy_j = float(info.get("energy_j", 0.0))
        result.stages = _stage_results(
            controller.stages,
            result.stage_of_step,
            np.array(slip),
            uses,
            result.fixed,
            float(u.l0_m.mean()),
            u.dt,
        )
        result.stopped = controller.stopped
        gait_made = made.get("gait")
        prediction = None if gait_made is None else gait_made.predicted_cycle(u.l0_m)
        if prediction is not None:
            result.predicted_cycle_m, turn_rad = prediction
            result.predicted_turn_deg = None if turn_rad is None else math.degrees(turn_rad)
        if seeks:
            final = controller.chain(episode.final_obs)
            goal_gait = cast(GoalGait, made["gait"])
            goal_gait.goal = controller.goal_in_frame(episode.final_obs, final)
            assert u.goal is not None  # the goal task's reset chose one
            result.goal = u.goal[0], u.goal[1], math.degrees(u.goal[2])
            result.reached = goal_gait.reached(final)
            result.replans = getattr(controller, "replans", goal_gait.replans)
        return result
    finally:
        env.close()


def _stage_results(
    logs,
    stage_of_step: np.ndarray,
    slips: np.ndarray,
    uses: np.ndarray,
    fixed: np.ndarray,
    l0_m: float,
    dt_s: float,
) -> list[StageResult]:
    """Each stage's measures: the largest slip of a support while it was commanded fixed
    (over l^0; from where it was fixed) and the largest friction use of one, during the
    steps the stage ran."""
    out = []
    for log in logs:
        steps = stage_of_step == log.index
        held = fixed[steps]
        any_held = bool(held.any())
        out.append(
            StageResult(
                name=log.name,
                fixed=log.fixed,
                duration_s=log.steps * dt_s,
                max_slip_fixed_rel=float(slips[steps][held].max()) / l0_m if any_held else 0.0,
                friction_use=float(uses[steps][held].max()) if any_held else 0.0,
                impossible=log.impossible,
                message=log.message,
                planning_s=log.planning_s,
            )
        )
    return out


def goto_summary(result: CrawlResult) -> dict:
    """The JSON object of ``crawler goto --json``."""
    x, y, h = result.pose[-1]
    assert result.goal is not None  # a goal-seeking run's result
    gx, gy, gh = result.goal
    dh = (gh - math.degrees(h) + 180.0) % 360.0 - 180.0
    return {
        "reached": bool(result.reached),
        "goal": list(result.goal),
        "final_pose": [float(x), float(y), math.degrees(float(h))],
        "position_error_m": float(math.hypot(gx - x, gy - y)),
        "heading_error_deg": float(abs(dh)),
        "stages_run": len(result.stages),
        "replans": result.replans,
        "sim_time_s": float(result.t_s[-1]),
        "wall_time_s": result.wall_time_s,
        "max_slip_fixed_rel": max((s.max_slip_fixed_rel for s in result.stages), default=0.0),
    }


def _recorder(
    env: gym.Env, path: str | os.PathLike[str], holder: dict, walls, name: str
) -> gym.Env:
    """A ``RerunRecorder`` whose reference is the gait controller's (in the world frame)."""
    from crawler_env.viz.recording import RerunRecorder

    state = {"index": -1, "o1": None, "prev_o1": None}
    u = cast("CrawlerLocomotionEnv", env.unwrapped)

    def reference(t_s: float):
        controller = holder.get("controller")
        o1_now = u.support_positions_m()[0]
        prev, state["prev_o1"] = state["prev_o1"], o1_now
        if controller is None or controller.stage_index == 0:
            return None
        if controller.stage_index != state["index"]:  # a new stage: its frame's origin
            state["index"] = controller.stage_index
            state["o1"] = o1_now if prev is None else prev
        ref = controller.reference_at(round(t_s / u.dt))
        if ref is None:
            return None
        l, phi, o1, label = ref
        return l, phi, state["o1"] + o1, controller.stage_index, label

    return RerunRecorder(env, path, recording_name=name, reference=reference, walls=walls)


def plot_paths(
    result: CrawlResult, path: str | Path, walls=None, route=None, title: str | None = None
) -> Path:
    """PNG of the paths of O1..O4 over the floor, the stages marked, the robot drawn at every
    stage start; ``walls`` (polygons) filled, ``route`` (a polyline) dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5))
    colors = ("tab:blue", "tab:orange", "tab:green", "tab:red")
    for k in range(4):
        ax.plot(
            result.supports_m[:, k, 0],
            result.supports_m[:, k, 1],
            lw=1.0,
            color=colors[k],
            label=f"O{k + 1}",
        )
    starts = np.flatnonzero(np.diff(result.stage_of_step, prepend=-2))
    for i in starts:
        pts = result.supports_m[i]
        ax.plot(pts[:, 0], pts[:, 1], "-", color="0.3", lw=1.5, alpha=0.6)
        for k in range(4):
            rgba = consts.RGBA_FIXED if result.fixed[i, k] else consts.RGBA_FREE
            ax.plot(*pts[k], "o", ms=5, color=rgba[:3])
    if walls is not None:
        for poly in walls:
            ax.fill(*np.asarray(poly).T, color="0.6", alpha=0.8)
    if route is not None and len(route):
        ax.plot(*np.asarray(route).T, "--", color="0.2", lw=0.8, label="route")
    if result.goal is not None:
        gx, gy, gh = result.goal
        ax.plot(gx, gy, "k*", ms=12, label="goal")
        ax.arrow(
            gx,
            gy,
            0.08 * math.cos(math.radians(gh)),
            0.08 * math.sin(math.radians(gh)),
            width=0.004,
            color="k",
        )
    s = result.summary()
    ax.set_title(
        title
        or f"{result.gait}: {s['displacement_m']:.3f} m in {s['sim_time_s']:.1f} "
        f"s, {len(result.stages)} stages (red: fixed, blue: free)",
        fontsize=10,
    )
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return Path(path)


GOTO_RANDOM_SEED = 2020
GOTO_DISTANCE_BL = (0.25, 2.95)
"""Range of the distance of ``random_goals`` (inside the goal env's 3 BL)."""


def random_goals(
    n: int, seed: int = GOTO_RANDOM_SEED, body_length_m: float = DEFAULT_BODY_LENGTH_M
) -> list[tuple[float, float, float]]:
    """``n`` seeded goals (x_m, y_m, heading_deg): distance uniform in ``GOTO_DISTANCE_BL``
    BL, bearing and heading uniform."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        r = rng.uniform(*GOTO_DISTANCE_BL) * body_length_m
        bearing = rng.uniform(-math.pi, math.pi)
        out.append(
            (
                float(r * math.cos(bearing)),
                float(r * math.sin(bearing)),
                float(rng.uniform(-180.0, 180.0)),
            )
        )
    return out


GOTO_GAITS = ("goto-planned", "goto", "goto-forward")
"""The goal-seeking gaits of ``crawler goto`` on the open plane, the default first: the
least-time planner over the primitives, goto's rules (the C library's gait block has these)
and the rules without backward crawling."""


def goto_item(
    goal: tuple[float, float, float],
    stage_time_s: float = STAGE_TIME_S,
    settle_s: float = SETTLE_S,
    max_time_s: float = 180.0,
    gait: str = GOTO_GAITS[0],
) -> dict:
    """``crawler goto`` to one goal (a batch item): its JSON object."""
    return goto_summary(
        run_gait(
            gait, stage_time_s=stage_time_s, settle_s=settle_s, goal=goal, max_time_s=max_time_s
        )
    )
