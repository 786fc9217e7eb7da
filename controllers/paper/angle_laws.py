"""The gait block's angle laws for the side links (section 5, eq. 46).

The gait control block prescribes how the side links 1 and 3 turn during a maneuver; the
reference-input formation block then corrects the link lengths so that the fixed supports O1 and
O4 stay where they are. A law here is a normalised time profile ``s(τ)`` with ``s(0) = 0``,
``s(1) = 1``, monotone in between, and the prescribed angles are

    φ_i^law(τ) = φ_i^0n + s(τ) (φ_i^0k − φ_i^0n),   i = 1, 3.

With the paper's task (section 8) this gives φ1*' = −φ3*' (eq. 46) for every law, because
φ1^0k − φ1^0n = π − φ* = −(φ3^0k − φ3^0n).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import cast

import numpy as np

AngleLaw = Callable[[np.ndarray], np.ndarray]
"""A time profile ``s(τ)``: maps normalised time τ ∈ [0, 1] to s ∈ [0, 1], s(0)=0, s(1)=1."""


def linear(tau: np.ndarray) -> np.ndarray:
    """Constant angular speed, the paper's choice: ``s(τ) = τ``."""
    return np.asarray(tau, dtype=float)


def quintic(tau: np.ndarray) -> np.ndarray:
    """Rest-to-rest profile ``s = 10τ³ − 15τ⁴ + 6τ⁵``: zero speed and acceleration at both ends."""
    t = np.asarray(tau, dtype=float)
    return cast(np.ndarray, t * t * t * (10.0 + t * (-15.0 + 6.0 * t)))


def bang_bang(tau: np.ndarray, share: float = 0.5) -> np.ndarray:
    """Rest-to-rest bang-bang profile: constant acceleration 2/share up to τ = ``share``,
    then constant braking 2/(1 − share); the time-optimal law of a move whose forward and
    braking forces are bounded (``controllers.gait.bound.min_time_stage`` picks ``share``)."""
    if not 0.0 < share < 1.0:
        raise ValueError(f"bang_bang share must be in (0, 1), got {share!r}")
    t = np.asarray(tau, dtype=float)
    return cast(
        np.ndarray,
        np.where(t <= share, t * t / share, 1.0 - (1.0 - t) ** 2 / (1.0 - share)),
    )


ANGLE_LAWS: dict[str, AngleLaw] = {"linear": linear, "quintic": quintic, "bang-bang": bang_bang}


def resolve_law(law: str | AngleLaw) -> AngleLaw:
    """Return the law named ``law`` (a key of ``ANGLE_LAWS``) or ``law`` itself if callable.

    A callable is checked at τ = 0 and τ = 1 (it must return 0 and 1 there); monotonicity in
    between is the caller's responsibility.

    Raises:
        ValueError: unknown name, or a callable that does not map 0 → 0 and 1 → 1.
    """
    if isinstance(law, str):
        try:
            return ANGLE_LAWS[law]
        except KeyError:
            raise ValueError(
                f"law={law!r} is not a known angle law; allowed: {sorted(ANGLE_LAWS)}"
            ) from None
    if not callable(law):
        raise ValueError(f"law={law!r} must be a name in {sorted(ANGLE_LAWS)} or a callable s(τ)")
    ends = np.asarray(law(np.array([0.0, 1.0])), dtype=float)
    if ends.shape != (2,) or not np.allclose(ends, [0.0, 1.0], rtol=0.0, atol=1e-12):
        raise ValueError(f"law s(τ) must give s(0)=0 and s(1)=1, got s([0, 1])={ends.tolist()}")
    return law


def law_angles(
    phi_initial_rad: np.ndarray, phi_target_rad: np.ndarray, s: np.ndarray
) -> np.ndarray:
    """Interpolate ``φ^0n + s (φ^0k − φ^0n)`` (the gait block's law), broadcasting ``s``."""
    return cast(np.ndarray, phi_initial_rad + s * (phi_target_rad - phi_initial_rad))
