"""The gait library's motion primitives as one action: what a learner over stages chooses.

A decision picks one primitive and its continuous parameters, and the gait block executes it
as a gait of two stages (the second rebuilt from the chain measured after the first):

* ``crawl``, p0: the signed distance, ± ``crawl_max_bl`` · BL. One inchworm cycle, forward
  (p0 > 0: the tail anchored first) or backward (the head first), the last one shortened to
  the distance.
* ``step``, p0 and p1: Δx and Δy in the robot's frame, ± ``step_max_bl`` · BL; p2: Δψ,
  ± ``turn_max_deg``. The step of ``catalogue.step_stages`` (turn in place, shift sideways,
  or both at once), scaled to fit the links.
* ``approach``, no parameter: goto's fine approach, a step onto the goal pose (a turn of at
  most 45° first when the goal's heading is farther), as ``catalogue.Goto`` near the goal.

The action is ``Box(-1, 1, (len(PRIMITIVES) + 3,))``: one score per kind (the highest picks
it), then p0, p1, p2. A decision is one primitive of two stages because every primitive
returns the chain to a state any other can start from (both ends of a crawl cycle on the
line, a step's middle brought back onto it); half a cycle would leave the next decision to
finish it. How the stages are timed is a ``PrimitiveTiming`` (``STAGE_LAWS``: the gait
block's quintic, or the crawl at its minimum time). Pure numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from controllers.gait.catalogue import (
    HEAD,
    RECENTER_BELOW,
    TAIL,
    GaitSettings,
    Goto,
    MinTime,
    at_min_time,
    bring_middle,
    crawl_lengths,
    inchworm_stage,
    largest_step,
    off_mid_stroke,
    step_stages,
)
from controllers.gait.stages import ChainState, GaitBase, Stage
from controllers.validation import check_scalar

RECENTER_SHARE = 0.25
"""A step that fits less than ``catalogue.RECENTER_BELOW`` of itself, with a link farther
from mid-stroke than this share of its half stroke, recentres the links first (a whole step
after it)."""

PRIMITIVES = ("crawl", "step", "approach")
"""The kinds of primitive a decision chooses from, in the order of the action's scores."""
PARAMETERS = 3
ACTION_SIZE = len(PRIMITIVES) + PARAMETERS


@dataclass(frozen=True)
class PrimitiveScales:
    """What p0, p1, p2 = ±1 mean: the largest crawl, step and turn of one decision.

    Attributes:
        crawl_max_bl: The longest crawl [BL]: one full-stroke cycle from mid-stroke
            (½ of the reach from mid-stroke plus ½ of the full reach and pull) is 0.375 BL
            with the default drives; longer is cut to what one cycle covers.
        step_max_bl: The longest step along either axis [BL].
        turn_max_deg: The largest turn of one step [deg] (``catalogue.TURN_PER_CYCLE_RAD``).
    """

    crawl_max_bl: float = 0.4
    step_max_bl: float = 0.2
    turn_max_deg: float = 45.0

    def __post_init__(self) -> None:
        check_scalar("crawl_max_bl", self.crawl_max_bl, 0.0, 2.0, lo_open=True)
        check_scalar("step_max_bl", self.step_max_bl, 0.0, 1.0, lo_open=True)
        check_scalar("turn_max_deg", self.turn_max_deg, 0.0, 90.0, lo_open=True)


@dataclass(frozen=True)
class Primitive:
    """One decoded decision: the kind and its parameters in physical units."""

    kind: str
    distance_m: float = 0.0  # crawl: signed, + forward
    dx_m: float = 0.0  # step: in the robot's frame
    dy_m: float = 0.0
    dpsi_rad: float = 0.0


def decode(
    action: np.ndarray, body_length_m: float, scales: PrimitiveScales = PrimitiveScales()
) -> Primitive:
    """The primitive an action of ``ACTION_SIZE`` entries in [-1, 1] chooses.

    Raises:
        ValueError: a wrong size, or an entry non-finite or outside [-1, 1] (naming it).
    """
    a = np.asarray(action, dtype=np.float64).reshape(-1)
    if a.shape != (ACTION_SIZE,):
        raise ValueError(
            f"a stage action has {ACTION_SIZE} entries (scores of {', '.join(PRIMITIVES)}, "
            f"then p0, p1, p2), got shape {np.shape(action)}"
        )
    for i, v in enumerate(a):
        if not (math.isfinite(v) and -1.0 - 1e-6 <= v <= 1.0 + 1e-6):
            raise ValueError(f"stage action[{i}]={float(v)!r} is outside the allowed range [-1, 1]")
    kind = PRIMITIVES[int(np.argmax(a[: len(PRIMITIVES)]))]
    p0, p1, p2 = np.clip(a[len(PRIMITIVES) :], -1.0, 1.0)
    bl = body_length_m
    if kind == "crawl":
        return Primitive(kind, distance_m=float(p0) * scales.crawl_max_bl * bl)
    if kind == "step":
        return Primitive(
            kind,
            dx_m=float(p0) * scales.step_max_bl * bl,
            dy_m=float(p1) * scales.step_max_bl * bl,
            dpsi_rad=math.radians(float(p2) * scales.turn_max_deg),
        )
    return Primitive(kind)


def encode(
    primitive: Primitive, body_length_m: float, scales: PrimitiveScales = PrimitiveScales()
) -> np.ndarray:
    """The action that ``decode`` turns into ``primitive`` (its parameters clipped to ±1)."""
    a = np.full(ACTION_SIZE, -1.0)
    a[PRIMITIVES.index(primitive.kind)] = 1.0
    bl = body_length_m
    p = a[len(PRIMITIVES) :]
    if primitive.kind == "crawl":
        p[0] = primitive.distance_m / (scales.crawl_max_bl * bl)
    elif primitive.kind == "step":
        p[:] = (
            primitive.dx_m / (scales.step_max_bl * bl),
            primitive.dy_m / (scales.step_max_bl * bl),
            math.degrees(primitive.dpsi_rad) / scales.turn_max_deg,
        )
    out: np.ndarray = np.clip(a, -1.0, 1.0)
    return out


@dataclass(frozen=True)
class PrimitiveTiming:
    """How a primitive's stages are timed: None keeps the gait block's rest-to-rest law over
    ``GaitSettings.stage_time_s`` with its settle; a ``MinTime`` rides the fixed supports'
    friction cone (``catalogue.at_min_time``, which needs ``GaitSettings.chain``).

    Attributes:
        reach, pull: The crawl's two stages (tail fixed, then head; head, then tail backward).
        bring: A step's second stage (O1 and O4 fixed, O2 and O3 onto their line). The
            swing keeps its law: two fixed supports hold the swinging ends' reaction as a
            couple, which the lumped chain of the minimum-time law does not model.
    """

    reach: MinTime | None = None
    pull: MinTime | None = None
    bring: MinTime | None = None


CRAWL_FRICTION_USE = 0.7
"""The share of the fixed support's friction cone the crawl's minimum-time stages plan with
(``STAGE_LAWS["min-time"]``). The scripted chooser on the 40 held-out goals: at 0.8 the fine
approach after a crawl slips 1.03 % of l^0, at 0.7 0.99 %; at 0.6 the crawl is 40 % slower
(the drag of three free supports takes most of one fixed support's cone)."""


def crawl_timing(
    friction_use: float = CRAWL_FRICTION_USE, settle_s: float | None = None
) -> PrimitiveTiming:
    """The crawl's stages with the shipped ``inchworm-fast``'s laws (its smoothing per
    stage, and its settle unless ``settle_s``) at ``friction_use`` of the cone; the step's
    as the gait block's."""
    from controllers.gait.templates import shipped_description

    check_scalar("friction_use", friction_use, 0.0, 1.0, lo_open=True)
    reach, pull = shipped_description("inchworm-fast")["phases"]

    def settle(phase: dict[str, float]) -> float:
        return float(phase["settle_s"]) if settle_s is None else settle_s

    return PrimitiveTiming(
        reach=MinTime(friction_use, reach["smooth"], settle(reach)),
        pull=MinTime(friction_use, pull["smooth"], settle(pull)),
    )


STAGE_LAWS: dict[str, PrimitiveTiming] = {
    "quintic": PrimitiveTiming(),
    "min-time": crawl_timing(),
}
"""The primitives' timings by name: every stage at the gait block's quintic, or the crawl at
its minimum time (a step's swing and bring keep the quintic: their pairs of fixed supports
slipped 1.6-3.5 % of l^0 at the minimum-time law in the bring)."""
DEFAULT_STAGE_LAW = "min-time"
"""The timing of ``CrawlerStages-v1`` and of every chooser of primitives unless told."""


@dataclass
class PrimitiveGait(GaitBase):
    """One primitive as a gait of two stages (then none): the second stage rebuilt from the
    chain measured after the first, as the gait block's own cycles are.

    Args:
        settings: The gait block's settings.
        primitive: What to do.
        goal: The goal pose in the stage's frame (``approach`` needs it; the gait controller
            sets it at every stage, as for any goal-seeking gait).
        timing: How its stages are timed.
    """

    settings: GaitSettings
    primitive: Primitive
    goal: tuple[float, float, float] = (0.0, 0.0, 0.0)
    name: str = "primitive"
    timing: PrimitiveTiming = PrimitiveTiming()
    seeks_goal: ClassVar[bool] = True
    _second: Stage | None = field(default=None, repr=False)

    def reached(self, start: ChainState) -> bool:
        return False  # the decision's two stages always run; success is the env's

    def stage(self, index: int, start: ChainState) -> Stage | None:
        if index == 0:
            first = self._first(start)
            return first
        if index == 1 and self._second is not None:
            second, self._second = self._second, None
            if second.modes in (HEAD, TAIL):  # the crawl's pull, from where the reach ended
                pull = inchworm_stage(
                    start,
                    self.settings,
                    reach=False,
                    forward=self.primitive.distance_m >= 0.0,
                    lengths=np.asarray(second.l_target_m),
                )
                return self._timed(pull, start, self.timing.pull)
            bring = bring_middle(start, np.asarray(second.l_target_m), self.settings, second.name)
            return self._timed(bring, start, self.timing.bring)
        return None

    def _timed(self, stage: Stage, start: ChainState, timing: MinTime | None) -> Stage:
        return stage if timing is None else at_min_time(stage, start, self.settings, timing)

    def _first(self, start: ChainState) -> Stage:
        p = self.primitive
        if p.kind == "crawl":
            return self._crawl(start, p.distance_m)
        if p.kind == "step":
            return self._step(start, p.dx_m, p.dy_m, p.dpsi_rad, "step")
        goto = Goto(self.settings, goal=self.goal)
        dx, dy, dpsi = goto.error(start)
        if abs(dpsi) > goto.max_turn_rad:
            return self._step(start, 0.0, 0.0, math.copysign(goto.max_turn_rad, dpsi), "approach")
        return self._step(start, dx, dy, dpsi, "approach")

    def _step(self, start: ChainState, dx: float, dy: float, dpsi: float, name: str) -> Stage:
        k = largest_step(start, self.settings, dx, dy, dpsi)
        if k == 0.0 or (
            k < RECENTER_BELOW and off_mid_stroke(start, self.settings, RECENTER_SHARE)
        ):
            # the links at (or near) a limit leave the swing little room: back to
            # mid-stroke first, as goto does
            return Goto(self.settings, goal=self.goal)._recenter(start, forward=dx >= 0.0)
        first, self._second = step_stages(start, self.settings, k * dx, k * dy, k * dpsi, name)
        return first

    def _crawl(self, start: ChainState, distance_m: float) -> Stage:
        """One inchworm cycle moving the pose by at most |distance_m| along the heading
        (backward when negative): reach with the rear support fixed, then pull with the front
        one, to the retracted lengths or, when the distance is short, to mid-stroke."""
        s = self.settings
        forward = distance_m >= 0.0
        reach, pull = crawl_lengths(start.l_m, s, abs(distance_m))
        first = inchworm_stage(start, s, reach=True, forward=forward, lengths=reach)
        first = self._timed(first, start, self.timing.reach)
        self._second = Stage(
            modes=HEAD if forward else TAIL,
            phi_target_rad=tuple(start.phi_rad.tolist()),
            l_target_m=tuple(pull.tolist()),
            law=s.law,
            duration_s=s.stage_time_s,
            settle_s=s.settle_s,
            name="pull",
        )
        return first
