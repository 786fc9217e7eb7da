"""Task: crawl, with the friction of every support in the action, ``CrawlerLocomotion``.

The robot's distinguishing feature is that the controller switches the friction of each
support (eq. 2). Here the action holds the five drives and one friction command per support,
so a learner can discover a gait, and the analytic gait block
(``crawler_env.control.gait_controller``) drives the same env. Two tasks: ``"forward"``
(crawl along the initial heading as fast as possible) and ``"goal"`` (reach a pose (x, y, heading)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces, utils

from controllers.gait.stages import SupportMode, body_pose
from controllers.validation import check_choice, check_scalar, check_vector
from crawler_env.envs.base import CrawlerEnv, Measured, ResetSpec
from crawler_env.model import physics, scenes

TASKS = ("forward", "goal")
OBS_SIZE = 39
FRICTION_THRESHOLD = 0.0
"""A support is fixed (f_max) when its friction command is above this, else free (f_min)."""
GOAL_DISTANCE_BL = (0.25, 3.0)
"""Distance of a drawn goal from the start, in body lengths."""
REWARD_TERMS = ("forward", "progress", "heading", "slip", "effort", "limit", "success")
RESET_OPTIONS = frozenset({"goal", "perturbation"})
MAX_TIME_S = 3600.0


def check_goal(goal: Any, body_length_m: float) -> tuple[float, float, float]:
    """(x [m], y [m], heading [rad]) of a goal given as (x_m, y_m, heading_deg), or
    ``ValueError`` naming what is wrong: non-finite, farther than 3 BL, heading beyond ±360°."""
    x, y, heading_deg = check_vector("goal", goal, 3)
    reach = GOAL_DISTANCE_BL[1] * body_length_m
    if math.hypot(x, y) > reach + 1e-12:
        raise ValueError(
            f"goal=({x:g}, {y:g}) is {math.hypot(x, y) / body_length_m:.3g} BL "
            f"from the start; allowed: within {GOAL_DISTANCE_BL[1]:g} BL "
            f"({reach:.3g} m)"
        )
    check_scalar("goal heading_deg", heading_deg, -360.0, 360.0)
    return x, y, math.radians(heading_deg)


@dataclass(frozen=True)
class LocomotionConfig:
    """The locomotion tasks' time, goal tolerances, reward weights and goal spread (see the
    class docstring's table), validated."""

    episode_time_s: float = 20.0
    goal_tol_bl: float = 0.03
    goal_tol_heading_deg: float = 3.0
    w_forward: float = 10.0
    w_progress: float = 10.0
    w_heading: float = 2.0
    w_slip: float = 100.0
    w_effort: float = 1.0
    w_limit: float = 1.0
    w_success: float = 100.0
    goal_spread: float = 1.0

    def __post_init__(self) -> None:
        check_scalar("episode_time_s", self.episode_time_s, 0.0, MAX_TIME_S, lo_open=True)
        check_scalar("goal_tol_bl", self.goal_tol_bl, 0.0, 3.0, lo_open=True)
        check_scalar("goal_tol_heading_deg", self.goal_tol_heading_deg, 0.0, 180.0, lo_open=True)
        for name in REWARD_TERMS:
            check_scalar(f"w_{name}", getattr(self, f"w_{name}"), 0.0, 1e6)
        check_scalar("goal_spread", self.goal_spread, 0.0, 1.0, lo_open=True)


class CrawlerLocomotionEnv(CrawlerEnv, utils.EzPickle):
    r"""Crawl on the plane, switching the friction of each support.

    Registered as ``CrawlerLocomotion-v0`` (task "forward", 20 s) and ``CrawlerGoal-v0``
    (task "goal", 60 s).

    The chain starts straight along +x, its midpoint at the origin, every link at l^0 and
    every support fixed. BL = Σ l_i^0 is the body length; the robot's pose is the midpoint of
    O1 and O4 and the heading of O4 − O1 (``controllers.gait.stages.body_pose``).

    ## Action space
    ``Box(-1, 1, (9,), float32)``: entries 0-4 drive the five drives exactly as in
    ``CrawlerReconfigure`` (``action_mode`` "delta" rates by default, or "absolute"
    setpoints); entries 5-8 are the friction commands of O1..O4: a support is fixed (f_max)
    when its command is > ``FRICTION_THRESHOLD`` (0), else free (f_min). A switch takes effect
    on the next physics step with the instant switch of eq. (2) (the default), or ramps over
    the pads' engagement and release times (``RobotParams.switch_engage_s``,
    ``switch_release_s``; the observation's ``support_modes`` show it). For libraries with hybrid
    actions, ``crawler_env.envs.wrappers.HybridAction`` offers ``Dict(drives=Box(5),
    supports=MultiBinary(4))``.

    ## Observation space
    ``Box(-inf, inf, (39,), float64)``; ``observation_structure`` names the slices:

    | idx   | name          | observation                                          | unit  |
    |-------|---------------|------------------------------------------------------|-------|
    | 0-2   | l_rel         | (l_i − l_i^0) / l_i^0                                | –     |
    | 3-5   | phi           | φ_i, absolute link angles (+x: the initial heading)    | rad   |
    | 6-7   | theta         | θ2 = φ2 − φ1, θ3 = φ3 − φ2 (the rotary drives)        | rad   |
    | 8-10  | dl_rel        | (dl_i/dt) / l_i^0                                    | 1/s   |
    | 11-13 | dphi          | dφ_i/dt                                              | rad/s |
    | 14-17 | support_modes | engagement w of O1..O4: 1 fixed, 0 free (between:    | –     |
    |       |               | a pad switching, ``CrawlerEnv.support_engagement``)  |       |
    | 18-21 | contact       | 1 when the support touches the floor                 | –     |
    | 22-25 | slip          | |O_k − anchor_k| / l^0 of a fixed support (0 when free) | –   |
    | 26-29 | goal          | goal in the robot's frame: Δx/BL, Δy/BL, cos Δψ, sin Δψ | –    |
    | 30-34 | setpoints     | drive setpoints, normalised as the absolute action   | –     |
    | 35    | time          | t / episode_time_s                                   | –     |
    | 36-38 | velocity      | the pose's velocity in its frame: v_x/BL, v_y/BL, ω   | 1/s   |

    The forward task's goal entries are 0, 0 and the initial heading in the robot's frame.

    ## Rewards
    ``reward = forward + progress + heading + slip + effort + limit + success``, each in
    ``info["reward_<term>"]``:

    - forward (task "forward"): ``w_forward · v / BL``, v the pose's velocity along the initial
      heading [m/s];
    - progress, heading (task "goal"): ``w_progress`` times the rate at which the distance
      to the goal falls [BL/s], and ``w_heading`` times the rate at which |Δψ| falls [rad/s]
      (rates, as the forward term: a straight crawl earns the same on both tasks);
    - slip: ``−w_slip · Σ_fixed |ΔO_k| / l^0``, how far the fixed supports moved this step;
    - effort: ``−w_effort · Σ |F v| dt`` [J];
    - limit: ``−w_limit ·`` (actions beyond ±1 and the soft stroke-limit penetration);
    - success (task "goal"): ``w_success`` on the step that reaches the goal.

    ## Episode end
    Task "goal": success when the pose is within ``goal_tol_bl`` · BL and
    ``goal_tol_heading_deg`` of the goal (terminates). Both tasks: the ``TimeLimit``
    (``episode_time_s`` / dt steps: 1000 for ``CrawlerLocomotion-v0``, 3000 for
    ``CrawlerGoal-v0``) and ``sim_unstable``.

    ## Goals
    Drawn at reset (task "goal"): distance uniform in ``GOAL_DISTANCE_BL`` = [0.25, 3] BL,
    bearing and heading uniform in [−180°, 180°) (with ``goal_spread`` k < 1, a curriculum's
    narrower draw: distance in [0.25, 0.25 + 2.75 k] BL, bearing and heading within ±180 k°);
    or ``reset(options={"goal": (x_m, y_m, heading_deg)})`` with |(x, y)| <= 3 BL. A scene
    with walls (``scene=SceneParams(...)`` or a file from ``models/scenes``) sets its own goal,
    the far end of its passage.

    ## Info
    ``x_m``, ``y_m``, ``heading_deg`` (the pose), ``distance_to_goal_bl``,
    ``heading_error_deg``, ``slip_m`` (4), ``max_slip_fixed_m``, ``energy_j``,
    ``cost_of_transport`` (energy / (m g d), d the distance the pose moved from the start),
    ``switches`` (friction switches commanded so far), ``is_success``, ``sim_unstable``,
    ``time_s``, ``support_modes_commanded`` (4: 1 fixed, 0 free), ``support_friction`` (4:
    each support's friction coefficient now) and the reward terms.

    ## Arguments
    ``config``, a frozen ``LocomotionConfig`` (``CrawlerLocomotionEnv.default_config()``):
    the rows below from ``episode_time_s`` on are its fields, keyword arguments too (a keyword
    replaces the config's field).

    | argument | default | meaning |
    |---|---|---|
    | task | "forward" | "forward" or "goal" |
    | goal | None | a fixed goal (x_m, y_m, heading_deg) for task "goal"; None draws one |
    | episode_time_s | 20 (goal: 60) | the episode's length (the ``TimeLimit``), in (0, 3600] |
    | goal_tol_bl, goal_tol_heading_deg | 0.03, 3 | success tolerances (task "goal") |
    | w_forward, w_progress, w_heading | 10, 10, 2 | reward weights, each in [0, 1e6] |
    | w_slip, w_effort, w_limit, w_success | 100, 1, 1, 100 | reward weights, each in [0, 1e6] |
    | goal_spread | 1 | share of the goal distribution drawn (task "goal"), in (0, 1] |
    | (the robot base's) | | ``xml_file``, ``scene``, ``robot_params``, ``action_mode``, ... |

    ## Version history
    - v0: initial release.
    """

    CONFIG = LocomotionConfig
    EPISODE_SECONDS_ARGS = ("episode_time_s",)

    reset_options = RESET_OPTIONS
    reward_terms: tuple[str, ...] = REWARD_TERMS
    observation_structure = {  # noqa: RUF012
        "l_rel": slice(0, 3),
        "phi": slice(3, 6),
        "theta": slice(6, 8),
        "dl_rel": slice(8, 11),
        "dphi": slice(11, 14),
        "support_modes": slice(14, 18),
        "contact": slice(18, 22),
        "slip": slice(22, 26),
        "goal": slice(26, 30),
        "setpoints": slice(30, 35),
        "time": slice(35, 36),
        "velocity": slice(36, 39),
    }

    def __init__(
        self,
        task: str = "forward",
        goal: tuple[float, float, float] | None = None,
        config: LocomotionConfig | None = None,
        **kwargs: Any,
    ) -> None:
        config, kwargs = self.split_config(config, kwargs)
        utils.EzPickle.__init__(self, task=task, goal=goal, config=config, **kwargs)
        self.task = check_choice("task", task, TASKS)
        self.fixed_goal = None if goal is None else check_vector("goal", goal, 3)
        self.config = config
        self.episode_time_s = config.episode_time_s
        self.goal_tol_bl = config.goal_tol_bl
        self.goal_tol_heading_rad = math.radians(config.goal_tol_heading_deg)
        self._w = tuple(getattr(config, f"w_{name}") for name in REWARD_TERMS)
        self.goal_spread = config.goal_spread
        CrawlerEnv.__init__(self, **kwargs)
        info = scenes.scene_info(self.model)
        self._scene_goal = None if info is None else info.goal
        self.body_length_m = float(self.l0_m.sum())
        self.total_mass_kg = float(self.model.body_subtreemass[0])
        self._fixed_cmd = [m is SupportMode.FIXED for m in self._modes]

    def _observation_space(self) -> spaces.Space:
        return spaces.Box(-np.inf, np.inf, (OBS_SIZE,), np.float64)

    def _set_action_space(self) -> spaces.Box:
        self.action_space = spaces.Box(-1.0, 1.0, (9,), np.float32)
        return self.action_space

    # --- reset ------------------------------------------------------------------------------------

    def _reset_task(self, options: dict[str, Any]):
        self.goal = self._choose_goal(options)
        return ResetSpec(
            np.zeros(3),
            np.asarray(self.params.dl_max_m),
            np.asarray(self.params.dl_min_m),
            (SupportMode.FIXED,) * 4,
            (-0.5 * float(self.l0_m.sum()), 0.0),
        )  # the midpoint at the origin

    def _choose_goal(self, options: dict[str, Any]) -> tuple[float, float, float] | None:
        if self.task == "forward":
            if "goal" in options:
                raise ValueError("reset option 'goal' is for task='goal'")
            return None
        bl = float(self.l0_m.sum())
        if "goal" in options or self.fixed_goal is not None:
            return check_goal(options.get("goal", self.fixed_goal), bl)
        if self._scene_goal is not None:  # a scene with walls carries its own goal
            return check_goal(self._scene_goal, bl)
        lo, hi = GOAL_DISTANCE_BL
        k = self.goal_spread
        r = float(self.np_random.uniform(lo, lo + k * (hi - lo))) * bl
        bearing, heading = self.np_random.uniform(-k * math.pi, k * math.pi, 2)
        return r * math.cos(bearing), r * math.sin(bearing), float(heading)

    def _reset_observation(self) -> np.ndarray:
        self._bl = float(self.l0_m.sum())
        self._switches = 0
        self._fixed_cmd = [m is SupportMode.FIXED for m in self._modes]
        m = self._measure_now()
        self._start_pose = self._pose_of(m.supports)
        self._pose = self._start_pose
        self._goal_error = self._errors(self._pose)
        self._success = False
        return self._obs(m, (0.0, 0.0, 0.0))

    def _reset_info(self) -> dict[str, Any]:
        x, y, h = self._pose
        distance, heading_error = self._errors(self._pose)
        return {
            "x_m": x,
            "y_m": y,
            "heading_deg": math.degrees(h),
            "time_s": 0.0,
            "distance_to_goal_bl": distance,
            "heading_error_deg": math.degrees(heading_error),
            "energy_j": 0.0,
            "switches": 0,
            "is_success": False,
            "sim_unstable": False,
            "max_slip_fixed_m": 0.0,
            "goal": None
            if self.goal is None
            else (self.goal[0], self.goal[1], math.degrees(self.goal[2])),
            **self._support_info(),
        }

    # --- step -------------------------------------------------------------------------------------

    def _commands(self, act: list[float]) -> None:
        wanted = [a > FRICTION_THRESHOLD for a in act[5:9]]
        if wanted != self._fixed_cmd:
            self._switches += sum(w != f for w, f in zip(wanted, self._fixed_cmd, strict=True))
            self._fixed_cmd = wanted
            self.set_support_modes(wanted)

    def _pose_of(self, supports) -> tuple[float, float, float]:
        return body_pose(supports)

    def _errors(self, pose: tuple[float, float, float]) -> tuple[float, float]:
        """(distance to the goal [BL], |heading error| [rad]); zeros for the forward task."""
        if self.goal is None:
            return 0.0, 0.0
        gx, gy, gh = self.goal
        dh = (gh - pose[2] + math.pi) % (2.0 * math.pi) - math.pi
        return math.hypot(gx - pose[0], gy - pose[1]) / self._bl, abs(dh)

    def _task_step(self, act: list[float], beyond: float, m: Measured):
        pose = self._pose_of(m.supports)
        before = self._pose
        self._pose = pose
        dt = self._dt
        velocity = (
            (pose[0] - before[0]) / dt,
            (pose[1] - before[1]) / dt,
            ((pose[2] - before[2] + math.pi) % (2.0 * math.pi) - math.pi) / dt,
        )
        w_forward, w_progress, w_heading, w_slip, w_effort, w_limit, w_success = self._w
        h0 = self._start_pose[2]
        forward = velocity[0] * math.cos(h0) + velocity[1] * math.sin(h0)
        distance, heading_error = self._errors(pose)
        reached = (
            self.goal is not None
            and distance <= self.goal_tol_bl
            and heading_error <= self.goal_tol_heading_rad
        )
        first = reached and not self._success
        self._success = self._success or reached
        excess = sum(abs(x) - 1.0 for x in act if x > 1.0 or x < -1.0)
        terms = (
            w_forward * forward / self._bl if self.goal is None else 0.0,
            w_progress * (self._goal_error[0] - distance) / dt,
            w_heading * (self._goal_error[1] - heading_error) / dt,
            -w_slip * m.fixed_step_slip / self._l0_mean,
            -w_effort * m.energy_step,
            -w_limit * (excess + beyond + m.overtravel),
            w_success * float(first),
        )
        self._goal_error = (distance, heading_error)
        moved = math.hypot(pose[0] - self._start_pose[0], pose[1] - self._start_pose[1])
        cot = physics.cost_of_transport(
            self._energy, self.total_mass_kg, physics.gravity_m_s2(self.model), moved
        )
        cot = math.inf if cot is None else cot
        info = {f"reward_{k}": v for k, v in zip(REWARD_TERMS, terms, strict=True)}
        info.update(
            {
                "x_m": pose[0],
                "y_m": pose[1],
                "heading_deg": math.degrees(pose[2]),
                "distance_to_goal_bl": distance,
                "heading_error_deg": math.degrees(heading_error),
                "slip_m": np.array(m.slip),
                "max_slip_fixed_m": self._max_slip_fixed,
                "energy_j": self._energy,
                "cost_of_transport": cot,
                "switches": self._switches,
                "is_success": self._success,
                "sim_unstable": False,
                "time_s": self._time,
                **self._support_info(),
            }
        )
        return (
            self._obs(m, velocity),
            float(sum(terms)),
            bool(reached and self.goal is not None),
            info,
        )

    def _obs(self, m: Measured, velocity: tuple[float, float, float]) -> np.ndarray:
        l01, l02, l03 = self._l0
        phi, dl = m.phi, m.dl
        x, y, h = self._pose
        c, s = math.cos(h), math.sin(h)
        if self.goal is None:
            dh = self._start_pose[2] - h
            goal = (0.0, 0.0, math.cos(dh), math.sin(dh))
        else:
            gx, gy, gh = self.goal
            dx, dy = gx - x, gy - y
            goal = (
                (c * dx + s * dy) / self._bl,
                (-s * dx + c * dy) / self._bl,
                math.cos(gh - h),
                math.sin(gh - h),
            )
        vx, vy, w = velocity
        slip = [m.slip[k] / self._l0_mean if self._fixed_obs[k] else 0.0 for k in range(4)]
        touching = set(self.data.contact.geom[: self.data.ncon].ravel().tolist())
        contact = [1.0 if g in touching else 0.0 for g in self.idx.support_of_geom]
        return np.array(
            [
                (m.l[0] - l01) / l01,
                (m.l[1] - l02) / l02,
                (m.l[2] - l03) / l03,
                phi[0],
                phi[1],
                phi[2],
                phi[1] - phi[0],
                phi[2] - phi[1],
                dl[0] / l01,
                dl[1] / l02,
                dl[2] / l03,
                *m.dphi,
                *self._support_obs,
                *contact,
                *slip,
                *goal,
                *self._setpoints_obs(),
                self._time / self.episode_time_s,
                (c * vx + s * vy) / self._bl,
                (-s * vx + c * vy) / self._bl,
                w,
            ],
            dtype=np.float64,
        )
