"""The C gait controller (``controllers/c``, ``ctl_gait_controller_*``) in the loop through ctypes.

The C library's gait block runs the cyclic gaits of ``controllers.gait.catalogue`` (``Inchworm``
forward and backward, ``Stepper``: turns and shifts, each step scaled to the links' limits) and
the goal-seeking ``Goto``; at each stage boundary it chooses the next stage from the measured
chain, plans it with the corrector and tracks it with the link control block (eq. 41, with the
disturbance observer), as ``GaitController`` does in Python. This module makes the C gait from
the Python gait object of the same settings (``c_gait``), runs it on ``CrawlerLocomotion`` and
``CrawlerGoal`` with ``GaitController``'s interface (``predict``, ``stages``, ``done``,
``stopped``), and names its stages as the Python gait block does (``stage_name``).
"""

from __future__ import annotations

import ctypes
import math
import time
from collections.abc import Callable
from typing import Any, cast

import numpy as np

from controllers.gait.catalogue import (
    SETTLE_S,
    STAGE_TIME_S,
    GaitSettings,
    Goto,
    Inchworm,
    Stepper,
)
from controllers.gait.stages import ChainState, Gait, anchors_of
from controllers.paper.corrector import motion_message
from controllers.paper.kinematics import chain_points
from crawler_env.control.embedded import STATUS, CError, CLibrary, Real, available
from crawler_env.control.gait_controller import (
    OBSERVATION_KEYS,
    StageLog,
    goal_in_frame,
    measured_chain,
)
from crawler_env.control.registry import ControllerSpec
from crawler_env.model.params import RobotParams

LAW_CODES = {"linear": 0, "quintic": 1}
GAIT_INCHWORM, GAIT_STEPPER, GAIT_GOTO = 0, 1, 2
KIND_NAMES = ("reach ahead", "pull ahead", "reach back", "pull back")
KIND_SWING, KIND_MIDDLE = 4, 5
PURPOSE_NAMES = ("", "turn towards the goal", "turn to the goal's heading", "step onto the goal")
REFUSED_TASK, REFUSED_SINGULAR, REFUSED_HINGE = 1, 2, 3
C_GAITS: dict[type, int] = {Inchworm: GAIT_INCHWORM, Stepper: GAIT_STEPPER, Goto: GAIT_GOTO}
"""The gait classes of ``controllers.gait.catalogue`` with a C twin (``ctl_gait_init_*``)."""


def c_gait_type(gait: Gait) -> int:
    """The C gait type of a Python gait (``C_GAITS``).

    Raises:
        ValueError: the gait's class has no C twin.
    """
    try:
        return C_GAITS[type(gait)]
    except KeyError:
        raise ValueError(
            f"the C gait block runs {', '.join(c.__name__ for c in C_GAITS)} gaits, not "
            f"{type(gait).__name__}"
        ) from None


def gait_structs(real: Real, params: type[ctypes.Structure]) -> dict[str, type[ctypes.Structure]]:
    """ctypes mirrors of the gait part of ``crawler_ctl.h`` (``params``: ``ctl_params``'s)."""

    class Chain(ctypes.Structure):
        _fields_ = [("o1_m", real * 2), ("l_m", real * 3), ("phi_rad", real * 3)]

    class Settings(ctypes.Structure):
        _fields_ = [
            ("l_min_m", real * 3),
            ("l_max_m", real * 3),
            ("stage_time_s", real),
            ("settle_s", real),
            ("margin_m", real),
            ("turn_rate_rad_s", real),
            ("body_length_m", real),
            ("law", ctypes.c_int),
        ]

    class Stage(ctypes.Structure):
        _fields_ = [
            ("fixed", ctypes.c_int * 4),
            ("phi_target_rad", real * 3),
            ("l_target_m", real * 3),
            ("duration_s", real),
            ("settle_s", real),
            ("kind", ctypes.c_int),
            ("purpose", ctypes.c_int),
            ("smaller", ctypes.c_int),
            ("fraction", real),
        ]

    class GotoParams(ctypes.Structure):
        _fields_ = [
            ("tol_bl", real),
            ("tol_rad", real),
            ("approach_m", real),
            ("aim_rad", real),
            ("max_turn_rad", real),
            ("max_stages", ctypes.c_long),
            ("reverse", ctypes.c_int),
            ("recenter_below", real),
        ]

    class GaitState(ctypes.Structure):
        _fields_ = [
            ("s", Settings),
            ("type", ctypes.c_int),
            ("forward", ctypes.c_int),
            ("cycles", ctypes.c_long),
            ("stroke", real),
            ("dx_m", real),
            ("dy_m", real),
            ("dpsi_rad", real),
            ("go", GotoParams),
            ("goal", real * 3),
            ("has_pending", ctypes.c_int),
            ("pending", Stage),
            ("replans", ctypes.c_long),
        ]

    class GaitParams(ctypes.Structure):
        _fields_ = [
            ("ctl", params),
            ("dl_max_m", real * 3),
            ("dl_min_m", real * 3),
            ("observer", ctypes.c_int),
            ("observer_time_s", real),
            ("force_limit", real * 5),
        ]

    class Refusal(ctypes.Structure):
        _fields_ = [
            ("stage", Stage),
            ("reason", ctypes.c_int),
            ("status", ctypes.c_int),
            ("tau", real),
        ]

    class GaitOutput(ctypes.Structure):
        _fields_ = [
            ("setpoint", real * 5),
            ("action", real * 5),
            ("support_fixed", ctypes.c_int * 4),
            ("new_stage", ctypes.c_int),
            ("stage_index", ctypes.c_long),
            ("stage", Stage),
            ("stage_steps", ctypes.c_long),
            ("refused", ctypes.c_int),
            ("refusals", Refusal * 5),
            ("done", ctypes.c_int),
            ("stopped", ctypes.c_int),
            ("replans", ctypes.c_long),
        ]

    return {
        "Chain": Chain,
        "Settings": Settings,
        "Stage": Stage,
        "GotoParams": GotoParams,
        "Gait": GaitState,
        "GaitParams": GaitParams,
        "Refusal": Refusal,
        "GaitOutput": GaitOutput,
    }


class GaitLibrary:
    """The C library with its gait functions typed and the mirrors' sizes checked."""

    def __init__(self, params: RobotParams | None = None, precision: str = "double") -> None:
        self.c = CLibrary.load(params, precision)
        self.lib = self.c.lib
        self.real = self.c.real
        self.types = gait_structs(self.real, self.c.types["Params"])
        for name, struct in (
            ("ctl_gait_size", "Gait"),
            ("ctl_gait_params_size", "GaitParams"),
            ("ctl_gait_output_size", "GaitOutput"),
        ):
            getattr(self.lib, name).restype = ctypes.c_int
            got, want = getattr(self.lib, name)(), ctypes.sizeof(self.types[struct])
            if got != want:
                raise ValueError(f"{name}() = {got}, the ctypes mirror {want}: they disagree")
        self.lib.ctl_gait_controller_size.restype = ctypes.c_int
        self.lib.ctl_gait_largest_step.restype = self.real
        self.lib.ctl_gait_largest_step.argtypes = [
            ctypes.c_void_p,
            ctypes.c_void_p,
            self.real,
            self.real,
            self.real,
        ]
        self.lib.ctl_gait_init_inchworm.argtypes = [
            ctypes.c_void_p,
            ctypes.c_void_p,
            ctypes.c_int,
            ctypes.c_long,
            self.real,
        ]
        self.lib.ctl_gait_init_stepper.argtypes = [
            ctypes.c_void_p,
            ctypes.c_void_p,
            self.real,
            self.real,
            self.real,
            ctypes.c_long,
        ]
        self.lib.ctl_gait_next.argtypes = [
            ctypes.c_void_p,
            ctypes.c_long,
            ctypes.c_void_p,
            ctypes.c_void_p,
            ctypes.c_void_p,
        ]

    def check(self, function: str, code: int) -> None:
        if code != 0:
            raise CError(function, code)

    def settings(self, s: GaitSettings) -> ctypes.Structure:
        """``ctl_gait_settings`` of ``GaitSettings``."""
        out = self.types["Settings"]()
        out.l_min_m[:] = [float(x) for x in s.l_min_m]
        out.l_max_m[:] = [float(x) for x in s.l_max_m]
        out.stage_time_s, out.settle_s, out.margin_m = s.stage_time_s, s.settle_s, s.margin_m
        out.turn_rate_rad_s, out.body_length_m = s.turn_rate_rad_per_s, s.body_length
        out.law = LAW_CODES[s.law]
        return out

    def gait(self, gait: Gait) -> ctypes.Structure:
        """The C gait of a Python ``Inchworm``, ``Stepper`` or ``Goto``."""
        kind = c_gait_type(gait)  # type(gait) is one of C_GAITS' classes, exactly
        g = self.types["Gait"]()
        s = self.settings(cast("Inchworm | Stepper | Goto", gait).settings)
        if kind == GAIT_INCHWORM:
            inchworm = cast(Inchworm, gait)
            code = self.lib.ctl_gait_init_inchworm(
                ctypes.byref(g),
                ctypes.byref(s),
                int(inchworm.forward),
                inchworm.cycles,
                inchworm.stroke,
            )
            self.check("ctl_gait_init_inchworm", code)
        elif kind == GAIT_STEPPER:
            stepper = cast(Stepper, gait)
            code = self.lib.ctl_gait_init_stepper(
                ctypes.byref(g),
                ctypes.byref(s),
                stepper.dx_m,
                stepper.dy_m,
                stepper.dpsi_rad,
                stepper.cycles,
            )
            self.check("ctl_gait_init_stepper", code)
        else:
            goto = cast(Goto, gait)
            go = self.types["GotoParams"](
                goto.tol_bl,
                goto.tol_rad,
                goto.approach_m,
                goto.aim_rad,
                goto.max_turn_rad,
                goto.max_stages,
                int(goto.reverse),
                goto.recenter_below,
            )
            code = self.lib.ctl_gait_init_goto(ctypes.byref(g), ctypes.byref(s), ctypes.byref(go))
            self.check("ctl_gait_init_goto", code)
            self.check(
                "ctl_gait_set_goal",
                self.lib.ctl_gait_set_goal(ctypes.byref(g), self.c.array(goto.goal)),
            )
        return g

    def chain(self, state: ChainState) -> ctypes.Structure:
        c = self.types["Chain"]()
        c.o1_m[:] = [float(x) for x in state.o1_m]
        c.l_m[:] = [float(x) for x in state.l_m]
        c.phi_rad[:] = [float(x) for x in state.phi_rad]
        return c


def stage_name(stage: ctypes.Structure, gait_name: str) -> str:
    """The Python gait block's name of a C stage (``controllers.gait.catalogue``)."""
    if stage.kind < KIND_SWING:
        return KIND_NAMES[stage.kind]
    if stage.purpose == 0:
        k = float(stage.fraction)
        base = gait_name if k in (0.0, 1.0) else f"{gait_name} ({k:.0%} of the step)"
    else:
        base = PURPOSE_NAMES[stage.purpose]
    base += " (smaller)" * stage.smaller
    return f"{base}: {'swing the ends' if stage.kind == KIND_SWING else 'bring the middle'}"


def refusal_message(refusal: ctypes.Structure) -> str:
    """The message module's report of a refused stage."""
    if refusal.reason == REFUSED_SINGULAR:
        return motion_message(float(refusal.tau))
    if refusal.reason == REFUSED_HINGE:
        return "motion impossible: a rotary drive would leave its range"
    return (
        "motion impossible: the corrector refused the stage "
        f"({STATUS.get(refusal.status, refusal.status)})"
    )


class EmbeddedGaitController:
    """The C gait controller on ``CrawlerLocomotion`` / ``CrawlerGoal``, ``GaitController``'s
    interface.

    Args:
        params: The robot's parameters (the C library is built for them).
        gait: A function of the goal (x, y, heading in the controller's frame) giving the
            Python gait (``Inchworm``, ``Stepper`` or ``Goto``) whose C twin runs; called at
            the first step of an episode.
        observation_structure, control_dt_s, episode_time_s: the env's.
        observer: The link control block's disturbance observer (as ``GaitController``).
        precision: "double" or "float" (as on the board).
    """

    def __init__(
        self,
        params: RobotParams,
        gait: Callable[[tuple[float, float, float] | None], Gait],
        *,
        observation_structure: dict[str, slice],
        control_dt_s: float,
        episode_time_s: float,
        observer: bool = True,
        precision: str = "double",
    ) -> None:
        missing = [k for k in OBSERVATION_KEYS if k not in observation_structure]
        if missing:
            raise ValueError(f"the observation has no {missing}: the C gait controller needs them")
        self.params = params
        self.make_gait = gait
        self.g = GaitLibrary(params, precision)
        t = self.g.types
        gp = t["GaitParams"]()
        self.g.lib.ctl_gait_robot_params(ctypes.byref(gp))
        gp.ctl.dt_s = control_dt_s
        gp.ctl.episode_time_s = max(float(episode_time_s), gp.ctl.maneuver_time_s)
        gp.observer = int(observer)
        self._gp = gp
        self._ctl = ctypes.create_string_buffer(self.g.lib.ctl_gait_controller_size())
        self.l0 = np.array(gp.ctl.l0_m[:], dtype=float)
        self.dt = float(control_dt_s)
        self.episode_time_s = float(episode_time_s)
        o = observation_structure
        self._o = {k: o[k] for k in OBSERVATION_KEYS}
        self._m = self.g.c.types["Measurement"]()
        self._out = t["GaitOutput"]()
        self._goal = (self.g.real * 3)()
        self.reset()

    @classmethod
    def for_env(cls, env, gait, **kwargs: Any) -> EmbeddedGaitController:
        """A controller matched to a locomotion env (``action_mode="absolute"``)."""
        u = env.unwrapped
        if getattr(u, "action_mode", "absolute") != "absolute":
            raise ValueError("the C gait controller commands absolute setpoints")
        if not u.params.instant_switching:
            raise ValueError(
                "the C gait controller assumes pads that switch at once (eq. 2); its robot has "
                "switching times (RobotParams.switch_*): use the Python gait block"
            )
        return cls(
            u.params,
            gait,
            observation_structure=u.observation_structure,
            control_dt_s=u.dt,
            episode_time_s=u.episode_time_s,
            **kwargs,
        )

    def reset(self) -> None:
        """Forget the episode (done at its first step)."""
        self.gait: Gait | None = None
        self.stages: list[StageLog] = []
        self.done = False
        self.stopped: str | None = None
        self._index = 0
        self._started = False

    def chain(self, obs: np.ndarray) -> ChainState:
        """The measured chain with O1 at the origin."""
        return measured_chain(obs, self._o, self.l0)

    def goal_in_frame(self, obs: np.ndarray, start: ChainState) -> tuple[float, float, float]:
        """The observed goal (robot's frame) in the controller's frame (O1 at the origin)."""
        return goal_in_frame(obs, self._o, self.l0, start)

    def _start(self, obs: np.ndarray) -> None:
        start = self.chain(obs)
        self.gait = self.make_gait(self.goal_in_frame(obs, start))
        cg = self.g.gait(self.gait)
        code = self.g.lib.ctl_gait_controller_init(
            self._ctl, ctypes.byref(self._gp), ctypes.byref(cg)
        )
        self.g.check("ctl_gait_controller_init", code)
        self._started = True

    def predict(
        self, obs: np.ndarray, state=None, episode_start=None, deterministic: bool = True
    ) -> tuple[np.ndarray, None]:
        """(drive setpoints, friction commands) for ``obs`` (SB3 ``predict`` signature)."""
        obs = np.asarray(obs, dtype=float)
        o = self._o
        k = round(float(obs[o["time"].start]) * self.episode_time_s / self.dt)
        if k == 0 or not self._started or (episode_start is not None and np.any(episode_start)):
            self.reset()
            self._start(obs)
        self._step = k
        m, l0 = self._m, self.l0
        m.l_m[:] = ((1.0 + obs[o["l_rel"]]) * l0).tolist()
        m.phi_rad[:] = obs[o["phi"]].tolist()
        m.dl_m_s[:] = (obs[o["dl_rel"]] * l0).tolist()
        m.dphi_rad_s[:] = obs[o["dphi"]].tolist()
        gx, gy, c, s = obs[o["goal"]]
        bl = float(l0.sum())
        self._goal[:] = [bl * float(gx), bl * float(gy), math.atan2(s, c)]
        begin = time.perf_counter()
        code = self.g.lib.ctl_gait_controller_step(
            self._ctl, ctypes.byref(m), self._goal, ctypes.byref(self._out)
        )
        self.g.check("ctl_gait_controller_step", code)
        out = self._out
        if out.new_stage:
            self._log_boundary(obs, time.perf_counter() - begin)
        modes = [1.0 if f else -1.0 for f in out.support_fixed]
        action = np.array([*out.action[:], *modes], dtype=np.float32)
        return action, None

    def _log_boundary(self, obs: np.ndarray, planning_s: float) -> None:
        out, start = self._out, self.chain(obs)
        assert self.gait is not None  # predict started the episode's gait (_start) first
        name = self.gait.name
        refused = None
        for r in out.refusals[: out.refused]:
            message = refusal_message(r)
            self._log(r.stage, start, name, impossible=True, message=message, steps=0)
            refused = f"stage {self._index} ({stage_name(r.stage, name)}): {message}"
        if out.done:
            self.done = True
            self.stopped = refused if out.stopped else None
            return
        self._log(out.stage, start, name, impossible=False, message="ok", steps=out.stage_steps)
        self.stages[-1].planning_s = planning_s
        self._index = int(out.stage_index)

    def _log(self, stage, start: ChainState, gait_name: str, **what) -> None:
        fixed = tuple(bool(f) for f in stage.fixed)
        lengths = np.array(stage.l_target_m[:], dtype=float)
        pts = chain_points(np.zeros(2), lengths, np.array(stage.phi_target_rad[:], dtype=float))
        anchor = anchors_of(fixed)[0] - 1  # the targets with the anchored support where it is
        pts += start.points()[anchor] - pts[anchor]
        self.stages.append(
            StageLog(
                index=len(self.stages),
                name=stage_name(stage, gait_name),
                fixed=fixed,
                start_step=self._step,
                predicted_points=pts,
                **what,
            )
        )

    @property
    def stage_index(self) -> int:
        """Stages started so far."""
        return self._index

    @property
    def replans(self) -> int:
        """The goal-seeking gait's decisions so far (``Goto.replans``)."""
        return int(self._out.replans) if self._started else 0

    def reference_at(self, step: int):
        """No references are kept on this side of the library (the recordings' ghost)."""
        return None


def spec(gait: str | None = None, precision: str = "double", **options: Any) -> ControllerSpec:
    """The registry's entry: the C gait controller on the locomotion envs (a gait of
    ``controllers.gait.catalogue`` by name; None: ``goto`` on a goal task, ``inchworm`` on the
    forward task), until the episode ends.

    Raises:
        ValueError: the C controller is not available here (no compiler), in one line.
    """
    from controllers.gait.catalogue import GAITS

    reason = available()
    if reason is not None:
        raise ValueError(reason)
    if gait is not None and gait not in GAITS:
        raise ValueError(f"unknown gait {gait!r}; allowed: {sorted(GAITS)}")

    def make(env) -> EmbeddedGaitController:
        u = env.unwrapped
        p = u.params
        name = gait or ("goto" if getattr(u, "task", "forward") == "goal" else "inchworm")
        settings = GaitSettings(
            l_min_m=p.l_min_m,
            l_max_m=p.l_max_m,
            stage_time_s=options.get("stage_time_s", STAGE_TIME_S),
            settle_s=options.get("settle_s", SETTLE_S),
            body_length_m=float(sum(p.l0_m)),
        )
        cycles = options.get("cycles", 10_000)
        return EmbeddedGaitController.for_env(
            env, lambda goal: GAITS[name](settings, goal, cycles), precision=precision
        )

    return ControllerSpec(make=make, env_kwargs={"action_mode": "absolute"})


def float_spec(gait: str | None = None, **options: Any) -> ControllerSpec:
    """The registry's entry: the C gait controller in single precision (as on the board)."""
    return spec(gait, precision="float", **options)
