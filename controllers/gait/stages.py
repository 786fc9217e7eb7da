"""The gait control block's vocabulary (paper, sections 3-4 and 7): supports, stages, gaits.

The gait block "determines the final position the robot must move to at this stage of motion
and how that motion is realised (which supports are fixed, which links move, the
constraints)"; when a stage ends (eq. 38-39) "the final position becomes the initial one for
the next stage of the gait". Here:

* ``SupportMode``: a support on its f_max pad (fixed) or its f_min pad (free), eq. (2)-(3);
* ``ChainState``: where the chain is at the start of a stage (measured, not planned);
* ``Stage``: which supports are fixed, the target configuration, the angle laws, the
  duration. ``Stage.corrector_task`` hands it to the reference-input block with the anchored
  pair of supports that the fixed ones define;
* ``Gait``: chooses the stages one by one from the measured state, and answers the message
  module's "motion impossible" with another stage (or none).

``ConfigurationChange`` is the paper's one-stage gait (section 4, eq. 4-5). Pure numpy.
"""

from __future__ import annotations

import enum
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar, Protocol, cast

import numpy as np
import numpy.typing as npt

from controllers.paper.angle_laws import resolve_law
from controllers.paper.corrector import CorrectorTask, Laws
from controllers.paper.kinematics import chain_points
from controllers.validation import check_array, check_scalar


class SupportMode(enum.StrEnum):
    """Friction mode of one support, eq. (2)."""

    FIXED = "fixed"  # pad 9 on the floor: f = f_max, the support is meant to stay put (eq. 3)
    FREE = "free"  # pad 10 on the floor: f = f_min, the support slides


PAPER_MODES: tuple[SupportMode, ...] = (
    SupportMode.FIXED,
    SupportMode.FREE,
    SupportMode.FREE,
    SupportMode.FIXED,
)
"""The paper's maneuver (eq. 5): end supports fixed, middle supports free."""


def parse_modes(modes: Sequence[SupportMode | str | bool]) -> tuple[SupportMode, ...]:
    """Four support modes ("fixed"/"free", or True for fixed) as ``SupportMode``."""
    if isinstance(modes, str) or len(modes) != 4:
        raise ValueError(f"support modes must be 4 values for O1..O4, got {modes!r}")
    out = []
    for m in modes:
        if isinstance(m, bool | np.bool_):
            out.append(SupportMode.FIXED if m else SupportMode.FREE)
            continue
        try:
            out.append(SupportMode(m))
        except ValueError:
            raise ValueError(
                f"support modes must each be 'fixed' or 'free', got {list(modes)!r}"
            ) from None
    return tuple(out)


def switching_wait_s(
    before: Sequence[bool],
    after: Sequence[bool],
    engage_s: Sequence[float],
    release_s: Sequence[float],
) -> float:
    """How long the pads take to switch from ``before`` to ``after`` (True: fixed, O1..O4):
    the slowest engagement of a support that becomes fixed and release of one that becomes
    free, the pads switching together with the chain at rest (0 when none switches)."""
    wait = 0.0
    for was, now, engage, release in zip(before, after, engage_s, release_s, strict=True):
        if now and not was:
            wait = max(wait, float(engage))
        elif was and not now:
            wait = max(wait, float(release))
    return wait


def switching_hold_s(wait_s: float, dt_s: float) -> float:
    """The hold at a stage's start for pads that switch in ``wait_s``, with references sampled
    every ``dt_s``: the wait in whole steps and one step more, since the references' rates
    and accelerations are central differences, which start a step before the motion (0 when
    nothing waits)."""
    if wait_s <= 0:
        return 0.0
    return (math.ceil(wait_s / dt_s - 1e-9) + 1) * dt_s


def anchors_of(modes: Sequence[SupportMode | str | bool]) -> tuple[int, int]:
    """The anchored pair (a, b) of supports for the corrector, from the fixed supports.

    The pair that encloses links able to move (two or three links between consecutive fixed
    supports); without one, (k, k) for the first fixed support O_k (an open chain about it).
    """
    fixed = [k + 1 for k, m in enumerate(parse_modes(modes)) if m is SupportMode.FIXED]
    if not fixed:
        raise ValueError("a stage needs at least one fixed support (all four are free)")
    for a, b in itertools.pairwise(fixed):
        if b - a >= 2:
            return a, b
    return fixed[0], fixed[0]


@dataclass(frozen=True)
class ChainState:
    """The chain at the start of a stage (SI units, radians).

    Attributes:
        o1_m: (2,) position of O1.
        l_m: (3,) link lengths.
        phi_rad: (3,) absolute link angles.
    """

    o1_m: np.ndarray
    l_m: np.ndarray
    phi_rad: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "o1_m", check_array("ChainState.o1_m", self.o1_m, (2,)))
        object.__setattr__(
            self, "l_m", check_array("ChainState.l_m", self.l_m, (3,), 0.0, lo_open=True)
        )
        object.__setattr__(self, "phi_rad", check_array("ChainState.phi_rad", self.phi_rad, (3,)))

    def points(self) -> np.ndarray:
        """(4, 2) positions of O1..O4 (eq. 6-11)."""
        return chain_points(self.o1_m, self.l_m, self.phi_rad)


def body_pose(points: Sequence[Sequence[float]] | np.ndarray) -> tuple[float, float, float]:
    """The robot's pose (x, y, heading [rad]) from O1..O4, four rows (x, y, ...): the midpoint
    of O1 and O4 and the direction from O1 to O4. Rows of Python floats keep numpy's per-call
    cost out of the env's step."""
    (x1, y1, *_), _, _, (x4, y4, *_) = points
    return float(0.5 * (x1 + x4)), float(0.5 * (y1 + y4)), float(np.arctan2(y4 - y1, x4 - x1))


@dataclass(frozen=True)
class Stage:
    """One stage of a gait.

    Attributes:
        modes: Friction mode of O1..O4 during the stage (eq. 2).
        phi_target_rad: (3,) absolute link angles at the end.
        l_target_m: (3,) link lengths at the end; None keeps the lengths of the start.
        law: Time profile s(τ) of the angles (and nominal lengths), one or one per link.
        duration_s: Time T of the motion.
        settle_s: Time held at the target after T (and the coast), before the next stage
            switches the pads.
        name: A label for plots and recordings.
        coast_s: Time after T with every support free (f_min): the chain, its links held,
            glides on what momentum it has.
        lead_s: The pads take ``next_fixed`` this long before the stage ends (its settle,
            coast and the end of its motion), overlapping the next stage's switch with the
            deceleration; 0: they switch at the next stage's start.
        next_fixed: The fixed supports the pads switch to ``lead_s`` before the end.
    """

    modes: tuple[SupportMode, ...]
    phi_target_rad: tuple[float, float, float]
    l_target_m: tuple[float, float, float] | None = None
    law: Laws = "linear"
    duration_s: float = 8.0
    settle_s: float = 0.0
    name: str = ""
    coast_s: float = 0.0
    lead_s: float = 0.0
    next_fixed: tuple[bool, bool, bool, bool] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "modes", parse_modes(self.modes))
        check_scalar("Stage.coast_s", self.coast_s, 0.0, 3600.0)
        check_scalar(
            "Stage.lead_s",
            self.lead_s,
            0.0,
            self.duration_s + self.coast_s + self.settle_s,
            note="within the stage",
        )
        if self.lead_s > 0 and self.next_fixed is None:
            raise ValueError("Stage.lead_s > 0 needs next_fixed, the pads it switches to")
        if self.next_fixed is not None:
            nxt = tuple(m is SupportMode.FIXED for m in parse_modes(self.next_fixed))
            object.__setattr__(self, "next_fixed", nxt)
        anchors_of(self.modes)
        object.__setattr__(
            self,
            "phi_target_rad",
            tuple(check_array("Stage.phi_target_rad", self.phi_target_rad, (3,)).tolist()),
        )
        if self.l_target_m is not None:
            object.__setattr__(
                self,
                "l_target_m",
                tuple(
                    check_array(
                        "Stage.l_target_m", self.l_target_m, (3,), 0.0, lo_open=True
                    ).tolist()
                ),
            )
        for law in self.law if isinstance(self.law, tuple) else (self.law,):
            resolve_law(law)
        check_scalar("Stage.duration_s", self.duration_s, 0.0, 3600.0, lo_open=True)
        check_scalar("Stage.settle_s", self.settle_s, 0.0, 3600.0)

    @property
    def total_s(self) -> float:
        """The stage's time after its pads have switched: motion, coast and settle."""
        return self.duration_s + self.coast_s + self.settle_s

    def friction_schedule(self) -> list[tuple[float, tuple[bool, ...]]]:
        """[(time from the motion's start [s], fixed supports from then on)]: the stage's
        pads, every pad free for the coast, and the next stage's ``lead_s`` before the end."""
        out: list[tuple[float, tuple[bool, ...]]] = [(0.0, self.fixed)]
        if self.coast_s > 0:
            out += [(self.duration_s, (False,) * 4), (self.duration_s + self.coast_s, self.fixed)]
        if self.lead_s > 0:
            assert self.next_fixed is not None  # __post_init__ checks it
            at = self.total_s - self.lead_s
            out = [(t, f) for t, f in out if t < at] + [(at, self.next_fixed)]
        return out

    def end_points(self, start: ChainState) -> np.ndarray:
        """(4, 2) O1..O4 at the stage's targets, its first fixed support where ``start`` has
        it (the start's lengths where the stage sets none)."""
        lengths = start.l_m if self.l_target_m is None else np.asarray(self.l_target_m)
        pts = chain_points(np.zeros(2), lengths, np.asarray(self.phi_target_rad))
        k = self.fixed.index(True)
        return cast(np.ndarray, pts + (start.points()[k] - pts[k]))

    @property
    def anchors(self) -> tuple[int, int]:
        """The anchored pair of supports (``anchors_of`` the modes)."""
        return anchors_of(self.modes)

    @property
    def fixed(self) -> tuple[bool, ...]:
        """True for each support on its f_max pad."""
        return tuple(m is SupportMode.FIXED for m in self.modes)

    def corrector_task(
        self, start: ChainState, dl_max_m: np.ndarray, dl_min_m: np.ndarray
    ) -> CorrectorTask:
        """The reference-input block's task for this stage from the measured ``start``.

        ``dl_max_m``, ``dl_min_m`` are the limits Δl_i,max, Δl_i,min relative to the start
        lengths (eq. 18); ``limits_from`` turns the drives' absolute limits into them.
        """
        l_target = None if self.l_target_m is None else np.asarray(self.l_target_m)
        return CorrectorTask(
            phi_initial_rad=start.phi_rad,
            phi_target_rad=np.asarray(self.phi_target_rad),
            l0=start.l_m,
            dl_max=dl_max_m,
            dl_min=dl_min_m,
            o1=start.o1_m,
            l_target=l_target,
            anchors=self.anchors,
        )


def limits_from(
    start: ChainState, l_min_m: npt.ArrayLike, l_max_m: npt.ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    """(Δl_max, Δl_min) relative to the start lengths from absolute limits (eq. 18); a
    measured length a hair beyond a limit counts as at the limit."""
    return (
        np.maximum(np.asarray(l_max_m, dtype=float) - start.l_m, 0.0),
        np.maximum(start.l_m - np.asarray(l_min_m, dtype=float), 0.0),
    )


class Gait(Protocol):
    """The gait block: the next stage from the measured state, what to do instead of a stage
    the message module declares impossible, and what its runners ask of it.

    Every runner (the gait controller, ``crawler crawl``, ``goto``, the passages) uses these
    members and nothing else; ``GaitBase`` gives the defaults of a gait that seeks no goal.
    A goal-seeking gait (``seeks_goal``) also has ``goal`` (x [m], y [m], heading [rad] in the
    controller's frame, set by the controller before every stage), ``reached`` and
    ``replans``; it runs until ``reached``.
    """

    seeks_goal: ClassVar[bool]

    @property
    def name(self) -> str:
        """A label for plots, recordings and messages."""
        ...

    def stage(self, index: int, start: ChainState) -> Stage | None:
        """The ``index``-th stage (0, 1, ...) starting from ``start``; None when done."""
        ...

    def instead_of(self, stage: Stage, start: ChainState, message: str) -> Stage | None:
        """Another stage for one that is impossible (``message`` says why); None: stop."""
        ...

    def check_trajectory(self, points_m: np.ndarray) -> str | None:
        """None when the planned chain (N, 4, 2) is clear of what the gait knows of the
        surface, else why not (the stage then goes to ``instead_of``)."""
        ...

    def predicted_cycle(self, start_lengths_m: np.ndarray) -> tuple[float, float | None] | None:
        """The kinematics' displacement [m] and heading change [rad] per cycle with the
        supports held (None where it predicts none), from links of ``start_lengths_m``."""
        ...

    def nominal_cycle_s(self) -> float | None:
        """The time of one cycle on the nominal robot (motion, coast and settle of its
        stages, and the pads' switching waits between them), or None where it has no fixed
        cycle."""
        ...


class GoalGait(Gait, Protocol):
    """What a goal-seeking gait (``seeks_goal``) has besides ``Gait``'s members."""

    goal: tuple[float, float, float]
    replans: int

    def reached(self, start: ChainState) -> bool:
        """The chain ``start`` is at the goal, within the gait's tolerances."""
        ...


class GaitBase:
    """The defaults of ``Gait``: no goal, no prediction, every trajectory clear, and a stage
    that is impossible ends the gait."""

    seeks_goal: ClassVar[bool] = False

    def instead_of(self, stage: Stage, start: ChainState, message: str) -> Stage | None:
        return None

    def check_trajectory(self, points_m: np.ndarray) -> str | None:
        return None

    def predicted_cycle(self, start_lengths_m: np.ndarray) -> tuple[float, float | None] | None:
        return None

    def nominal_cycle_s(self) -> float | None:
        return None


@dataclass(frozen=True)
class ConfigurationChange(GaitBase):
    """The paper's gait (section 4): one stage, O1 and O4 fixed, O2 and O3 free (eq. 5).

    Links 1 and 3 turn by ``law`` (eq. 46 for the linear law) to ``phi_target_rad``; every
    link ends at its initial length. "Motion impossible" ends the gait: the paper's message
    module reports to the gait block, which here has no other target to offer.
    """

    phi_target_rad: tuple[float, float, float]
    law: Laws = "linear"
    duration_s: float = 8.0
    name: str = "configuration change"

    def stage(self, index: int, start: ChainState) -> Stage | None:
        if index > 0:
            return None
        return Stage(
            modes=PAPER_MODES,
            phi_target_rad=self.phi_target_rad,
            law=self.law,
            duration_s=self.duration_s,
            name=self.name,
        )
