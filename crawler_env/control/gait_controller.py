"""The analytic controller of ``CrawlerLocomotion``: the gait block runs stage after stage.

At each stage boundary the gait (``controllers.gait.catalogue``) chooses the next stage from the
measured state (replanning: the robot is not where the plan said), the reference-input block
plans it with the anchored pair of supports the stage fixes (``Stage.corrector_task``), and
"motion impossible" goes back to the gait, which offers another stage or stops. The gait's
``check_trajectory(points)`` (a gait that knows the walls of its scene) sees the planned
references too, and a "would collide" goes back the same way. During the
stage the link control block (eq. 41) tracks the references and the friction commands hold
the stage's support modes; after ``duration_s`` the references hold the target for
``settle_s``, then the next stage switches the pads (eq. 2) at rest (a stage may also coast
with every pad free after its motion, and switch to the next stage's pads early:
``Stage.friction_schedule``). Pads that take time to
switch (``RobotParams.switch_engage_s``, ``switch_release_s`` of the controller's model) are
waited for: a stage holds its start until the slowest of its switches is done
(``controllers.gait.stages.switching_wait_s``), so that no link pulls on a pad that has not
engaged or drags one that has not released.

The controller works in the frame of the measured chain with O1 at the origin, rebuilt at
every stage: the observation's absolute angles and lengths give the chain, the goal comes in
the robot's frame. It reads no state the observation does not carry.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from controllers.gait.catalogue import SETTLE_S, STAGE_TIME_S, GaitSettings
from controllers.gait.stages import (
    ChainState,
    Gait,
    GoalGait,
    Stage,
    body_pose,
    limits_from,
    switching_hold_s,
    switching_wait_s,
)
from controllers.paper.corrector import ReferenceTrajectory, evaluate
from controllers.paper.kinematics import chain_points
from crawler_env.control.link_control import LinkControlBlock
from crawler_env.control.registry import ControllerSpec
from crawler_env.model.params import RobotParams

OBSERVATION_KEYS = ("l_rel", "phi", "dl_rel", "dphi", "goal", "time")
MAX_REPLACEMENTS = 4  # "motion impossible" answers per stage before the gait block stops
FIXED, FREE = 1.0, -1.0  # friction commands


@dataclass
class StageLog:
    """What happened to one stage."""

    index: int
    name: str
    fixed: tuple[bool, ...]
    start_step: int
    steps: int
    impossible: bool
    message: str
    predicted_points: np.ndarray  # (4, 2) targets in the stage's start frame (O1 at 0)
    planning_s: float = 0.0  # wall time of the gait block and the reference-input block
    switch_wait_s: float = 0.0  # the hold at its start while the pads switched


class GaitController:
    """The gait block, reference-input block and link control block on ``CrawlerLocomotion``.

    Args:
        params: The robot's parameters (the controller's model of the plant).
        gait: A function of the goal (x, y, heading in the controller's frame) giving the
            ``Gait``; called at the first step. A gait with a ``goal`` attribute gets the
            observed goal again at every stage, in that stage's frame.
        observation_structure: The env's named observation slices.
        control_dt_s: The env's ``dt``.
        episode_time_s: The env's episode length (the observation's time is relative to it).
        observer: Use the link control block's disturbance observer.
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
    ) -> None:
        missing = [k for k in OBSERVATION_KEYS if k not in observation_structure]
        if missing:
            raise ValueError(
                f"the observation has no {missing}: the gait controller needs "
                f"{list(OBSERVATION_KEYS)}"
            )
        self.params = params
        self.make_gait = gait
        self.links = LinkControlBlock(params, control_dt_s, observer=observer)
        self.dt = self.links.dt
        self.l0 = self.links.l0
        self.episode_time_s = float(episode_time_s)
        self._obs = {k: observation_structure[k] for k in OBSERVATION_KEYS}
        self._state_index = [
            *range(observation_structure["l_rel"].start, observation_structure["l_rel"].stop),
            *range(observation_structure["phi"].start, observation_structure["phi"].stop),
            *range(observation_structure["dl_rel"].start, observation_structure["dl_rel"].stop),
            *range(observation_structure["dphi"].start, observation_structure["dphi"].stop),
        ]
        self.l_min = np.asarray(params.l_min_m)
        self.l_max = np.asarray(params.l_max_m)
        self.ctrl_lo = np.concatenate((-np.asarray(params.dl_min_m), [-params.hinge_range_rad] * 2))
        self.ctrl_hi = np.concatenate((np.asarray(params.dl_max_m), [params.hinge_range_rad] * 2))
        self._switch_times_s = (params.switch_engage_s, params.switch_release_s)
        self.reset()

    @classmethod
    def for_env(
        cls, env, gait: Callable[[tuple[float, float, float] | None], Gait], **kwargs: Any
    ) -> GaitController:
        """A controller matched to a ``CrawlerLocomotion`` env (``action_mode="absolute"``)."""
        u = env.unwrapped
        if getattr(u, "action_mode", "absolute") != "absolute":
            raise ValueError(
                "the gait controller commands absolute setpoints: make the env "
                f"with action_mode='absolute', not {u.action_mode!r}"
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
        self.stopped: str | None = None  # why the gait ended before its last stage, if it did
        self._index = 0
        self._stage_end: float = 0  # math.inf once the gait is over
        self._stage_start = 0
        self._modes = [FIXED] * 4
        self._schedule: list[tuple[int, list[float]]] = []
        self._step = 0

    def restart(self, gait: Callable[[tuple[float, float, float] | None], Gait]) -> None:
        """Begin ``gait`` at the next step, from the chain where it is (at rest, after the
        last gait's settle): the link control block and its model are kept, so that a
        sequence of gaits (one per decision of ``CrawlerStages``) costs no rebuild."""
        step = self._step
        self.make_gait = gait
        self.reset()
        self._step = step
        self._stage_end = 0

    # --- the gait block and the reference-input block -------------------------------------------

    def chain(self, obs: np.ndarray) -> ChainState:
        """The measured chain with O1 at the origin."""
        return measured_chain(obs, self._obs, self.l0)

    def goal_in_frame(self, obs: np.ndarray, start: ChainState) -> tuple[float, float, float]:
        """The observed goal (robot's frame) in the controller's frame (O1 at the origin)."""
        return goal_in_frame(obs, self._obs, self.l0, start)

    def _next_stage(self, obs: np.ndarray) -> None:
        begin = time.perf_counter()
        start = self.chain(obs)
        goal = self.goal_in_frame(obs, start)
        if self.gait is None:
            self.gait = self.make_gait(goal)
        if self.gait.seeks_goal:  # the goal in this stage's frame (O1 at the origin)
            cast(GoalGait, self.gait).goal = goal
        stage = self.gait.stage(self._index, start)
        refused: str | None = None  # the last stage the message module refused, and why
        before = [m == FIXED for m in self._modes]
        for _ in range(MAX_REPLACEMENTS + 1):
            if stage is None:
                self._finish(start, refused)
                return
            wait = switching_wait_s(before, stage.fixed, *self._switch_times_s)
            wait_s = switching_hold_s(wait, self.dt)
            traj, message = self._plan(stage, start, wait_s)
            if traj is not None:
                break
            self._log(stage, start, impossible=True, message=message, steps=0)
            refused = f"stage {self._index} ({stage.name}): {message}"
            stage = self.gait.instead_of(stage, start, message)
        else:
            self._finish(start, refused)
            return
        self._log(
            stage,
            start,
            impossible=False,
            message="ok",
            steps=round((wait_s + stage.total_s) / self.dt),
        )
        self.stages[-1].planning_s = time.perf_counter() - begin
        self.stages[-1].switch_wait_s = wait_s
        self._index += 1
        n = self.stages[-1].steps
        self._stage_start, self._stage_end = self._step, self._step + n
        self._schedule = [
            (0 if t == 0 else round((wait_s + t) / self.dt), [FIXED if f else FREE for f in fixed])
            for t, fixed in stage.friction_schedule()
        ]
        self._modes = self._schedule[0][1]
        self.links.set_references(traj.l, traj.phi, traj.o1, self.ctrl_lo, self.ctrl_hi)

    def _plan(
        self, stage: Stage, start: ChainState, wait_s: float = 0.0
    ) -> tuple[ReferenceTrajectory | None, str]:
        """The stage's references at the control steps (row 0 one step before its start),
        holding the start for ``wait_s`` while the pads switch, or (None, the message
        module's report)."""
        try:
            task = stage.corrector_task(start, *limits_from(start, self.l_min, self.l_max))
        except ValueError as exc:  # the target does not close the chain or leaves a limit
            return None, f"motion impossible: {exc}"
        n = round((wait_s + stage.total_s) / self.dt) + 3
        t = (np.arange(n) - 1) * self.dt - wait_s
        traj = evaluate(task, np.clip(t / stage.duration_s, 0.0, 1.0), stage.law)
        if not traj.feasible:
            return None, traj.message
        theta = np.abs(np.diff(traj.phi, axis=1))
        if theta.max() > self.params.hinge_range_rad:
            return None, "motion impossible: a rotary drive would leave its range"
        assert self.gait is not None  # _next_stage made it
        message = self.gait.check_trajectory(traj.points())  # a gait that knows obstacles
        if message is not None:
            return None, message
        return traj, "ok"

    def _finish(self, start: ChainState, stopped: str | None = None) -> None:
        """The gait is over (``stopped``: before its last stage, for this reason): hold the
        chain where it is, every support fixed."""
        self.done = True
        self.stopped = stopped
        self._modes = [FIXED] * 4
        self._schedule = []
        n = 3
        self.links.set_references(
            np.tile(start.l_m, (n, 1)),
            np.tile(start.phi_rad, (n, 1)),
            None,
            self.ctrl_lo,
            self.ctrl_hi,
            moving=False,
        )
        self._stage_end = math.inf

    def _log(
        self, stage: Stage, start: ChainState, *, impossible: bool, message: str, steps: int
    ) -> None:
        lengths = np.asarray(stage.l_target_m if stage.l_target_m is not None else start.l_m)
        phi = np.asarray(stage.phi_target_rad)
        pts = chain_points(np.zeros(2), lengths, phi)
        # the targets with the anchored support where it is now
        a = stage.anchors[0] - 1
        pts += start.points()[a] - pts[a]
        self.stages.append(
            StageLog(
                index=len(self.stages),
                name=stage.name,
                fixed=stage.fixed,
                start_step=self._step,
                steps=steps,
                impossible=impossible,
                message=message,
                predicted_points=pts,
            )
        )

    # --- the link control block -------------------------------------------------------------------

    def predict(
        self, obs: np.ndarray, state=None, episode_start=None, deterministic: bool = True
    ) -> tuple[np.ndarray, None]:
        """(drive setpoints, friction commands) for ``obs`` (SB3 ``predict`` signature)."""
        obs = np.asarray(obs, dtype=float)
        k = round(float(obs[self._obs["time"].start]) * self.episode_time_s / self.dt)
        if k == 0 or (episode_start is not None and bool(np.any(episode_start))):
            self.reset()
        self._step = k
        if not self.done and k >= self._stage_end:
            self._next_stage(obs)
        for at, modes in self._schedule:  # the stage's coast and early switch, if any
            if k - self._stage_start >= at:
                self._modes = modes
        drives = self.links.action(obs[self._state_index].tolist(), k - self._stage_start + 1)
        return np.concatenate((drives, np.array(self._modes, dtype=np.float32))), None

    @property
    def stage_index(self) -> int:
        """Stages started so far."""
        return self._index

    def reference_at(self, step: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, str] | None:
        """(l*, φ*, O1* in the stage's frame, the stage's name) at control step ``step`` of
        the current stage, or None before the first stage."""
        if not self.stages or self.done:
            return None
        l, phi, o1 = self.links.references
        j = min(max(step - self._stage_start + 1, 0), len(l) - 1)
        o1_j = np.zeros(2) if o1 is None else np.asarray(o1)[j]
        return l[j], phi[j], o1_j, self.stages[-1].name


def measured_chain(obs: np.ndarray, structure: dict[str, slice], l0: np.ndarray) -> ChainState:
    """The chain a locomotion observation measures, with O1 at the origin."""
    return ChainState(
        o1_m=np.zeros(2), l_m=(1.0 + obs[structure["l_rel"]]) * l0, phi_rad=obs[structure["phi"]]
    )


def goal_in_frame(
    obs: np.ndarray, structure: dict[str, slice], l0: np.ndarray, start: ChainState
) -> tuple[float, float, float]:
    """The observed goal (robot's frame) in the frame of ``start`` (O1 at the origin)."""
    gx, gy, c, s = obs[structure["goal"]]
    x, y, h = body_pose(start.points())
    bl = float(l0.sum())
    ch, sh = math.cos(h), math.sin(h)
    return (x + bl * (ch * gx - sh * gy), y + bl * (sh * gx + ch * gy), h + math.atan2(s, c))


STRAIGHT_GAIT = "inchworm-fast"
"""The ``gait`` controller's gait on the forward task: the optimised inchworm
(``controllers.gait.templates.SHIPPED``)."""


def spec(gait: str | None = None, **options: Any) -> ControllerSpec:
    """The registry's entry: a gait of ``controllers.gait.catalogue`` by name on the locomotion envs
    (None: ``goto`` on a goal task, ``STRAIGHT_GAIT`` on the forward task), run until the
    episode ends."""
    from controllers.gait.catalogue import GAITS
    from crawler_env.model.lumped import lumped_chain

    if gait is not None and gait not in GAITS:
        raise ValueError(f"unknown gait {gait!r}; allowed: {sorted(GAITS)}")

    def make(env) -> GaitController:
        u = env.unwrapped
        p = u.params
        name = gait or ("goto" if getattr(u, "task", "forward") == "goal" else STRAIGHT_GAIT)
        settings = GaitSettings(
            l_min_m=p.l_min_m,
            l_max_m=p.l_max_m,
            stage_time_s=options.get("stage_time_s", STAGE_TIME_S),
            settle_s=options.get("settle_s", SETTLE_S),
            body_length_m=float(sum(p.l0_m)),
            switch_engage_s=p.switch_engage_s,
            switch_release_s=p.switch_release_s,
            chain=lumped_chain(p),
        )
        cycles = options.get("cycles", 10_000)
        return GaitController.for_env(env, lambda goal: GAITS[name](settings, goal, cycles))

    return ControllerSpec(make=make, env_kwargs={"action_mode": "absolute"})


def planned_goto_spec(**options: Any) -> ControllerSpec:
    """The registry's entry ``goto-planned``: the gait ``goto-planned`` on the goal task."""
    return spec("goto-planned", **options)
