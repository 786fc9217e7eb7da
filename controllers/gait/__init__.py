"""The gait block (paper, sections 3-4 and 7), pure numpy.

* ``stages``: its vocabulary: support modes (eq. 2-3), the measured chain, a stage, the
  ``Gait`` protocol, the paper's one-stage gait;
* ``catalogue``: the gaits: inchworm forward and backward, steps, turns, shifts and the
  goal-seeking ``Goto``; ``GAITS`` names them;
* ``bound``, ``periodic``, ``templates``: what the supports' friction allows, a gait given by
  its phases, the parameterised gaits ``crawler optimize-gait`` searches and the shipped
  optimised gaits (importing this package registers them in ``GAITS``);
* ``planner``: the planner that replaces the paper's laws where they call a motion impossible,
  on the ``configuration_space`` grid with paths from ``cspace_path``.

The vocabulary is importable from here, as ``controllers.gait`` had it.
"""

from controllers.gait import planned_goto as _planned_goto  # noqa: F401  (goto-planned)
from controllers.gait import templates as _templates  # noqa: F401  (the shipped gaits)
from controllers.gait.stages import (
    PAPER_MODES,
    ChainState,
    ConfigurationChange,
    Gait,
    Stage,
    SupportMode,
    anchors_of,
    body_pose,
    limits_from,
    parse_modes,
)

__all__ = [
    "PAPER_MODES",
    "ChainState",
    "ConfigurationChange",
    "Gait",
    "Stage",
    "SupportMode",
    "anchors_of",
    "body_pose",
    "limits_from",
    "parse_modes",
]
