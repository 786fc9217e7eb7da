"""The crawler's Gymnasium environments: the robot base (``base``) and one module per task.

| id | module | task |
|---|---|---|
| ``CrawlerReconfigure-v1`` | ``reconfigure`` | the paper's configuration change, O1 and O4 fixed |
| ``CrawlerHold-v0`` | ``hold`` | hold the start configuration with every support fixed |
| ``CrawlerLocomotion-v0`` | ``locomotion`` | crawl forward, each support's friction in the action |
| ``CrawlerGoal-v0`` | ``locomotion`` | the same, reach a goal pose (``task="goal"``) |
| ``CrawlerGoalDict-v0`` | ``goal`` | the goal task as a goal-conditioned ``Dict`` env (HER) |
| ``CrawlerGoalDictMedium-v0`` | ``goal`` | the same, 10 % of BL and 10° |
| ``CrawlerGoalDictLoose-v0`` | ``goal`` | the same, 30 % of BL and 30° |
| ``CrawlerStages-v1`` | ``control.stage_env`` | the goal task, a gait-block primitive per step |
| ``CrawlerStagesResidual-v1`` | ``control.stage_env`` | the same, correcting a scripted choice |
| ``CrawlerStagesResidualPlanned-v1`` | ``control.stage_env`` | the same, correcting the planner's |

``CrawlerReconfigure-v0`` stays registered with that version's defaults (absolute actions,
no near term, a success bonus of 10), ``CrawlerStages-v0`` and ``CrawlerStagesResidual-v0``
with theirs (every primitive's stage at the gait block's quintic). A new task is one module
here with a ``CrawlerEnv`` subclass, plus one line in ``ENVS``.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

import gymnasium as gym

if TYPE_CHECKING:
    from crawler_env.envs.base import CrawlerEnv

ENVS: dict[str, tuple[str, int]] = {
    # id: (entry point, max_episode_steps with the default arguments)
    "CrawlerReconfigure-v1": ("crawler_env.envs.reconfigure:CrawlerReconfigureEnv", 500),
    "CrawlerHold-v0": ("crawler_env.envs.hold:CrawlerHoldEnv", 250),
    "CrawlerLocomotion-v0": ("crawler_env.envs.locomotion:CrawlerLocomotionEnv", 1000),
    "CrawlerGoal-v0": ("crawler_env.envs.locomotion:CrawlerLocomotionEnv", 3000),
    "CrawlerGoalDict-v0": ("crawler_env.envs.goal:CrawlerGoalDictEnv", 3000),
    "CrawlerGoalDictMedium-v0": ("crawler_env.envs.goal:CrawlerGoalDictEnv", 3000),
    "CrawlerGoalDictLoose-v0": ("crawler_env.envs.goal:CrawlerGoalDictEnv", 3000),
    "CrawlerStages-v1": ("crawler_env.control.stage_env:CrawlerStagesEnv", 80),
    "CrawlerStagesResidual-v1": ("crawler_env.control.stage_env:CrawlerStagesEnv", 80),
    "CrawlerStagesResidualPlanned-v1": ("crawler_env.control.stage_env:CrawlerStagesEnv", 80),
}
SPEC_KWARGS: dict[str, dict[str, Any]] = {
    # id: the arguments it is registered with (a task of a shared module)
    "CrawlerGoal-v0": {"task": "goal", "episode_time_s": 60.0},
    "CrawlerGoalDict-v0": {"tolerance": "tight", "episode_time_s": 60.0},
    "CrawlerGoalDictMedium-v0": {"tolerance": "medium", "episode_time_s": 60.0},
    "CrawlerGoalDictLoose-v0": {"tolerance": "loose", "episode_time_s": 60.0},
    "CrawlerStagesResidual-v1": {"residual": True},
    "CrawlerStagesResidualPlanned-v1": {"residual": True, "residual_base": "planned"},
}
LEGACY: dict[str, tuple[str, dict[str, Any]]] = {
    # id: (the id it is a version of, the defaults it keeps)
    "CrawlerReconfigure-v0": (
        "CrawlerReconfigure-v1",
        {"action_mode": "absolute", "w_near": 0.0, "near_scale": 0.1, "w_success": 10.0},
    ),
    "CrawlerStages-v0": ("CrawlerStages-v1", {"stage_law": "quintic"}),
    "CrawlerStagesResidual-v0": (
        "CrawlerStagesResidual-v1",
        {"stage_law": "quintic", "residual": True},
    ),
}


def register_envs() -> None:
    """Register every id of ``ENVS`` and ``LEGACY`` with Gymnasium (once)."""
    for env_id, (entry_point, steps) in ENVS.items():
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point=entry_point,
                max_episode_steps=steps,
                kwargs=SPEC_KWARGS.get(env_id, {}),
            )
    for env_id, (current, defaults) in LEGACY.items():
        if env_id not in gym.registry:
            entry_point, steps = ENVS[current]
            gym.register(
                id=env_id, entry_point=entry_point, max_episode_steps=steps, kwargs=defaults
            )


def env_class(env_id: str) -> type[CrawlerEnv]:
    """The class behind one of our ids."""
    env_id = LEGACY.get(env_id, (env_id,))[0]
    if env_id not in ENVS:
        raise ValueError(f"unknown environment {env_id!r}; allowed: {sorted(ENVS)}")
    module, name = ENVS[env_id][0].split(":")
    return getattr(importlib.import_module(module), name)


def make(env_id: str, **kwargs: Any) -> gym.Env:
    """``gymnasium.make`` with the ``TimeLimit`` that the task's time arguments imply.

    ``gymnasium.make(id, maneuver_time_s=4)`` keeps the registered 500 steps; this gives 300.
    An explicit ``max_episode_steps`` wins.
    """
    if "max_episode_steps" not in kwargs:
        spec_kwargs = gym.spec(env_id).kwargs
        kwargs["max_episode_steps"] = env_class(env_id).time_limit_steps(
            **{**spec_kwargs, **kwargs}
        )
    return gym.make(env_id, **kwargs)
