"""Tasks of the environment: the paper's configuration change with O1 and O4 fixed (section 4).

A task is (initial angles φ^0n, target angles φ^0k, length limits Δl_max, Δl_min), the limits
relative to l^0 so that a task does not depend on the robot's physical scale.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from crawler_env.params import MIN_LENGTH_FRACTION
from crawler_env.physics import unit
from crawler_env.validation import check_scalar, check_vector

# The paper's task family (section 8); see ReconfigurationTask.from_paper for the caps.
PHI_STAR_RANGE_DEG: tuple[float, float] = (10.0, 170.0)
DL1M_RANGE: tuple[float, float] = (0.05, 0.9)
P_RANGE: tuple[float, float] = (0.2, 2.0)
# Longest elongation a task may ask for, relative to l^0. Stage-2 geometry never needs more than
# max|l2* − l2^0| ≈ 1.003 l^0 (at φ* = 10°), so the cap changes no region of the paper's family.
MAX_ELONGATION_REL = 2.0
MAX_SHORTENING_REL = 1.0 - MIN_LENGTH_FRACTION


@dataclass(frozen=True)
class ReconfigurationTask:
    """One configuration change with both end supports fixed.

    Attributes:
        phi_initial_rad: φ_i^0n, absolute link angles at the start.
        phi_target_rad: φ_i^0k, absolute link angles to reach, with O1 and O4 unchanged.
        dl_max_rel: Δl_i,max / l_i^0, in [0, 2].
        dl_min_rel: Δl_i,min / l_i^0, in [0, 0.9] (no link shorter than 10 % of l^0).
        phi_star_deg, dl1m, p: The paper's parameters when the task is from its family.
    """

    phi_initial_rad: tuple[float, float, float]
    phi_target_rad: tuple[float, float, float]
    dl_max_rel: tuple[float, float, float]
    dl_min_rel: tuple[float, float, float]
    phi_star_deg: float | None = None
    dl1m: float | None = None
    p: float | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "phi_initial_rad", check_vector("phi_initial_rad", self.phi_initial_rad, 3))
        set_(self, "phi_target_rad", check_vector("phi_target_rad", self.phi_target_rad, 3))
        set_(self, "dl_max_rel",
             check_vector("dl_max_rel", self.dl_max_rel, 3, 0.0, MAX_ELONGATION_REL))
        set_(self, "dl_min_rel",
             check_vector("dl_min_rel", self.dl_min_rel, 3, 0.0, MAX_SHORTENING_REL))

    @classmethod
    def from_paper(cls, phi_star_deg: float, dl1m: float, p: float) -> ReconfigurationTask:
        """The paper's experiment (section 8) for φ*, Δl_1m and p = Δl_1m / Δl_2m (eq. 47).

        φ^0n = (φ* − π, 0, 0), φ^0k = (0, 0, φ* − π), symmetric limits Δl_1m = Δl_3m = dl1m,
        Δl_2m = dl1m / p, all relative to l^0. Shortening is capped at 0.9 l^0 and elongation
        at 2 l^0 (see MAX_ELONGATION_REL); ``dl1m`` itself must lie in [0, 0.9].
        """
        phi_star_deg = check_scalar("phi_star_deg", phi_star_deg, 0.0, 180.0,
                                    lo_open=True, hi_open=True)
        dl1m = check_scalar("dl1m", dl1m, 0.0, MAX_SHORTENING_REL)
        p = check_scalar("p", p, 0.0, None, lo_open=True)
        a = math.radians(phi_star_deg) - math.pi
        dl = (dl1m, dl1m / p, dl1m)
        return cls(
            phi_initial_rad=(a, 0.0, 0.0),
            phi_target_rad=(0.0, 0.0, a),
            dl_max_rel=tuple(min(d, MAX_ELONGATION_REL) for d in dl),
            dl_min_rel=tuple(min(d, MAX_SHORTENING_REL) for d in dl),
            phi_star_deg=phi_star_deg, dl1m=dl1m, p=p,
        )

    @classmethod
    def sample(cls, rng: np.random.Generator) -> ReconfigurationTask:
        """Draw a task of the paper's family: φ*, Δl_1m and p uniform on their ranges."""
        return cls.from_paper(float(rng.uniform(*PHI_STAR_RANGE_DEG)),
                              float(rng.uniform(*DL1M_RANGE)), float(rng.uniform(*P_RANGE)))

    def check_closure(self, l0_m: np.ndarray, tol_rel: float = 1e-6) -> None:
        """Raise ``ValueError`` unless the target keeps O4 in place for ``l0_m``, eq. (6)-(7)."""
        l0 = np.asarray(l0_m, dtype=float)
        gap = (l0[:, None] * (unit(self.phi_target_rad) - unit(self.phi_initial_rad))).sum(0)
        if float(np.hypot(*gap)) > tol_rel * float(l0.sum()):
            raise ValueError(
                "phi_target_rad does not keep O4 fixed: with every link at l^0 the target chain "
                f"ends {float(np.hypot(*gap)):.3g} m from the initial O4 "
                f"(allowed {tol_rel * float(l0.sum()):.3g} m)")

    def limits_m(self, l0_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(Δl_max, Δl_min) in metres for links of nominal length ``l0_m``."""
        l0 = np.asarray(l0_m, dtype=float)
        return np.asarray(self.dl_max_rel) * l0, np.asarray(self.dl_min_rel) * l0
