"""The paper's control system in pure numpy: gait laws, reference-input block, regions.

Only the light, numpy-only modules are imported here; modules that need MuJoCo are imported
by name where they are used.
"""

from controllers import _moved
from controllers.paper.angle_laws import ANGLE_LAWS, AngleLaw, linear, quintic
from controllers.paper.corrector import (
    STAGE_LINK1,
    STAGE_LINK2,
    STAGE_LINK3,
    STAGE_SINGULAR,
    CorrectorTask,
    ReferenceTrajectory,
    evaluate,
    paper_task,
    plan,
)
from controllers.paper.regions import classify, region_boundaries

_moved.install()  # the old module paths of 0.2 (controllers/_moved.py)

__all__ = [
    "ANGLE_LAWS",
    "STAGE_LINK1",
    "STAGE_LINK2",
    "STAGE_LINK3",
    "STAGE_SINGULAR",
    "AngleLaw",
    "CorrectorTask",
    "ReferenceTrajectory",
    "classify",
    "evaluate",
    "linear",
    "paper_task",
    "plan",
    "quintic",
    "region_boundaries",
]
