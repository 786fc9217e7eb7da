"""The reference-input formation block (paper, sections 5-6): the three-stage length corrector.

The gait block prescribes the angles of the side links 1 and 3 (``controllers.angle_laws``);
this block turns them into reference lengths l_i* and angles φ_i* that keep the end supports
O1 and O4 fixed (eq. 4). Its parts, named as in the paper's Fig. 4-5 (the vectorised blocks are
in ``controllers.correction_blocks``; this module holds the task, the trajectory and ``plan``):

* geometry module - initial lengths, limits (eq. 18) and the fixed support O4 (eq. 6-7);
* correction block for link 2 - stage "2": side links at l^0, link 2 closes the chain
  (eq. 12-17);
* comparator - distances to the limits and the "limit reached" signal (eq. 19-20);
* correction block for link 1 - stage "1": link 2 saturated, link 1 closes the chain
  (eq. 21-24);
* correction block for link 3 - stage "3": links 1 and 2 saturated, link 3 closes the chain
  (eq. 25-30);
* message module - link 3 saturated as well: singular position, motion impossible;
* angle comparison module - target angles reached (eq. 31-32).

Reading of the algorithm. The paper runs the blocks sequentially in time and switches stage when
a comparator fires; it switches back (1 → 2, 3 → 1) when the corrected length returns to its
initial value. Each stage is a function of the law angles only, and at a switch the next stage
starts exactly where the previous one stopped (a stage-1 l1* equals l1^0 when the stage-2 l2*
equals its limit, likewise for stage 3). Hence the sequential rule equals the pointwise rule used
here: at every sample take the first stage, in the order 2, 1, 3, whose corrected length is
strictly inside its limits (comparator signal 0); if none is, the sample is stage 4. This makes
the block a vectorised function of the law parameter s(τ) and the reference continuous. The
text's back-switch condition ("l1 returns to l1^0") is necessary but not sufficient: with
φ* = 30°, p = 1, Δl_1m = 0.16 the stage-1 l1* passes l1^0 at τ ≈ 0.748 while the stage-2 l2*
still exceeds l2,max; switching there would make l2* jump. The pointwise rule switches at
τ ≈ 0.799, where l1* is back at l1^0 and l2* at its limit, without a jump.

Angles are in radians inside, degrees only at the user-facing edges (``paper_task``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from controllers.angle_laws import AngleLaw, law_angles, resolve_law
from controllers.correction_blocks import (
    STAGE_LINK1,
    STAGE_LINK2,
    STAGE_LINK3,
    STAGE_SINGULAR,
    STAGES_BY_SEVERITY,
    angle_comparison,
    angle_turns,
    comparator,
    length_limits,
    lift_angle,
    link2_correction_block,
    motion_message,
    paper_angles_rad,
    severity,
    side_link_correction_blocks,
    side_link_units,
    stage_codes,
    support_o4,
)

__all__ = [
    "STAGES_BY_SEVERITY",
    "STAGE_LINK1",
    "STAGE_LINK2",
    "STAGE_LINK3",
    "STAGE_SINGULAR",
    "CorrectorTask",
    "ReferenceTrajectory",
    "angle_comparison",
    "comparator",
    "evaluate",
    "motion_message",
    "paper_task",
    "plan",
]

DEFAULT_EPS_L = 1e-9
DEFAULT_EPS_PHI_RAD = 1e-9
_O4_CONSISTENCY_RTOL = 1e-6  # x Σ l0, as crawler_env.tasks.check_closure


# --- validation helpers ------------------------------------------------------------------------

def _vector(owner: str, name: str, value: object, size: int, *, lower: float | None = None,
            strict: bool = False) -> np.ndarray:
    """Return ``value`` as a read-only float vector of ``size``, or raise a ValueError."""
    try:
        arr = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{owner}.{name}={value!r} must be {size} numbers") from None
    if arr.size != size:
        raise ValueError(f"{owner}.{name}={value!r} must have {size} elements, got {arr.size}")
    bad = ~np.isfinite(arr)
    rule = "finite"
    if lower is not None:
        bad |= (arr <= lower) if strict else (arr < lower)
        rule = f"finite and {'>' if strict else '>='} {lower:g}"
    if bad.any():
        raise ValueError(f"{owner}.{name}={arr.tolist()} is invalid: every element must be {rule}")
    arr.setflags(write=False)
    return arr


def _scalar(owner: str, name: str, value: object, low: float, high: float,
            bounds: str = "[]") -> float:
    """Return ``value`` as a finite float in the interval ``low, high`` with ``bounds`` brackets."""
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{owner}.{name}={value!r} must be a number") from None
    above = x > low if bounds[0] == "(" else x >= low
    below = x < high if bounds[1] == ")" else x <= high
    if not (np.isfinite(x) and above and below):
        raise ValueError(f"{owner}.{name}={x!r} is out of range; allowed: "
                         f"{bounds[0]}{low:g}, {high:g}{bounds[1]}")
    return x


# --- configuration -----------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class CorrectorTask:
    """One maneuver for the reference-input formation block: both end supports fixed (eq. 4-5).

    Arrays are converted to read-only float arrays. Equality is identity (arrays inside).

    Raises:
        ValueError: naming the field, its value and the allowed range.
    """

    phi_initial_rad: np.ndarray
    """(3,) initial absolute link angles φ_i^0n [rad], counter-clockwise from +x."""
    phi_target_rad: np.ndarray
    """(3,) target angles φ_i^0k [rad]; with lengths l0 they must end at the same O4."""
    l0: np.ndarray
    """(3,) initial link lengths l_i^0 > 0 (same length unit as ``o1``)."""
    dl_max: np.ndarray
    """(3,) elongation limits Δl_i,max >= 0 of eq. (18)."""
    dl_min: np.ndarray
    """(3,) shortening limits Δl_i,min >= 0 of eq. (18). May exceed l0: l_min is then floored
    at 0 (the paper's own sweep asks for Δl_2m = Δl_1m / p > l_2^0 when p < 1)."""
    o1: np.ndarray = (0.0, 0.0)  # type: ignore[assignment]
    """(2,) position of the fixed tail support O1."""
    eps_l: float = DEFAULT_EPS_L
    """ε_Δl of eq. (20), in [0, 0.01 min(l0)]: within ε of a limit counts as having reached it."""
    eps_phi_rad: float = DEFAULT_EPS_PHI_RAD
    """ε_Δφ of eq. (32) [rad], in [0, 0.01]: target reached when every |φ_i* − φ_i^0k| <= ε."""
    _limits: tuple[np.ndarray, np.ndarray] = field(init=False, repr=False)
    _o4: complex = field(init=False, repr=False)
    _joint2_turns_rad: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        own = "CorrectorTask"
        put = object.__setattr__
        put(self, "phi_initial_rad", _vector(own, "phi_initial_rad", self.phi_initial_rad, 3))
        put(self, "phi_target_rad", _vector(own, "phi_target_rad", self.phi_target_rad, 3))
        put(self, "l0", _vector(own, "l0", self.l0, 3, lower=0.0, strict=True))
        put(self, "dl_max", _vector(own, "dl_max", self.dl_max, 3, lower=0.0))
        put(self, "dl_min", _vector(own, "dl_min", self.dl_min, 3, lower=0.0))
        put(self, "o1", _vector(own, "o1", self.o1, 2))
        put(self, "eps_l", _scalar(own, "eps_l", self.eps_l, 0.0, 1e-2 * float(self.l0.min())))
        put(self, "eps_phi_rad", _scalar(own, "eps_phi_rad", self.eps_phi_rad, 0.0, 1e-2))
        limits = length_limits(self.l0, self.dl_max, self.dl_min)
        for arr in limits:
            arr.setflags(write=False)
        put(self, "_limits", limits)
        o1 = complex(self.o1[0], self.o1[1])
        put(self, "_o4", complex(support_o4(o1, self.l0, self.phi_initial_rad)))
        gap = abs(support_o4(o1, self.l0, self.phi_target_rad) - self._o4)
        allowed = _O4_CONSISTENCY_RTOL * float(self.l0.sum())
        if gap > allowed:
            raise ValueError(
                f"{own}.phi_target_rad={self.phi_target_rad.tolist()} moves the fixed support O4 "
                f"by {gap:.3g} (eq. 4, 6-7): with lengths l0 the target must end at "
                f"O4=({self._o4.real:.9g}, {self._o4.imag:.9g}); allowed mismatch <= "
                f"{allowed:.1g}")
        # φ2* is computed, not prescribed: it is continued through the joint angle φ2 − φ1,
        # which stays in (−π, π] unless link 2 folds onto link 1. The target must keep the
        # start's 2π branch of that joint angle, else eq. (32) could never fire.
        joint_n = self.phi_initial_rad[1] - self.phi_initial_rad[0]
        joint_k = self.phi_target_rad[1] - self.phi_target_rad[0]
        turns = angle_turns(joint_n)
        put(self, "_joint2_turns_rad", 2.0 * math.pi * turns)
        if angle_turns(joint_k) != turns:
            raise ValueError(
                f"{own}.phi_target_rad={self.phi_target_rad.tolist()}: the joint angle "
                f"φ2 − φ1 = {joint_k:.6g} rad is on another 2π branch than at the start "
                f"({joint_n:.6g} rad); allowed: φ2^0k − φ1^0k within (−π, π] of "
                f"{self._joint2_turns_rad:.6g} rad (link 2 cannot turn a full turn about link 1)")

    @property
    def l_min(self) -> np.ndarray:
        """(3,) l_i,min = max(l_i^0 − Δl_i,min, 0) (eq. 18, floored at 0)."""
        return self._limits[0]

    @property
    def l_max(self) -> np.ndarray:
        """(3,) l_i,max = l_i^0 + Δl_i,max (eq. 18)."""
        return self._limits[1]

    @property
    def o4_complex(self) -> complex:
        """O4 (eq. 6-7) as x + iy."""
        return self._o4

    @property
    def o4(self) -> np.ndarray:
        """(2,) the fixed head support O4 (eq. 6-7)."""
        return np.array([self._o4.real, self._o4.imag])


def paper_task(phi_star_deg: float, dl1m: float, p: float, l0: float = 1.0) -> CorrectorTask:
    """Build the maneuver of the paper's experiment (section 8).

    O1 = (0, 0), φ^0n = (φ* − π, 0, 0), φ^0k = (0, 0, φ* − π), all l_i^0 = ``l0``, symmetric
    limits Δl_i,max = Δl_i,min with Δl_1m = Δl_3m = ``dl1m`` and Δl_2m = ``dl1m / p`` (eq. 47).

    Args:
        phi_star_deg: angle φ* between links 1 and 2 at the start [deg], in (0, 180).
        dl1m: limit Δl_1m of the side links, >= 0 (the paper sweeps [0, 1]).
        p: ratio Δl_1m / Δl_2m (eq. 47), > 0 (the paper sweeps [0.2, 2]).
        l0: initial length of every link, > 0.
    """
    own = "paper_task"
    phi_star = _scalar(own, "phi_star_deg", phi_star_deg, 0.0, 180.0, "()")
    dl1 = _scalar(own, "dl1m", dl1m, 0.0, np.inf, "[)")
    ratio = _scalar(own, "p", p, 0.0, np.inf, "()")
    length = _scalar(own, "l0", l0, 0.0, np.inf, "()")
    if not np.isfinite(dl1 / ratio):
        raise ValueError(f"{own}: dl1m/p={dl1 / ratio!r} must be finite (dl1m={dl1}, p={ratio})")
    phi_n, phi_k = paper_angles_rad(np.deg2rad(phi_star))
    dl = np.array([dl1, dl1 / ratio, dl1])
    return CorrectorTask(phi_initial_rad=phi_n, phi_target_rad=phi_k, l0=np.full(3, length),
                         dl_max=dl, dl_min=dl)


# --- the trajectory ----------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class ReferenceTrajectory:
    """The block's output: reference lengths and angles at normalised times ``tau``.

    Angles are continuous: φ1* and φ3* are continued from the gait block's law angles, φ2*
    through the joint angle φ2* − φ1* in (−π, π] (a 2π jump only where link 2 folds onto
    link 1). At stage-4 samples (singular position) the arrays hold the stage-3 solution, whose
    l3* lies beyond its limit; the chain still closes there, but the motion is impossible.
    """

    task: CorrectorTask
    tau: np.ndarray           # (N,) normalised time t/T in [0, 1]
    l: np.ndarray             # (N, 3) reference lengths l_i*
    phi: np.ndarray           # (N, 3) reference angles φ_i* [rad], continuous
    stage: np.ndarray         # (N,) int8 stage code 2, 1, 3 or 4
    dl_to_max: np.ndarray     # (N, 3) eq. (19): l_i,max − l_i*
    dl_to_min: np.ndarray     # (N, 3) eq. (19): l_i* − l_i,min
    limit_signal: np.ndarray  # (N, 3) bool, eq. (20)
    dphi: np.ndarray          # (N, 3) eq. (31): φ_i* − φ_i^0k [rad]
    angle_signal: np.ndarray  # (N,) bool, eq. (32)

    @property
    def stage_sequence(self) -> list[int]:
        """Stages in the order visited (run-length of ``stage``), e.g. [2, 1, 3, 1, 2]."""
        starts = np.flatnonzero(np.diff(self.stage)) + 1
        return [int(x) for x in self.stage[np.r_[0, starts]]]

    @property
    def feasible(self) -> bool:
        """True when no sample is a singular position."""
        return not bool(np.any(self.stage == STAGE_SINGULAR))

    @property
    def worst_region(self) -> int:
        """The most severe stage visited, in the order 2 < 1 < 3 < 4."""
        return STAGES_BY_SEVERITY[int(severity(self.stage).max())]

    @property
    def impossible_at(self) -> float | None:
        """The smallest τ at a singular position, or None when the motion is possible."""
        singular = self.stage == STAGE_SINGULAR
        return float(self.tau[singular].min()) if singular.any() else None

    @property
    def message(self) -> str:
        """The message module's report: ``"ok"`` or ``"motion impossible: ..."``."""
        return motion_message(self.impossible_at)

    def points(self) -> np.ndarray:
        """Return (N, 4, 2) positions of O1..O4 by forward kinematics (eq. 6-11) of l*, φ*."""
        steps = self.l * np.exp(1j * self.phi)
        chain = complex(self.task.o1[0], self.task.o1[1]) + np.concatenate(
            [np.zeros((len(self.tau), 1)), np.cumsum(steps, axis=1)], axis=1)
        return np.stack([chain.real, chain.imag], axis=-1)


def _check_tau(tau: np.ndarray) -> np.ndarray:
    t = np.asarray(tau, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f"tau must be a non-empty 1-D array, got shape {t.shape}")
    low, high = t.min(), t.max()             # NaN propagates into both and fails the test
    if not (low >= 0.0 and high <= 1.0):
        raise ValueError(f"tau must be finite and within [0, 1]; got min={low!r}, max={high!r}")
    return t


def evaluate(task: CorrectorTask, tau: np.ndarray,
             law: str | AngleLaw = "linear") -> ReferenceTrajectory:
    """Form the reference inputs at normalised times ``tau`` (any order, vectorised).

    Args:
        task: the maneuver and the limits.
        tau: (N,) normalised times t/T in [0, 1].
        law: the gait block's time profile s(τ) for φ1 and φ3, a name or a callable.
    """
    t = _check_tau(tau)
    s = resolve_law(law)(t)
    if np.shape(s) != t.shape:
        raise ValueError(f"law s(τ) must return one value per τ: got shape {np.shape(s)} for "
                         f"tau of shape {t.shape}")
    phi_n, phi_k, l0 = task.phi_initial_rad, task.phi_target_rad, task.l0
    phi1_law = law_angles(phi_n[0], phi_k[0], s)   # the gait block's laws for links 1, 3
    phi3_law = law_angles(phi_n[2], phi_k[2], s)
    e1, e3 = side_link_units(phi_n, phi_k, s)
    l_min, l_max = task.l_min, task.l_max
    o1, o4 = complex(task.o1[0], task.o1[1]), task.o4_complex
    g = link2_correction_block(o1, o4, l0[0], l0[2], e1, e3)
    side = side_link_correction_blocks(g, o1, o4, tuple(l_min.tolist()), tuple(l_max.tolist()),
                                       task.eps_l)
    stage2, stage1 = side.ok2, side.ok1
    phi1, link1_dir = phi1_law, e1
    if not stage2.all():                      # φ1* of eq. (24), continued from the law angle
        phi1 = np.where(stage2, phi1, lift_angle(phi1, e1, side.z1))
        link1_dir = np.where(stage2, e1, side.z1)
    phi2 = lift_angle(phi1, link1_dir, g.d2) + task._joint2_turns_rad                # eq. (17)
    l1 = np.where(stage2, l0[0], np.where(stage1, side.l1, side.l1_lim))
    l3, phi3 = np.full_like(phi1, l0[2]), phi3_law
    if side.z3 is not None:                   # stage 3 or 4 somewhere: link 3 corrected too
        link3 = ~stage2 & ~stage1
        l3 = np.where(link3, side.l3, l3)                                        # eq. (29)
        phi3 = np.where(link3, lift_angle(phi3, e3, side.z3), phi3)                   # eq. (30)
    lengths = np.array([l1, np.where(stage2, g.l2, side.l2_lim), l3]).T
    phi = np.array([phi1, phi2, phi3]).T
    to_max, to_min, signal = comparator(lengths, l_min, l_max, task.eps_l)
    dphi, reached = angle_comparison(phi, phi_k, task.eps_phi_rad)
    return ReferenceTrajectory(task=task, tau=t, l=lengths, phi=phi, stage=stage_codes(side),
                               dl_to_max=to_max, dl_to_min=to_min, limit_signal=signal,
                               dphi=dphi, angle_signal=reached)


def plan(task: CorrectorTask, n_samples: int = 1000,
         law: str | AngleLaw = "linear") -> ReferenceTrajectory:
    """Form the reference inputs on ``n_samples`` equally spaced τ in [0, 1] (n_samples >= 3)."""
    if isinstance(n_samples, bool) or not isinstance(n_samples, int | np.integer) \
            or n_samples < 3:
        raise ValueError(f"n_samples={n_samples!r} must be an integer >= 3")
    # arange/(n-1) is exact at both ends (0 and 1) and faster than linspace for small n
    return evaluate(task, np.arange(int(n_samples), dtype=float) / (int(n_samples) - 1), law)
