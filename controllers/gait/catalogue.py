"""The gait block's gaits: cycles of stages that move the crawler across the plane.

Every stage is built from the chain measured at its start (``ChainState``) and from target
positions of the supports: the fixed ones stay where they are, the free ones move, and the
target lengths and angles follow (eq. 6-11 read backwards). Two patterns cover every gait:

* **inchworm** (straight crawl): the tail support fixed, every link extends (the head moves
  ahead by the three strokes), then the head fixed, every link retracts (the tail follows).
  Backward: the same with head and tail exchanged.
* **step** (a small change of pose (Δx, Δy, Δψ) about the midpoint of O1 and O4): O2 and O3
  fixed, links 1 and 3 swing and stretch to put O1 and O4 where the new pose has them; then
  O1 and O4 fixed, the paper's configuration change with new lengths brings O2 and O3 onto
  the new line. Turning in place (Δψ), shifting sideways (Δy) and the goal-seeking gait's
  fine approach are steps; they use the telescopic links and the rotary drives together.

``Goto`` is the goal-seeking gait block: it turns towards the goal, crawls, then steps onto
the goal pose, re-deciding at every stage from the measured state; a swing the message module
declares impossible is replaced by a step of a quarter of the remaining error (the paper's
"new final position"). Pure numpy.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import ClassVar, cast

import numpy as np

from controllers.gait.bound import LumpedChain, min_time_stage
from controllers.gait.stages import (
    ChainState,
    Gait,
    GaitBase,
    Stage,
    SupportMode,
    body_pose,
    switching_wait_s,
)
from controllers.paper.angle_laws import bang_bang, quintic
from controllers.validation import check_int, check_scalar, check_vector

F, X = SupportMode.FREE, SupportMode.FIXED
TAIL = (X, F, F, F)
HEAD = (F, F, F, X)
MIDDLE = (F, X, X, F)
ENDS = (X, F, F, X)


STAGE_TIME_RANGE_S = (0.05, 600.0)
"""Allowed duration T of a stage's motion."""
SETTLE_RANGE_S = (0.0, 60.0)
"""Allowed hold at a stage's target before the pads switch."""
SWITCH_MAX_S = 10.0
"""Longest engagement time of a pad [s] (``RobotParams``' bound)."""


STAGE_TIME_S = 1.3
"""The gait block's stage time T [s]: the default of every command and runner that runs it
(``crawler crawl``, ``goto``, ``goto-random``, the passages, the ``gait`` controller, the
benchmark); ``crawler gait-sweep`` measures speed against slip around it."""
SETTLE_S = 0.2
"""Time [s] the gait block holds each stage's target before the pads switch (the same users)."""


@dataclass(frozen=True)
class GaitSettings:
    """What every gait needs to know about the robot and the timing.

    Attributes:
        l_min_m, l_max_m: (3,) the linear drives' absolute limits.
        stage_time_s: Duration T of each stage's motion.
        settle_s: Time held at each stage's target before the next stage switches the pads.
        law: Time profile of every stage (rest-to-rest "quintic": the pads switch at rest).
        margin_m: Room kept from the length limits.
        turn_rate_rad_per_s: A step's swing lasts at least |Δψ| / this: the two fixed
            supports in its middle hold the swinging ends' reaction as a couple, the weakest
            hold of any stage (45° in 2.6 s keeps their slip within 0.5 % of l^0).
        body_length_m: BL = Σ l_i^0 (None: the mid-stroke lengths' sum).
        switch_engage_s, switch_release_s: (4,) the pads' engagement and release times of
            O1..O4 (``RobotParams.switch_engage_s``): a stage holds its start until its pads
            have switched (``stages.switching_wait_s``) before it moves. A release may not
            outlast a stage's motion (``stage_time_s``).
        chain: The robot's masses and support loads (``controllers.gait.bound``), which the
            minimum-time law plans with; None where the runner has none.
    """

    l_min_m: tuple[float, float, float]
    l_max_m: tuple[float, float, float]
    stage_time_s: float = STAGE_TIME_S
    settle_s: float = SETTLE_S
    law: str = "quintic"
    margin_m: float = 0.0005
    turn_rate_rad_per_s: float = 0.3
    body_length_m: float | None = None
    switch_engage_s: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    switch_release_s: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    chain: LumpedChain | None = None

    def switch_wait_s(self, before: tuple[bool, ...], after: tuple[bool, ...]) -> float:
        """How long the pads take to go from the fixed supports ``before`` to ``after``
        (``stages.switching_wait_s`` with these settings' times)."""
        return switching_wait_s(before, after, self.switch_engage_s, self.switch_release_s)

    def cycle_switching_s(self, fixed: list[tuple[bool, ...]]) -> float:
        """The switching waits of a cycle whose stages fix ``fixed``, in turn (cyclic)."""
        return sum(self.switch_wait_s(fixed[j - 1], fixed[j]) for j in range(len(fixed)))

    @property
    def body_length(self) -> float:
        """BL = Σ l_i^0 (the mid-stroke lengths' sum unless given)."""
        if self.body_length_m is not None:
            return self.body_length_m
        return 0.5 * float(np.sum(np.add(self.l_min_m, self.l_max_m)))

    def __post_init__(self) -> None:
        check_scalar("stage_time_s", self.stage_time_s, *STAGE_TIME_RANGE_S)
        check_scalar("settle_s", self.settle_s, *SETTLE_RANGE_S)
        for i in range(3):
            check_scalar(f"l_max_m[{i}]", self.l_max_m[i], self.l_min_m[i], None)
        engage = check_vector("switch_engage_s", self.switch_engage_s, 4, 0.0, SWITCH_MAX_S)
        object.__setattr__(self, "switch_engage_s", engage)
        release = check_vector("switch_release_s", self.switch_release_s, 4, 0.0)
        for k, t in enumerate(release):
            check_scalar(
                f"switch_release_s[{k}]",
                t,
                0.0,
                self.stage_time_s,
                note="a pad must release within a stage: at most stage_time_s",
            )
        object.__setattr__(self, "switch_release_s", release)


def fixed_of(modes: tuple[SupportMode, ...]) -> tuple[bool, ...]:
    """True for each fixed support of ``modes``."""
    return tuple(m is SupportMode.FIXED for m in modes)


def points_stage(
    start: ChainState,
    modes: tuple[SupportMode, ...],
    targets: np.ndarray,
    settings: GaitSettings,
    name: str,
    duration_s: float | None = None,
) -> Stage:
    """The stage that moves the supports to ``targets`` (4, 2) with ``modes``: lengths and
    angles from the target points, each angle continued from the start (no 2π jumps)."""
    p = np.asarray(targets, dtype=float)
    d = np.diff(p, axis=0)
    lengths = np.hypot(d[:, 0], d[:, 1])
    raw = np.arctan2(d[:, 1], d[:, 0])
    phi = start.phi_rad + (raw - start.phi_rad + np.pi) % (2.0 * np.pi) - np.pi
    return Stage(
        modes=modes,
        phi_target_rad=tuple(phi.tolist()),
        l_target_m=tuple(lengths.tolist()),
        law=settings.law,
        duration_s=settings.stage_time_s if duration_s is None else duration_s,
        settle_s=settings.settle_s,
        name=name,
    )


def straight_points(o1: np.ndarray, heading_rad: float, lengths: np.ndarray) -> np.ndarray:
    """O1..O4 of the straight chain from ``o1`` along ``heading_rad``."""
    u = np.array([math.cos(heading_rad), math.sin(heading_rad)])
    return cast(np.ndarray, o1 + np.concatenate(([0.0], np.cumsum(lengths)))[:, None] * u)


def pose_points(pose: tuple[float, float, float], lengths: np.ndarray) -> np.ndarray:
    """O1..O4 of the straight chain whose midpoint of O1, O4 and heading are ``pose``."""
    x, y, h = pose
    u = np.array([math.cos(h), math.sin(h)])
    return cast(
        np.ndarray,
        np.array([x, y])
        - 0.5 * float(np.sum(lengths)) * u
        + np.concatenate(([0.0], np.cumsum(lengths)))[:, None] * u,
    )


# --- the minimum-time law -----------------------------------------------------------------------


def smoothed_bang_bang(tau: np.ndarray, share: float, smooth: float) -> np.ndarray:
    """(1 − smooth) · bang-bang(share) + smooth · quintic: a time law from s(0) = 0 to
    s(1) = 1 at rest at both ends."""
    return cast(np.ndarray, (1.0 - smooth) * bang_bang(tau, share) + smooth * quintic(tau))


def min_time_law(
    chain: LumpedChain,
    fixed: tuple[bool, ...],
    moved_m: Sequence[float] | np.ndarray,
    friction_use: float,
    smooth: float,
) -> tuple[float, Callable[[np.ndarray], np.ndarray]]:
    """(T [s], s(τ)) of a stage at its minimum time (``bound.min_time_stage``: each fixed
    support at ``friction_use`` of its cone, the supports moving by ``moved_m``, (4,) O1..O4),
    T within ``STAGE_TIME_RANGE_S``, the bang-bang profile blended with ``smooth`` of the
    quintic."""
    duration, share = min_time_stage(chain, fixed, np.asarray(moved_m).tolist(), friction_use)
    duration = min(max(duration, STAGE_TIME_RANGE_S[0]), STAGE_TIME_RANGE_S[1])
    return duration, functools.partial(smoothed_bang_bang, share=share, smooth=smooth)


@dataclass(frozen=True)
class MinTime:
    """A stage timed by the minimum-time law (``min_time_law``).

    Attributes:
        friction_use: The share of the fixed supports' friction cones it plans with.
        smooth: The share of the quintic blended into the bang-bang profile.
        settle_s: The hold at the stage's end before the next stage switches the pads.
    """

    friction_use: float = 0.8
    smooth: float = 0.0
    settle_s: float = 0.0

    def __post_init__(self) -> None:
        check_scalar("friction_use", self.friction_use, 0.05, 1.0)
        check_scalar("smooth", self.smooth, 0.0, 1.0)
        check_scalar("settle_s", self.settle_s, *SETTLE_RANGE_S)


def at_min_time(stage: Stage, start: ChainState, settings: GaitSettings, timing: MinTime) -> Stage:
    """``stage`` (built from ``start``) timed by ``timing``: its supports' paths measured from
    the start to its targets.

    Raises:
        ValueError: ``settings`` has no ``chain`` (the law needs the robot's masses).
    """
    if settings.chain is None:
        raise ValueError("the minimum-time law needs the robot's masses (GaitSettings.chain)")
    moved = np.hypot(*(stage.end_points(start) - start.points()).T)
    duration, law = min_time_law(
        settings.chain, stage.fixed, moved, timing.friction_use, timing.smooth
    )
    return replace(stage, duration_s=duration, law=law, settle_s=timing.settle_s)


# --- inchworm ------------------------------------------------------------------------------------


def crawl_lengths(
    now_m: np.ndarray, settings: GaitSettings, distance_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """(reach, pull) lengths of one inchworm cycle from the lengths ``now_m`` that moves the
    pose by at most ``distance_m``: the pull to the retracted lengths or, when the cycle
    covers the distance, to mid-stroke (room for the steps onto a goal); the reach to what
    lands the pose on the distance, within the strokes."""
    lo = np.asarray(settings.l_min_m) + settings.margin_m
    hi = np.asarray(settings.l_max_m) - settings.margin_m
    mid = 0.5 * (np.asarray(settings.l_min_m) + np.asarray(settings.l_max_m))
    now = np.asarray(now_m, dtype=float)
    # the midpoint's displacement: half the head's move in the reach, half the tail's in the
    # pull: ½ Σ(reach − now) + ½ Σ(reach − pull)
    last = 0.5 * (hi - now).sum() + 0.5 * (hi - mid).sum() >= distance_m
    pull = mid if last else lo
    reach_sum = (2.0 * distance_m + now.sum() + pull.sum()) / 2.0
    reach = np.clip(now + (reach_sum - now.sum()) / 3.0, np.maximum(now, pull), hi)
    return reach, pull


def inchworm_stage(
    start: ChainState, settings: GaitSettings, *, reach: bool, forward: bool, lengths: np.ndarray
) -> Stage:
    """One half of the inchworm cycle: ``reach`` (extend to ``lengths``, the rear support
    fixed) or pull (retract to ``lengths``, the front support fixed), along the heading."""
    pts = start.points()
    _, _, heading = body_pose(pts)
    back = not forward
    anchor = (0 if forward else 3) if reach else (3 if forward else 0)
    modes = TAIL if anchor == 0 else HEAD
    l = np.asarray(lengths, dtype=float)
    if anchor == 0:
        target = straight_points(pts[0], heading, l)
    else:
        target = straight_points(
            pts[3] - float(l.sum()) * np.array([math.cos(heading), math.sin(heading)]), heading, l
        )
    verb = "reach" if reach else "pull"
    return points_stage(start, modes, target, settings, f"{verb} {'back' if back else 'ahead'}")


@dataclass(frozen=True)
class Inchworm(GaitBase):
    """Straight crawl: reach (tail fixed, extend) and pull (head fixed, retract), ``cycles``
    times; ``stroke`` is the fraction of the drives' stroke used (1: from l_min to l_max).

    Each cycle moves the chain by 3 (l_reach − l_pull) (both ends: the quasi-static
    prediction, ``predicted_cycle_m``).
    """

    settings: GaitSettings
    forward: bool = True
    cycles: int = 1
    stroke: float = 1.0
    name: str = "inchworm"

    def __post_init__(self) -> None:
        check_int("cycles", self.cycles, 1, 100_000)
        check_scalar("stroke", self.stroke, 0.0, 1.0, lo_open=True)

    def lengths(self) -> tuple[np.ndarray, np.ndarray]:
        """(reach, pull) lengths of the links."""
        lo, hi = np.asarray(self.settings.l_min_m), np.asarray(self.settings.l_max_m)
        mid = 0.5 * (lo + hi)
        half = 0.5 * self.stroke * (hi - lo) - self.settings.margin_m
        return mid + half, mid - half

    def predicted_cycle_m(self) -> float:
        """Displacement of each support per cycle with the supports held: Σ (reach − pull)."""
        reach, pull = self.lengths()
        return float(np.sum(reach - pull))

    def predicted_displacement_m(self, start_lengths: np.ndarray) -> float:
        """The pose's displacement over the gait with the supports held (the quasi-static
        prediction of the kinematics): the head moves Σ (reach − start) in the first reach
        and Σ (reach − pull) in each later one, the tail Σ (reach − pull) in every pull; the
        pose is their midpoint."""
        reach, pull = self.lengths()
        stroke = float(np.sum(reach - pull))
        head = float(np.sum(reach - np.asarray(start_lengths))) + (self.cycles - 1) * stroke
        tail = self.cycles * stroke
        return 0.5 * (head + tail) * (1.0 if self.forward else -1.0)

    def predicted_cycle(self, start_lengths_m: np.ndarray) -> tuple[float, float | None]:
        """|displacement| per cycle from ``predicted_displacement_m``; no heading change."""
        return abs(self.predicted_displacement_m(start_lengths_m)) / self.cycles, None

    def stage(self, index: int, start: ChainState) -> Stage | None:
        if index >= 2 * self.cycles:
            return None
        reach, pull = self.lengths()
        first = index % 2 == 0
        return inchworm_stage(
            start,
            self.settings,
            reach=first,
            forward=self.forward,
            lengths=reach if first else pull,
        )

    def instead_of(self, stage: Stage, start: ChainState, message: str) -> Stage | None:
        return None

    def nominal_cycle_s(self) -> float:
        """Reach and pull, each its stage time and settle, and the pads' switching."""
        s = self.settings
        switching = s.cycle_switching_s([fixed_of(TAIL), fixed_of(HEAD)])
        return 2.0 * (s.stage_time_s + s.settle_s) + switching


# --- steps: turn, shift, and the goal-seeking gait's approach ------------------------------------


def step_stages(
    start: ChainState, settings: GaitSettings, dx_m: float, dy_m: float, dpsi_rad: float, name: str
) -> tuple[Stage, Stage]:
    """The two stages that move the pose by (Δx, Δy) in the robot's frame and Δψ."""
    pts = start.points()
    x, y, h = body_pose(pts)
    c, s = math.cos(h), math.sin(h)
    lengths = start.l_m
    new = pose_points((x + c * dx_m - s * dy_m, y + s * dx_m + c * dy_m, h + dpsi_rad), lengths)
    swing = pts.copy()
    swing[0], swing[3] = new[0], new[3]
    duration = max(settings.stage_time_s, abs(dpsi_rad) / settings.turn_rate_rad_per_s)
    first = points_stage(start, MIDDLE, swing, settings, f"{name}: swing the ends", duration)
    # the second stage starts where the first ends; its angles continue from there
    mid_state = ChainState(
        o1_m=swing[0], l_m=np.asarray(first.l_target_m), phi_rad=np.asarray(first.phi_target_rad)
    )
    second = points_stage(mid_state, ENDS, new, settings, f"{name}: bring the middle")
    return first, second


def bring_middle(
    start: ChainState, lengths: np.ndarray, settings: GaitSettings, name: str
) -> Stage:
    """The step's second stage from the measured state: O1 and O4 stay where they are and
    O2, O3 go onto the line between them, the lengths scaled to close the chain (by the
    slip of O1 or O4 in the first stage, if any)."""
    pts = start.points()
    span = pts[3] - pts[0]
    heading = math.atan2(span[1], span[0])
    lo = np.asarray(settings.l_min_m) + settings.margin_m
    hi = np.asarray(settings.l_max_m) - settings.margin_m
    scaled = fit_lengths(np.asarray(lengths, dtype=float), float(np.hypot(*span)), lo, hi)
    return points_stage(start, ENDS, straight_points(pts[0], heading, scaled), settings, name)


def fit_lengths(lengths: np.ndarray, total: float, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``lengths`` changed by equal amounts, within [lo, hi], to add up to ``total`` (the
    links at a limit stay there); the clipped best when no such lengths exist."""
    out: np.ndarray = np.clip(lengths, lo, hi)
    for _ in range(3):
        free = (out > lo) & (out < hi) if total < out.sum() else (out < hi) & (out > lo)
        free |= (out == lo) & (total > out.sum()) | (out == hi) & (total < out.sum())
        if not free.any():
            break
        out = np.clip(out + free * (total - out.sum()) / free.sum(), lo, hi)
    return out


def _wrap(angle_rad: float) -> float:
    """``angle_rad`` wrapped to [−π, π)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def step_fits(
    start: ChainState, settings: GaitSettings, dx_m: float, dy_m: float, dpsi_rad: float
) -> bool:
    """True when the first stage of the step keeps links 1 and 3 within their limits."""
    first, _ = step_stages(start, settings, dx_m, dy_m, dpsi_rad, "check")
    lo = np.asarray(settings.l_min_m) + settings.margin_m
    hi = np.asarray(settings.l_max_m) - settings.margin_m
    l = np.asarray(first.l_target_m)
    return bool(np.all(l >= lo) and np.all(l <= hi))


def largest_step(
    start: ChainState, settings: GaitSettings, dx_m: float, dy_m: float, dpsi_rad: float
) -> float:
    """The largest fraction in (0, 1] of the step that fits (bisection to 1/64); 0 if none."""
    if step_fits(start, settings, dx_m, dy_m, dpsi_rad):
        return 1.0
    lo, hi = 0.0, 1.0
    for _ in range(6):
        mid = 0.5 * (lo + hi)
        if step_fits(start, settings, mid * dx_m, mid * dy_m, mid * dpsi_rad):
            lo = mid
        else:
            hi = mid
    return lo


@dataclass
class Stepper(GaitBase):
    """A gait of ``cycles`` equal steps (Δx, Δy in the robot's frame, Δψ): turn in place
    (``dpsi_rad``), shift sideways (``dy_m``), or any small change of pose.

    A step whose swing would take link 1 or 3 past its limits is scaled down to the largest
    fraction that fits (``largest_step``: the paper's "new final position"), and the stage's
    name says so; a step of which no fraction fits is left whole, the message module calls
    it impossible and the gait stops there (``crawler crawl`` exits with code 1 and the
    reason)."""

    settings: GaitSettings
    dx_m: float = 0.0
    dy_m: float = 0.0
    dpsi_rad: float = 0.0
    cycles: int = 1
    name: str = "step"
    _second: Stage | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        check_int("cycles", self.cycles, 1, 100_000)

    def stage(self, index: int, start: ChainState) -> Stage | None:
        if index >= 2 * self.cycles:
            return None
        if index % 2 == 0:
            k = self._fraction(start)
            name = self.name if k in (0.0, 1.0) else f"{self.name} ({k:.0%} of the step)"
            if k == 0.0:
                k = 1.0
            first, self._second = step_stages(
                start, self.settings, k * self.dx_m, k * self.dy_m, k * self.dpsi_rad, name
            )
            return first
        return self._bring_middle(start)

    def nominal_cycle_s(self) -> float:
        """The swing (at least |Δψ| / the turn rate), the bring, their two settles and the
        pads' switching."""
        s = self.settings
        swing = max(s.stage_time_s, abs(self.dpsi_rad) / s.turn_rate_rad_per_s)
        switching = s.cycle_switching_s([fixed_of(MIDDLE), fixed_of(ENDS)])
        return swing + s.stage_time_s + 2.0 * s.settle_s + switching

    def _fraction(self, start: ChainState) -> float:
        """The fraction of the step that keeps links 1 and 3 within their limits."""
        return largest_step(start, self.settings, self.dx_m, self.dy_m, self.dpsi_rad)

    def _bring_middle(self, start: ChainState) -> Stage:
        assert self._second is not None  # the cycle's first stage set it
        return bring_middle(
            start, np.asarray(self._second.l_target_m), self.settings, self._second.name
        )

    def predicted_cycle(self, start_lengths_m: np.ndarray) -> tuple[float, float]:
        """The step itself: |(Δx, Δy)| and Δψ per cycle, scaled as the first step from the
        straight chain of ``start_lengths_m`` is."""
        straight = ChainState(np.zeros(2), np.asarray(start_lengths_m, float), np.zeros(3))
        k = self._fraction(straight)
        return k * math.hypot(self.dx_m, self.dy_m), k * self.dpsi_rad


RECENTER_BELOW = 0.5
"""``Goto`` (and the stage learner's step) brings links that are off mid-stroke back to it
before a step of which less than this share fits."""
OFF_MID_SHARE = 0.5
"""``Goto``'s "off mid-stroke": a link farther than this share of its half stroke from it."""


def off_mid_stroke(start: ChainState, settings: GaitSettings, share: float) -> bool:
    """Some link is farther than ``share`` of its half stroke from mid-stroke."""
    lo, hi = np.asarray(settings.l_min_m), np.asarray(settings.l_max_m)
    return bool(np.max(np.abs(start.l_m - 0.5 * (lo + hi)) / (0.5 * (hi - lo))) > share)


@dataclass
class Goto(GaitBase):
    """The goal-seeking gait block: reach the pose ``goal`` (x, y, heading) on an open plane.

    At every stage boundary, from the measured state: if the goal is farther than
    ``approach_m``, turn towards it (steps of at most ``max_turn_rad``) until it lies within
    ``aim_rad`` of the heading, then crawl (inchworm cycles, the last one shortened to land
    on the goal's distance); with ``reverse``, it crawls backward, its tail turned towards
    the goal, where that turns it less in all (``turning_rad``: towards the goal and then to
    the goal's heading); once near, turn to the goal's heading (the same steps) and step onto
    the goal pose (steps scaled to fit the links' limits). Links at a limit, or off
    mid-stroke before a step of which less than ``recenter_below`` fits, go back to
    mid-stroke first. Done when within ``tol_bl`` · BL and ``tol_rad``, or after
    ``max_stages``.
    """

    settings: GaitSettings
    goal: tuple[float, float, float]
    tol_bl: float = 0.01
    tol_rad: float = math.radians(1.0)
    approach_m: float = 0.08
    aim_rad: float = math.radians(8.0)
    max_turn_rad: float = math.radians(45.0)
    max_stages: int = 400
    reverse: bool = True
    recenter_below: float = RECENTER_BELOW
    name: str = "goto"
    seeks_goal: ClassVar[bool] = True
    _pending: Stage | None = field(default=None, repr=False)
    _crawl_pull: np.ndarray | None = field(default=None, repr=False)
    replans: int = 0

    @staticmethod
    def least_time_s(settings: GaitSettings, distance_m: float, turn_rad: float) -> float:
        """A lower bound of the time to the goal: whole strokes at the longest reach (each
        cycle two stages and two settles) and the turns at the settings' turn rate."""
        stroke_m = float(np.sum(np.subtract(settings.l_max_m, settings.l_min_m)))
        cycles = distance_m / stroke_m
        crawl_s = cycles * 2.0 * (settings.stage_time_s + settings.settle_s)
        return crawl_s + abs(turn_rad) / settings.turn_rate_rad_per_s

    def error(self, start: ChainState) -> tuple[float, float, float]:
        """The goal in the robot's frame: (Δx, Δy) [m] and Δψ [rad] wrapped to (−π, π]."""
        x, y, h = body_pose(start.points())
        gx, gy, gh = self.goal
        c, s = math.cos(h), math.sin(h)
        dx, dy = gx - x, gy - y
        dpsi = (gh - h + math.pi) % (2.0 * math.pi) - math.pi
        return c * dx + s * dy, -s * dx + c * dy, dpsi

    def reached(self, start: ChainState) -> bool:
        dx, dy, dpsi = self.error(start)
        return (
            math.hypot(dx, dy) <= self.tol_bl * self.settings.body_length
            and abs(dpsi) <= self.tol_rad
        )

    def stage(self, index: int, start: ChainState) -> Stage | None:
        if self._pending is not None:  # the second half of a cycle, rebuilt from the state
            stage, self._pending = self._pending, None
            if stage.modes == ENDS:
                return bring_middle(start, np.asarray(stage.l_target_m), self.settings, stage.name)
            return inchworm_stage(
                start,
                self.settings,
                reach=False,
                forward=stage.modes == HEAD,
                lengths=np.asarray(stage.l_target_m),
            )
        if index >= self.max_stages or self.reached(start):
            return None
        self.replans += 1
        dx, dy, dpsi = self.error(start)
        distance = math.hypot(dx, dy)
        if distance > self.approach_m:
            bearing = math.atan2(dy, dx)
            forward = not self.reverse or self.turning_rad(bearing, dpsi, True) <= (
                self.turning_rad(bearing, dpsi, False)
            )
            aim = bearing if forward else _wrap(bearing + math.pi)
            if abs(aim) > self.aim_rad:
                turn = max(-self.max_turn_rad, min(self.max_turn_rad, aim))
                return self._step(start, 0.0, 0.0, turn, "turn towards the goal")
            return self._crawl(start, distance - 0.5 * self.approach_m, forward)
        if abs(dpsi) > self.max_turn_rad:  # near: turn to the goal's heading first
            turn = math.copysign(self.max_turn_rad, dpsi)
            return self._step(start, 0.0, 0.0, turn, "turn to the goal's heading")
        return self._step(start, dx, dy, dpsi, "step onto the goal")

    @staticmethod
    def turning_rad(bearing_rad: float, dpsi_rad: float, forward: bool) -> float:
        """How far the robot turns to reach the goal crawling ``forward`` (or backward): to
        face the goal with its head (tail), then to the goal's heading. The crawl is as
        long either way, so the least-time direction is the one of the least turning
        (as a car's planner compares its forward and reverse paths)."""
        aim = bearing_rad if forward else _wrap(bearing_rad + math.pi)
        return abs(aim) + abs(_wrap(dpsi_rad - aim))

    def _step(self, start: ChainState, dx: float, dy: float, dpsi: float, name: str) -> Stage:
        k = largest_step(start, self.settings, dx, dy, dpsi)
        if k == 0.0 or (
            k < self.recenter_below and off_mid_stroke(start, self.settings, OFF_MID_SHARE)
        ):
            # the links at (or near) a limit leave room for a sliver of the step only: back
            # to mid-stroke first
            return self._recenter(start, forward=dx >= 0.0)
        first, second = step_stages(start, self.settings, k * dx, k * dy, k * dpsi, name)
        self._pending = second
        return first

    def _recenter(self, start: ChainState, forward: bool) -> Stage:
        """Bring every link to mid-stroke along the heading, with the rear support fixed when
        the goal is ahead (the front one otherwise): room for the steps."""
        mid = 0.5 * (np.asarray(self.settings.l_min_m) + np.asarray(self.settings.l_max_m))
        grows = mid.sum() >= start.l_m.sum()
        return inchworm_stage(
            start, self.settings, reach=grows == forward, forward=forward, lengths=mid
        )

    def _crawl(self, start: ChainState, distance_m: float, forward: bool = True) -> Stage:
        """One inchworm cycle that moves the chain by at most ``distance_m``: reach with the
        rear support fixed, then pull with the front one fixed (tail and head, or head and
        tail for ``forward=False``), to the retracted lengths or, in the last cycle, to
        mid-stroke (room for the steps onto the goal)."""
        reach, pull = crawl_lengths(start.l_m, self.settings, distance_m)
        self._pending = Stage(
            modes=HEAD if forward else TAIL,
            phi_target_rad=tuple(start.phi_rad.tolist()),
            l_target_m=tuple(pull.tolist()),
            law=self.settings.law,
            duration_s=self.settings.stage_time_s,
            settle_s=self.settings.settle_s,
            name="pull ahead" if forward else "pull back",
        )
        return inchworm_stage(start, self.settings, reach=True, forward=forward, lengths=reach)

    def instead_of(self, stage: Stage, start: ChainState, message: str) -> Stage | None:
        """A step of a quarter of the remaining error in place of a refused swing (the paper's
        message module: the gait block chooses a new target)."""
        if not stage.name.endswith("swing the ends"):
            return None
        dx, dy, dpsi = self.error(start)
        self._pending = None
        first, second = step_stages(
            start,
            self.settings,
            0.25 * dx,
            0.25 * dy,
            0.25 * dpsi,
            stage.name.split(":")[0] + " (smaller)",
        )
        self._pending = second
        return first


TURN_PER_CYCLE_RAD = math.radians(45.0)
"""Heading change of one turn-in-place cycle (links 1 and 3 stretch to 1.2 l^0 for it)."""
SHIFT_PER_CYCLE_BL = 0.2
"""Sideways step of one shift cycle, in body lengths."""

GaitFactory = Callable[[GaitSettings, "tuple[float, float, float] | None", int], Gait]
"""``make(settings, goal, cycles)``: a gait for these settings (goal: goal-seeking gaits)."""


@dataclass(frozen=True)
class GaitEntry:
    """One line of ``GAITS``: the gait's class (what a runner asks of it before it exists:
    does it seek a goal?) and how to make one."""

    gait_class: type[GaitBase]
    make: GaitFactory

    @property
    def seeks_goal(self) -> bool:
        """True for a goal-seeking gait: it runs on ``CrawlerGoal`` until ``reached``."""
        return bool(self.gait_class.seeks_goal)

    def __call__(
        self, settings: GaitSettings, goal: tuple[float, float, float] | None, cycles: int
    ) -> Gait:
        return self.make(settings, goal, cycles)


def _stepper(name: str, **step: float) -> GaitFactory:
    def make(
        settings: GaitSettings, goal: tuple[float, float, float] | None, cycles: int
    ) -> Stepper:
        bl = settings.body_length
        scaled = {k: v * bl if k == "dy_m" else v for k, v in step.items()}
        return Stepper(settings, cycles=cycles, name=name, **scaled)

    return make


def _goto(reverse: bool) -> GaitFactory:
    def make(settings: GaitSettings, goal: tuple[float, float, float] | None, cycles: int) -> Goto:
        if goal is None:
            raise ValueError("the goto gait needs a goal (the env's task='goal')")
        return Goto(
            settings, goal=goal, reverse=reverse, name="goto" if reverse else "goto-forward"
        )

    return make


GAITS: dict[str, GaitEntry] = {
    "inchworm": GaitEntry(
        Inchworm, lambda s, goal, cycles: Inchworm(s, forward=True, cycles=cycles)
    ),
    "inchworm-back": GaitEntry(
        Inchworm,
        lambda s, goal, cycles: Inchworm(s, forward=False, cycles=cycles, name="inchworm-back"),
    ),
    "turn-left": GaitEntry(Stepper, _stepper("turn-left", dpsi_rad=TURN_PER_CYCLE_RAD)),
    "turn-right": GaitEntry(Stepper, _stepper("turn-right", dpsi_rad=-TURN_PER_CYCLE_RAD)),
    "shift-left": GaitEntry(Stepper, _stepper("shift-left", dy_m=SHIFT_PER_CYCLE_BL)),
    "shift-right": GaitEntry(Stepper, _stepper("shift-right", dy_m=-SHIFT_PER_CYCLE_BL)),
    "goto": GaitEntry(Goto, _goto(reverse=True)),
    "goto-forward": GaitEntry(Goto, _goto(reverse=False)),
}
"""Gaits by name: ``GAITS[name](settings, goal, cycles)`` (goal: goal-seeking gaits only). A
new gait is one class (``GaitBase`` gives the defaults) and one line here."""
