"""What the supports' friction allows: the lumped chain, the minimum-time law, the speed bound.

The chain is lumped onto its four supports: support k carries the masses that translate with
it when the links telescope (m_k: its pad and the link elements fixed to it), and presses on
the floor with N_k (the model's normal forces at rest; ``crawler_env.model.lumped`` reads
both from MuJoCo, ``LumpedChain.of`` lumps half of each link onto each end). A support on
its f_max pad at rest holds any horizontal force up to f_max N_k (eq. 3); a support on its
f_min pad that slides feels f_min N_k against its motion.

**The minimum-time law of a stage.** In a stage with the supports S fixed, the free
supports that move (F) form the moving group, of first moment Y = Σ_{k∈F} m_k x_k. Its
momentum changes only by the external forces: the fixed supports' static friction and the
moving supports' drag, so (the forces inside the chain cancel)

    −(f_max N_S + f_min N_F) ≤ Ÿ ≤ f_max N_S − f_min N_F,

and a rest-to-rest change ΔY takes at least the bang-bang time (accelerate at A1, brake at
A2, switching at the share A2 / (A1 + A2) of the time)

    T_min = sqrt(2 ΔY (1/A1 + 1/A2)),   A1 = f_max N_S − f_min N_F,   A2 = f_max N_S + f_min N_F.

``min_time_stage`` applies it to each fixed support and the share of the group it holds
(``support_shares``), at a share ``friction_use`` of the capacities; the corrector moves
every link by the same law s(τ), so the whole group follows it.

**The straight-speed bound** (``straight_speed_bound``; docs/gaits.md derives it). For a
straight chain at rest at every pad switch, every stage moves the chain's first moment by
|ΔY_s| ≤ ΔY_max(S_s) (the strokes, with S_s held) in at least 2 sqrt(|ΔY_s| / A(S_s)),
where now A(S) = f_max N_S + f_min N_free is the most any friction could give (a resting
free support may push too). Over a cycle that moves every support by D, Σ_s |ΔY_s| ≥ M D,
and since 2 sqrt(ΔY / A) ≥ 2 ΔY / sqrt(ΔY_max A) for ΔY ≤ ΔY_max,

    v̄ = D / T ≤ max_S sqrt(ΔY_max(S) A(S)) / (2 M).

It is an upper bound for every straight gait that rests at its pad switches, whatever its
stages, strokes, laws and support patterns; for a gait that coasts or bends its chain the
same number is an estimate. Pure numpy.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from controllers.validation import check_scalar, check_vector


@dataclass(frozen=True)
class LumpedChain:
    """The chain's masses on its supports, and their friction.

    Attributes:
        mass_kg: (4,) m_k: the masses that move with support k.
        load_n: (4,) N_k: each support's normal force at rest.
        f_max, f_min: The pads' friction coefficients.
        l_min_m, l_max_m: (3,) the linear drives' absolute limits.
    """

    mass_kg: tuple[float, float, float, float]
    load_n: tuple[float, float, float, float]
    f_max: float
    f_min: float
    l_min_m: tuple[float, float, float]
    l_max_m: tuple[float, float, float]

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "mass_kg", check_vector("mass_kg", self.mass_kg, 4, 0.0, None, lo_open=True)
        )
        object.__setattr__(
            self, "load_n", check_vector("load_n", self.load_n, 4, 0.0, None, lo_open=True)
        )
        check_scalar("f_max", self.f_max, 0.0, None, lo_open=True)
        check_scalar("f_min", self.f_min, 0.0, self.f_max)

    @classmethod
    def of(
        cls,
        link_mass_kg: Sequence[float],
        support_mass_kg: Sequence[float],
        g_m_s2: float,
        f_max: float,
        f_min: float,
        l_min_m: Sequence[float],
        l_max_m: Sequence[float],
    ) -> LumpedChain:
        """Lump links of ``link_mass_kg`` half onto each of their two supports, each support
        pressing with its own weight (a chain with no stiffness across its supports)."""
        link = [float(m) for m in link_mass_kg]
        m = [float(s) for s in support_mass_kg]
        for i, mi in enumerate(link):
            m[i] += 0.5 * mi
            m[i + 1] += 0.5 * mi
        return cls(
            mass_kg=(m[0], m[1], m[2], m[3]),
            load_n=(m[0] * g_m_s2, m[1] * g_m_s2, m[2] * g_m_s2, m[3] * g_m_s2),
            f_max=f_max,
            f_min=f_min,
            l_min_m=(float(l_min_m[0]), float(l_min_m[1]), float(l_min_m[2])),
            l_max_m=(float(l_max_m[0]), float(l_max_m[1]), float(l_max_m[2])),
        )

    @property
    def total_mass_kg(self) -> float:
        return float(sum(self.mass_kg))

    def capacities(self, fixed: Sequence[bool], moving: Sequence[bool]) -> tuple[float, float]:
        """(A1, A2) [N]: the largest forward and braking force on the moving group with the
        supports ``fixed`` held and the supports ``moving`` sliding forward."""
        n = np.asarray(self.load_n)
        held = float(n[np.asarray(fixed, dtype=bool)].sum()) * self.f_max
        drag = float(n[np.asarray(moving, dtype=bool)].sum()) * self.f_min
        return held - drag, held + drag


def bang_bang_share(a1: float, a2: float) -> float:
    """The share of the time spent accelerating in a rest-to-rest bang-bang move."""
    return a2 / (a1 + a2)


def min_time_s(first_moment_kgm: float, a1: float, a2: float) -> float:
    """T_min = sqrt(2 ΔY (1/A1 + 1/A2)): the least time of a rest-to-rest change ΔY of the
    moving group's first moment with forces within [−A2, A1]."""
    if first_moment_kgm <= 0.0:
        return 0.0
    if a1 <= 0.0:
        return math.inf
    return math.sqrt(2.0 * first_moment_kgm * (1.0 / a1 + 1.0 / a2))


def support_shares(fixed: Sequence[bool]) -> np.ndarray:
    """(4, 4) W[j, k]: the share of free support j's force that fixed support k holds: all of
    it for the nearest fixed support when j is outside the fixed ones, half each for the two
    fixed supports of the span it is in (the links on both sides push and pull alike)."""
    f = np.asarray(fixed, dtype=bool)
    w = np.zeros((4, 4))
    for j in np.flatnonzero(~f):
        behind = [k for k in range(j) if f[k]]
        ahead = [k for k in range(j + 1, 4) if f[k]]
        if behind and ahead:
            w[j, behind[-1]] = w[j, ahead[0]] = 0.5
        elif behind:
            w[j, behind[-1]] = 1.0
        else:
            w[j, ahead[0]] = 1.0
    return w


def min_time_stage(
    chain: LumpedChain,
    fixed: Sequence[bool],
    displacement_m: Sequence[float],
    friction_use: float,
) -> tuple[float, float]:
    """(T [s], accelerating share) of the least-time bang-bang stage that moves each support
    by ``displacement_m`` (4,) with ``fixed`` held, every fixed support within
    ``friction_use`` of its friction cone.

    Every support follows the same law s(τ), so support j's force is m_j d_j s̈ plus its drag;
    fixed support k holds its shares (``support_shares``): Y_k = Σ_j W_jk m_j d_j against
    A1_k = f_max N_k − drag_k (accelerating) and A2_k = f_max N_k + drag_k (braking). With the
    accelerating share σ, T² ≥ c1/σ and T² ≥ c2/(1 − σ) where c1 = max_k 2 Y_k / A1_k and
    c2 = max_k 2 Y_k / A2_k; the least T is sqrt(c1 + c2) at σ = c1 / (c1 + c2) (for one
    fixed support: T = sqrt(2 ΔY (1/A1 + 1/A2)), ``min_time_s``).

    Raises:
        ValueError: a fixed support cannot even hold its share of the drag."""
    check_scalar("friction_use", friction_use, 0.0, 1.0, lo_open=True)
    d = np.abs(np.asarray(displacement_m, dtype=float))
    f = np.asarray(fixed, dtype=bool)
    moving = (d > 1e-9) & ~f
    w = support_shares(tuple(bool(x) for x in f))
    n = np.asarray(chain.load_n)
    y = (np.asarray(chain.mass_kg) * d * moving) @ w
    drag = (chain.f_min * n * moving) @ w
    cap = friction_use * chain.f_max * n
    c1 = c2 = 0.0
    for k in np.flatnonzero(f):
        if y[k] <= 0.0:
            continue
        a1, a2 = cap[k] - drag[k], cap[k] + drag[k]
        if a1 <= 0.0:
            raise ValueError(
                f"O{k + 1} fixed cannot hold the drag of {_names(moving)} at friction_use "
                f"{friction_use:g}: {cap[k]:.3g} N against {drag[k]:.3g} N"
            )
        c1, c2 = max(c1, 2.0 * y[k] / a1), max(c2, 2.0 * y[k] / a2)
    if c1 + c2 <= 0.0:
        return 0.0, 0.5
    return math.sqrt(c1 + c2), c1 / (c1 + c2)


def _names(mask: Sequence[bool] | np.ndarray) -> str:
    return "+".join(f"O{k + 1}" for k, m in enumerate(mask) if m) or "none"


def _support_x(lengths: np.ndarray, anchor: int) -> np.ndarray:
    """(4,) x of O1..O4 of the straight chain with ``lengths`` and O_anchor at 0."""
    x = np.concatenate(([0.0], np.cumsum(lengths)))
    return cast(np.ndarray, x - x[anchor])


def first_moment_range(chain: LumpedChain, fixed: Sequence[bool]) -> float:
    """ΔY_max(S) [kg m]: the largest forward change of the first moment Σ m_k x_k of a
    straight chain in one stage with the supports ``fixed`` held, each link anywhere within
    its stroke at the start and at the end.

    A linear programme in the six lengths (start and end) over their boxes, with the
    length between consecutive fixed supports the same at both ends of the stage; solved
    exactly by its vertices (at most one unknown per held span off its bounds)."""
    fixed_mask = np.asarray(fixed, dtype=bool)
    if not fixed_mask.any():
        raise ValueError("a stage needs at least one fixed support")
    anchor = int(np.flatnonzero(fixed_mask)[0])
    m = np.asarray(chain.mass_kg)
    lo = np.tile(np.asarray(chain.l_min_m, dtype=float), 2)
    hi = np.tile(np.asarray(chain.l_max_m, dtype=float), 2)
    idx = np.flatnonzero(fixed_mask)
    spans = [(int(a), int(b)) for a, b in itertools.pairwise(idx)]
    # objective: Y(end) - Y(start), linear in the six lengths
    grad = np.zeros(6)
    for j in range(6):
        e = np.zeros(3)
        e[j % 3] = 1.0
        grad[j] = float(m @ _support_x(e, anchor)) * (1.0 if j >= 3 else -1.0)
    # equalities: each held span's length at the start equals that at the end
    eq = np.zeros((len(spans), 6))
    for r, (a, b) in enumerate(spans):
        eq[r, a:b] = 1.0
        eq[r, 3 + a : 3 + b] = -1.0
    best = -math.inf
    for choice in itertools.product((0, 1, 2), repeat=6):  # 0: at lo, 1: at hi, 2: free
        free = [j for j, c in enumerate(choice) if c == 2]
        if len(free) > len(spans):
            continue
        x = np.where(np.array(choice) == 1, hi, lo)
        if free:
            a_free = eq[:, free]
            rhs = -(eq @ np.where(np.array(choice) == 2, 0.0, x))
            sol, *_ = np.linalg.lstsq(a_free, rhs, rcond=None)
            x[free] = sol
        if spans and np.abs(eq @ x).max() > 1e-12:
            continue
        if np.any(x < lo - 1e-12) or np.any(x > hi + 1e-12):
            continue
        best = max(best, float(grad @ x))
    return best


def straight_speed_bound(chain: LumpedChain, slip_allowance_m: float = 0.0) -> dict[str, Any]:
    """The bound of the module's docstring: v̄ ≤ max_S sqrt(ΔY_max(S) A(S)) / (2 M), over
    every pattern S of one to three fixed supports; ``slip_allowance_m``: how far a fixed
    support may slip in a stage (added to every support's reach, which loosens the bound).

    Returns the bound [m/s], the pattern that gives it, and each pattern's value."""
    n = np.asarray(chain.load_n)
    mass = chain.total_mass_kg
    rows: list[dict[str, Any]] = []
    for fixed in itertools.product((True, False), repeat=4):
        if not any(fixed) or all(fixed):
            continue
        mask = np.asarray(fixed)
        a = chain.f_max * float(n[mask].sum()) + chain.f_min * float(n[~mask].sum())
        dy = first_moment_range(chain, fixed) + mass * slip_allowance_m
        rows.append(
            {
                "fixed": list(fixed),
                "first_moment_kgm": dy,
                "force_n": a,
                "speed_m_s": math.sqrt(dy * a) / (2.0 * mass),
            }
        )
    best = max(rows, key=lambda r: r["speed_m_s"])
    return {"speed_m_s": best["speed_m_s"], "pattern": best["fixed"], "patterns": rows}
