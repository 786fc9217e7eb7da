"""The paper's control system below the gait block (sections 4-8), pure numpy.

* ``corrector``: the reference-input block, the three-stage length corrector 2 -> 1 -> 3 with
  the singular-position check and the message module (section 6, eq. 12-37);
* ``correction_blocks``: the blocks each stage is built from (eq. 12-30);
* ``angle_laws``: the paper's angle laws φ_i(τ) (eq. 43-46);
* ``regions``: the regions of the task family and their boundaries (Figs. 9-10);
* ``link_control``: the link control block's law, PD with feed-forward (eq. 41);
* ``measurement``: a measured start made consistent with its target (eq. 6-7);
* ``experiment``: the numerical experiment's task family and its limits (section 8, eq. 47).

The experiment's names are importable from here, as ``controllers.paper`` had them.
"""

from controllers.paper.experiment import (
    DL1M_RANGE,
    FIG9_P,
    MAX_ELONGATION_REL,
    MAX_SHORTENING_REL,
    MIN_LENGTH_FRACTION,
    P_RANGE,
    PHI_STAR_RANGE_DEG,
    capped_limits,
    paper_angles_rad,
    paper_limits,
)

__all__ = [
    "DL1M_RANGE",
    "FIG9_P",
    "MAX_ELONGATION_REL",
    "MAX_SHORTENING_REL",
    "MIN_LENGTH_FRACTION",
    "PHI_STAR_RANGE_DEG",
    "P_RANGE",
    "capped_limits",
    "paper_angles_rad",
    "paper_limits",
]
