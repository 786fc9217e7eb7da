"""Gait control block (section 4), for the one maneuver the paper studies.

The gait block decides the next target configuration and how it is reached: which supports are
fixed, which links move, which laws the side-link angles follow. Here it is the configuration
change with both end supports fixed, eq. (4)-(5).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.angle_laws import AngleLaw, resolve_law
from controllers.corrector import CorrectorTask

FIXED = "fixed"  # f = f_max, eq. (2)
FREE = "free"  # f = f_min


@dataclass(frozen=True)
class ConfigurationChangeGait:
    """O1 and O4 fixed, O2 and O3 free (eq. 5); links 1 and 3 turn by ``law`` (eq. 46).

    Attributes:
        law: The angle law s(τ) of the side links (a name in ``ANGLE_LAWS`` or a callable).
        support_modes: Friction mode of O1..O4 during the maneuver.
    """

    law: str | AngleLaw = "linear"
    support_modes: tuple[str, str, str, str] = (FIXED, FREE, FREE, FIXED)

    def __post_init__(self) -> None:
        resolve_law(self.law)

    def task(self, phi_initial_rad: np.ndarray, phi_target_rad: np.ndarray, l0: np.ndarray,
             dl_max: np.ndarray, dl_min: np.ndarray) -> CorrectorTask:
        """The corrector's input for this maneuver, with O1 at the origin."""
        return CorrectorTask(phi_initial_rad=np.asarray(phi_initial_rad, dtype=float),
                             phi_target_rad=np.asarray(phi_target_rad, dtype=float),
                             l0=np.asarray(l0, dtype=float), dl_max=np.asarray(dl_max, dtype=float),
                             dl_min=np.asarray(dl_min, dtype=float), o1=np.zeros(2))
