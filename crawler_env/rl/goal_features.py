"""The goal in the robot's frame for a goal-conditioned policy (``crawler train --goal-frame``).

``CrawlerGoalDict``'s goals are in the world frame, so that a relabelled transition is one
the env could have produced. The task itself is the same in every frame of the plane: a goal
1 BL ahead asks for the same gait whichever way the robot faces. A network fed world-frame
goals has to learn that rotation (a product of the heading and the offset) before it can
steer; ``RobotFrameGoalExtractor`` computes it instead, inside the policy, from the two goals
as the replay buffer holds them, so relabelling is untouched:

- the offset to the goal, rotated into the robot's frame: (Δx, Δy) [BL] along and across
  the heading ψ of ``achieved_goal``;
- the heading error: cos Δψ, sin Δψ, Δψ = g_ψ − ψ;
- the ``observation`` without its absolute link angles φ_i (``phi``), the one world-frame
  entry: the shape they describe is in θ and the link lengths.

The features are equivariant to the plane's rotations and translations, as the reward is.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

from crawler_env.envs.goal import GOAL_SIZE, OBS_SIZE, CrawlerGoalDictEnv

_PHI = CrawlerGoalDictEnv.observation_structure["phi"]
ROBOT_FEATURES = 4
"""Goal features: Δx, Δy in the robot's frame [BL], cos Δψ, sin Δψ."""


def robot_frame_goal(achieved: torch.Tensor, desired: torch.Tensor) -> torch.Tensor:
    """(Δx, Δy, cos Δψ, sin Δψ) of ``desired`` seen from ``achieved`` (goals of shape (..., 4):
    x/BL, y/BL, cos ψ, sin ψ): the offset rotated by −ψ and the heading error."""
    c, s = achieved[..., 2], achieved[..., 3]
    dx, dy = desired[..., 0] - achieved[..., 0], desired[..., 1] - achieved[..., 1]
    dc, ds = desired[..., 2], desired[..., 3]
    return torch.stack(
        (c * dx + s * dy, -s * dx + c * dy, c * dc + s * ds, c * ds - s * dc), dim=-1
    )


class RobotFrameGoalExtractor(BaseFeaturesExtractor):
    """``observation`` without φ, and the goal in the robot's frame (``robot_frame_goal``),
    for a ``Dict`` observation of the goal-conditioned convention."""

    keep: torch.Tensor  # the observation's entries kept (a buffer: it moves with the module)

    def __init__(self, observation_space: spaces.Dict, **_: Any) -> None:
        keys = set(observation_space.spaces)
        if keys != {"observation", "achieved_goal", "desired_goal"}:
            raise ValueError(
                "RobotFrameGoalExtractor needs the keys observation, achieved_goal, "
                f"desired_goal; got {sorted(keys)}"
            )
        size = int(np.prod(observation_space["observation"].shape or (0,)))
        if size != OBS_SIZE:
            raise ValueError(
                f"RobotFrameGoalExtractor takes CrawlerGoalDict's observation of {OBS_SIZE} "
                f"entries, got {size}"
            )
        for key in ("achieved_goal", "desired_goal"):
            if observation_space[key].shape != (GOAL_SIZE,):
                raise ValueError(
                    f"{key} must have shape ({GOAL_SIZE},), got {observation_space[key].shape}"
                )
        keep = [i for i in range(size) if not _PHI.start <= i < _PHI.stop]
        super().__init__(observation_space, features_dim=len(keep) + ROBOT_FEATURES)
        self.register_buffer("keep", torch.tensor(keep, dtype=torch.long), persistent=False)

    def forward(self, observations: dict[str, torch.Tensor]) -> torch.Tensor:
        obs = observations["observation"].index_select(-1, self.keep)
        goal = robot_frame_goal(observations["achieved_goal"], observations["desired_goal"])
        return torch.cat((obs, goal), dim=-1)
