"""A straight gait given by its phases: what ``crawler optimize-gait`` searches and a gait file
holds.

A cycle is a sequence of phases; each phase is one stage of the gait block: which supports
are fixed (one, two or three), the link lengths at its end (as shares of each drive's
stroke), its time law (rest-to-rest quintic, constant-speed linear, bang-bang with a given
accelerating share, or the minimum-time law of ``controllers.gait.bound``, which rides the
fixed supports' friction cone at a share of it), the settle, a coast with every pad free,
and how early the next phase's pads switch (overlapping the deceleration). The fixed
supports stay where they are; the free ones go to where the phase's lengths put them along
the heading, the length between two fixed supports being the measured one. Backward
crawling mirrors the phases (O1 ↔ O4, link 1 ↔ link 3). Pure numpy.
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass, replace
from typing import cast

import numpy as np

from controllers.gait.bound import LumpedChain, min_time_stage
from controllers.gait.catalogue import (
    SETTLE_RANGE_S,
    STAGE_TIME_RANGE_S,
    TAIL,
    GaitSettings,
    fit_lengths,
    fixed_of,
    min_time_law,
    points_stage,
    smoothed_bang_bang,
)
from controllers.gait.stages import ChainState, GaitBase, Stage, SupportMode, body_pose
from controllers.paper.angle_laws import bang_bang
from controllers.validation import check_choice, check_int, check_scalar

PHASE_LAWS = ("quintic", "linear", "bang-bang", "min-time")
"""The time laws a phase may use."""
LENGTH_TOL_M = 1e-4
"""A measured span within this of the phase's counts as the phase's."""
SETUP_USE = 0.7
"""The share of the friction cone the set-up stage (to the cycle's start lengths) plans with."""


@dataclass(frozen=True)
class Phase:
    """One stage of a periodic gait.

    Attributes:
        fixed: (4,) True for each support on its f_max pad (one to three of them).
        lengths: (3,) each link's length at the end, as the share of its stroke
            (0: l_min, 1: l_max, the gait's margin kept).
        law: One of ``PHASE_LAWS``.
        duration_s: The motion's time T (not for "min-time", which computes it).
        accel_share: "bang-bang": the share of T spent accelerating.
        friction_use: "min-time": the share of the friction capacities it plans with.
        settle_s: Hold at the end, pads as in the phase.
        coast_s: Every pad free after the motion, links held.
        lead_s: The next phase's pads switch this long before this phase ends.
        smooth: "bang-bang" and "min-time": the law is (1 − smooth) of the bang-bang profile
            plus smooth of the quintic (0: bang-bang; the same T, softer force steps).
    """

    fixed: tuple[bool, bool, bool, bool]
    lengths: tuple[float, float, float]
    law: str = "quintic"
    duration_s: float | None = 1.0
    accel_share: float = 0.5
    friction_use: float = 0.8
    settle_s: float = 0.0
    coast_s: float = 0.0
    lead_s: float = 0.0
    smooth: float = 0.0

    def __post_init__(self) -> None:
        if len(self.fixed) != 4 or not all(isinstance(f, bool) for f in self.fixed):
            raise ValueError(f"fixed must be 4 booleans (O1..O4), got {self.fixed!r}")
        object.__setattr__(self, "fixed", tuple(self.fixed))
        held = sum(self.fixed)
        check_int("number of fixed supports", held, 1, 3)
        if len(self.lengths) != 3:
            raise ValueError(f"lengths must be 3 shares of the strokes, got {self.lengths!r}")
        object.__setattr__(
            self,
            "lengths",
            tuple(check_scalar(f"lengths[{i}]", x, 0.0, 1.0) for i, x in enumerate(self.lengths)),
        )
        check_choice("law", self.law, PHASE_LAWS)
        if self.law != "min-time":
            if self.duration_s is None:
                raise ValueError(f"duration_s is needed by the {self.law!r} law")
            check_scalar("duration_s", self.duration_s, *STAGE_TIME_RANGE_S)
        check_scalar("accel_share", self.accel_share, 0.05, 0.95)
        check_scalar("friction_use", self.friction_use, 0.05, 1.0)
        check_scalar("settle_s", self.settle_s, *SETTLE_RANGE_S)
        check_scalar("coast_s", self.coast_s, *SETTLE_RANGE_S)
        check_scalar("lead_s", self.lead_s, 0.0, 10.0)
        check_scalar("smooth", self.smooth, 0.0, 1.0)


def _spans(fixed: tuple[bool, ...]) -> list[tuple[int, int]]:
    """Consecutive fixed supports (0-based) with links between them."""
    idx = [k for k, f in enumerate(fixed) if f]
    return list(itertools.pairwise(idx))


def place_free(
    x_m: np.ndarray,
    fixed: tuple[bool, ...],
    lengths_m: np.ndarray,
    lo_m: np.ndarray | None = None,
    hi_m: np.ndarray | None = None,
) -> np.ndarray:
    """(4,) positions along the heading: the fixed supports where ``x_m`` has them, the free
    ones at ``lengths_m`` from their neighbours: outwards from the first and the last fixed
    support, and inside a span between two fixed ones with the span's links changed by equal
    amounts (within [lo_m, hi_m]) to fit its measured length (``catalogue.fit_lengths``)."""
    out = np.array(x_m, dtype=float)
    lengths = np.asarray(lengths_m, dtype=float)
    lo = np.full(3, -np.inf) if lo_m is None else np.asarray(lo_m)
    hi = np.full(3, np.inf) if hi_m is None else np.asarray(hi_m)
    idx = [k for k, f in enumerate(fixed) if f]
    for k in range(idx[0] - 1, -1, -1):
        out[k] = out[k + 1] - lengths[k]
    for k in range(idx[-1] + 1, 4):
        out[k] = out[k - 1] + lengths[k - 1]
    for a, b in itertools.pairwise(idx):
        if b - a < 2:
            continue
        fit = fit_lengths(lengths[a:b], float(out[b] - out[a]), lo[a:b], hi[a:b])
        out[a + 1 : b] = out[a] + np.cumsum(fit)[:-1]
    return out


@dataclass
class PeriodicGait(GaitBase):
    """A straight crawl of ``cycles`` cycles of ``phases``, forward or backward.

    Raises ``ValueError`` (one line, naming the phase) when a phase would change the length
    between two supports it holds, when a phase's lengths leave the strokes, or when the
    "min-time" law is asked for without ``chain``."""

    settings: GaitSettings
    phases: tuple[Phase, ...]
    cycles: int = 1
    forward: bool = True
    chain: LumpedChain | None = None
    name: str = "periodic"

    def __post_init__(self) -> None:
        check_int("cycles", self.cycles, 1, 100_000)
        check_int("number of phases", len(self.phases), 1, 16)
        self.phases = tuple(self.phases)
        lengths = [self.lengths_m(p) for p in self.phases]
        for j, phase in enumerate(self.phases):
            before = lengths[j - 1]
            for a, b in _spans(phase.fixed):
                span, was = float(lengths[j][a:b].sum()), float(before[a:b].sum())
                if abs(span - was) > LENGTH_TOL_M:
                    raise ValueError(
                        f"phase {j} holds O{a + 1} and O{b + 1} but changes their distance "
                        f"from {was:.4f} m to {span:.4f} m: the lengths of links "
                        f"{a + 1}..{b} must add up to the same in phases {j - 1} and {j}"
                    )
            if phase.law == "min-time" and self.chain is None:
                raise ValueError(f"phase {j}: the 'min-time' law needs the robot's masses")

    def lengths_m(self, phase: Phase) -> np.ndarray:
        """(3,) the phase's end lengths [m]."""
        s = self.settings
        lo = np.asarray(s.l_min_m) + s.margin_m
        hi = np.asarray(s.l_max_m) - s.margin_m
        return cast(np.ndarray, lo + np.asarray(phase.lengths) * (hi - lo))

    def cycle_displacement_m(self) -> float:
        """How far every support moves per cycle with the supports held (the kinematics)."""
        x = np.concatenate(([0.0], np.cumsum(self.lengths_m(self.phases[-1]))))
        x0 = x.copy()
        for phase in self.phases:
            x = place_free(x, phase.fixed, self.lengths_m(phase))
        return float(x[0] - x0[0])

    def nominal_cycle_s(self) -> float:
        """The cycle's time on the nominal chain (the kinematics' displacements; every
        phase's motion, coast and settle, and the pads' switching)."""
        x = np.concatenate(([0.0], np.cumsum(self.lengths_m(self.phases[-1]))))
        total = 0.0
        for phase in self.phases:
            after = place_free(x, phase.fixed, self.lengths_m(phase))
            if phase.law == "min-time":
                assert self.chain is not None  # __post_init__ checks it
                duration, _ = min_time_stage(self.chain, phase.fixed, after - x, phase.friction_use)
                duration = max(duration, STAGE_TIME_RANGE_S[0])
            else:
                assert phase.duration_s is not None
                duration = phase.duration_s
            total += duration + phase.coast_s + phase.settle_s
            x = after
        return total + self.settings.cycle_switching_s([p.fixed for p in self.phases])

    def predicted_cycle(self, start_lengths_m: np.ndarray) -> tuple[float, None]:
        return abs(self.cycle_displacement_m()), None

    @property
    def setup_stage(self) -> bool:
        """True when the first phase holds a span: the chain is first set to the cycle's
        start lengths (one stage, the tail fixed)."""
        return bool(_spans(self.phases[0].fixed))

    def stage(self, index: int, start: ChainState) -> Stage | None:
        offset = 1 if self.setup_stage else 0
        n = len(self.phases)
        if index >= offset + self.cycles * n:
            return None
        pts = start.points()
        _, _, heading = body_pose(pts)
        order = slice(None) if self.forward else slice(None, None, -1)
        if index < offset:  # the chain to the cycle's start lengths, its rear support fixed
            last = self.phases[n - 1]
            u = self._direction(heading)
            p = pts[order]
            target = p[0] + np.concatenate(([0.0], np.cumsum(self.lengths_m(last))))[:, None] * u
            modes = TAIL if self.forward else TAIL[::-1]
            stage = points_stage(start, modes, target[order], self.settings, "set up")
            if self.chain is None:
                return replace(stage, settle_s=0.0)
            # at the minimum time, with the margin of the template's default friction use
            moved = np.hypot(*(target[order] - pts).T)
            duration, share = min_time_stage(self.chain, fixed_of(modes), moved, SETUP_USE)
            return replace(
                stage,
                settle_s=0.0,
                duration_s=min(max(duration, STAGE_TIME_RANGE_S[0]), STAGE_TIME_RANGE_S[1]),
                law=functools.partial(bang_bang, share=share),
            )
        j = (index - offset) % n
        last_stage = index == offset + self.cycles * n - 1
        nxt = None if last_stage else self.phases[(j + 1) % n]
        # backward, the phases are crawled by the mirrored robot: O4 first, along −heading
        return self._phase_stage(start, pts, heading, self.phases[j], nxt, j)

    def _direction(self, heading: float) -> np.ndarray:
        sign = 1.0 if self.forward else -1.0
        return cast(np.ndarray, sign * np.array([math.cos(heading), math.sin(heading)]))

    def _phase_stage(
        self,
        start: ChainState,
        pts: np.ndarray,
        heading: float,
        phase: Phase,
        nxt: Phase | None,
        j: int,
    ) -> Stage:
        order = slice(None) if self.forward else slice(None, None, -1)
        u = self._direction(heading)
        p = pts[order]  # the chain in the crawl's frame (mirrored when backward), rear first
        fixed = phase.fixed
        x = (p - p[0]) @ u
        lo = np.asarray(self.settings.l_min_m) + self.settings.margin_m
        hi = np.asarray(self.settings.l_max_m) - self.settings.margin_m
        target_x = place_free(x, fixed, self.lengths_m(phase), lo[order], hi[order])
        target = p.copy()
        for k in range(4):
            if not fixed[k]:
                # from the nearest fixed support behind (or ahead, for the ones before it)
                ref = max((i for i in range(k) if fixed[i]), default=None)
                if ref is None:
                    ref = min(i for i in range(k + 1, 4) if fixed[i])
                target[k] = p[ref] + (target_x[k] - x[ref]) * u
        modes = tuple(SupportMode.FIXED if f else SupportMode.FREE for f in fixed)
        moved = np.hypot(*(target - p).T)
        duration = phase.duration_s
        law: object = phase.law
        if phase.law == "bang-bang":
            law = functools.partial(
                smoothed_bang_bang, share=phase.accel_share, smooth=phase.smooth
            )
        elif phase.law == "min-time":
            assert self.chain is not None  # __post_init__ checks it
            # the chain's masses and loads are O1..O4's: back from the crawl's frame
            held = fixed if self.forward else fixed[::-1]
            duration, law = min_time_law(
                self.chain, held, moved[order], phase.friction_use, phase.smooth
            )
        assert duration is not None  # Phase.__post_init__ checks it
        stage = points_stage(
            start,
            modes if self.forward else modes[::-1],
            target[order],
            self.settings,
            f"phase {j + 1}",
            duration,
        )
        next_fixed = (
            None
            if nxt is None or phase.lead_s <= 0
            else (nxt.fixed if self.forward else nxt.fixed[::-1])
        )
        total = duration + phase.coast_s + phase.settle_s
        return replace(
            stage,
            law=law,  # type: ignore[arg-type]
            settle_s=phase.settle_s,
            coast_s=phase.coast_s,
            lead_s=min(phase.lead_s, total) if next_fixed is not None else 0.0,
            next_fixed=next_fixed,
        )
