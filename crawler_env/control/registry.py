"""Controllers by name: what ``crawler evaluate``, ``compare``, ``record`` and ``demo`` offer.

A controller is anything with an SB3-style ``predict`` (``Controller``). Each entry of
``CONTROLLERS`` names a function ``spec(**options) -> ControllerSpec`` in its own module and
the options it takes (``model``, ``law``); the module is imported only when the controller is
used (the RL policy needs torch). A new controller is one module with such a function plus one
line here.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    import gymnasium as gym


class Controller(Protocol):
    """Anything with an SB3-style ``predict(obs, deterministic=True) -> (action, state)``."""

    def predict(
        self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[Any, Any]: ...


@dataclass(frozen=True)
class ControllerSpec:
    """How to run one controller.

    The env ids a controller runs on are its registry entry's (``Entry.envs``), not the spec's.

    Attributes:
        make: Build the controller for an env (made with ``env_kwargs``).
        env_kwargs: Arguments the env must be made with (e.g. the action mode, or a longer
            maneuver time). Every command merges them by one rule, ``env_arguments``.
    """

    make: Callable[[Any], Controller]
    env_kwargs: dict[str, Any] = field(default_factory=dict)


RECONFIGURE = "CrawlerReconfigure-v1"
LOCOMOTION = ("CrawlerLocomotion-v0", "CrawlerGoal-v0")
GOAL_DICT = ("CrawlerGoalDictLoose-v0", "CrawlerGoalDictMedium-v0", "CrawlerGoalDict-v0")
STAGES = "CrawlerStages-v1"
STAGES_RESIDUAL = "CrawlerStagesResidual-v1"
STAGES_RESIDUAL_PLANNED = "CrawlerStagesResidualPlanned-v1"
STAGE_ENVS = (STAGES, STAGES_RESIDUAL, STAGES_RESIDUAL_PLANNED)
"""The stage envs: a primitive per step; correcting goto's rules; correcting the planner."""


@dataclass(frozen=True)
class Entry:
    """One line of the registry: where its ``spec`` function is and what it is."""

    target: str  # "module:function"
    description: str
    options: tuple[str, ...] = ()  # keyword options of the spec function ("model", "law")
    envs: tuple[str, ...] = (RECONFIGURE,)  # the env ids it runs on
    episode_s: float = 0.5  # wall time of one held-out episode (the CLI's estimates)
    memory_bytes: float = 0.5e9  # resident memory of an evaluation with this controller
    policy_env: str | None = None  # the env its shipped policy was trained on (None: each
    # env it runs on has its own)

    @property
    def takes_model(self) -> bool:
        """True when the controller runs a trained model (``--model``)."""
        return "model" in self.options


CONTROLLERS: dict[str, Entry] = {
    # episode_s and memory_bytes measured on 30 held-out tasks on a 2-core VM
    "analytic": Entry(
        "crawler_env.control.analytic:spec",
        "the paper's three-level control system with the paper's angle laws",
        options=("law",),
        episode_s=0.1,
        memory_bytes=0.1e9,
    ),
    "analytic+observer": Entry(
        "crawler_env.control.analytic:observer_spec",
        "the same with the link control block's disturbance observer estimating f_ext of "
        "eq. (41) from the measured motion",
        options=("law", "observer_time_s"),
        episode_s=0.12,
        memory_bytes=0.1e9,
    ),
    "planner": Entry(
        "crawler_env.control.analytic:planner_spec",
        "the same control system with the gait block's planner choosing the laws "
        "(and lengths) where the paper's laws call the motion impossible",
        episode_s=0.12,
        memory_bytes=0.15e9,
    ),
    "rl": Entry(
        "crawler_env.control.rl_policy:spec",
        "the trained RL policy (PPO or SAC)",
        options=("model", "env"),
        episode_s=0.45,
        memory_bytes=0.4e9,
        envs=(RECONFIGURE, *LOCOMOTION),
    ),
    "gait": Entry(
        "crawler_env.control.gait_controller:spec",
        "the gait block on the locomotion envs: inchworm forward, goto to a goal",
        options=("gait", "stage_time_s", "settle_s"),
        episode_s=0.6,
        memory_bytes=0.1e9,
        envs=LOCOMOTION,
    ),
    "goto-planned": Entry(
        "crawler_env.control.gait_controller:planned_goto_spec",
        "the gait block's goal seeking with the least-time planner: at every primitive's end "
        "the first primitive of an A* plan over crawls, turns and shifts, run by the gait "
        "block (the gait goto-planned)",
        options=("stage_time_s", "settle_s"),
        episode_s=1.0,
        memory_bytes=0.1e9,
        envs=("CrawlerGoal-v0",),
    ),
    "c": Entry(
        "crawler_env.control.embedded:spec",
        "the C library of the control system (controllers/c) in the loop through ctypes: the "
        "analytic controller's plan and link control on the robot's own computer, double",
        options=("law",),
        episode_s=0.1,
        memory_bytes=0.1e9,
    ),
    "c-float": Entry(
        "crawler_env.control.embedded:float_spec",
        "the same C library built in single precision, as on the Cortex-M4F",
        options=("law",),
        episode_s=0.1,
        memory_bytes=0.1e9,
    ),
    "c-gait": Entry(
        "crawler_env.control.embedded_gait:spec",
        "the C library's gait block (controllers/c) in the loop through ctypes: the stage "
        "sequencer of the cyclic gaits and goto's decisions, each stage planned and tracked "
        "on the robot's own computer, double",
        options=("gait", "stage_time_s", "settle_s"),
        episode_s=0.5,
        memory_bytes=0.1e9,
        envs=LOCOMOTION,
    ),
    "c-gait-float": Entry(
        "crawler_env.control.embedded_gait:float_spec",
        "the same C gait block built in single precision, as on the Cortex-M4F",
        options=("gait", "stage_time_s", "settle_s"),
        episode_s=0.5,
        memory_bytes=0.1e9,
        envs=LOCOMOTION,
    ),
    "sac-her": Entry(
        "crawler_env.control.rl_policy:spec",
        "SAC with hindsight experience replay on the goal-conditioned Dict envs, the policy "
        "shipped for each level of the tolerance ladder",
        options=("model", "env"),
        episode_s=3.0,
        memory_bytes=0.4e9,
        envs=GOAL_DICT,
    ),
    "stages": Entry(
        "crawler_env.control.stage_env:spec",
        "the learner over the gait block's stages: a SAC policy choosing each primitive "
        "(crawl, step, approach) that the gait block runs, by correcting the lattice "
        "planner's choice (the shipped one; CrawlerStagesResidualPlanned-v1)",
        options=("model", "env"),
        episode_s=8.0,
        memory_bytes=0.4e9,
        envs=("CrawlerGoal-v0", *STAGE_ENVS),
        policy_env=STAGES,
    ),
    "stages-scripted": Entry(
        "crawler_env.control.stage_env:scripted_spec",
        "goto's rules with backward crawling as a chooser of the same primitives (the stage "
        "learner's demonstrator)",
        options=("env",),
        episode_s=1.0,
        memory_bytes=0.15e9,
        envs=("CrawlerGoal-v0", STAGES),
    ),
    "stages-planned": Entry(
        "crawler_env.control.stage_env:planned_spec",
        "least-time goal seeking: at every decision the first primitive of an A* plan over "
        "the primitives on a pose lattice, each costing the time the gait block plans for it",
        options=("env",),
        episode_s=8.0,
        memory_bytes=0.15e9,
        envs=("CrawlerGoal-v0", STAGES),
    ),
    "rl-dr": Entry(
        "crawler_env.control.rl_policy:randomized_spec",
        "the shipped RL policy fine-tuned with domain randomisation (crawler train "
        "--randomize moderate)",
        episode_s=0.45,
        memory_bytes=0.4e9,
    ),
}


def controller_names(env: str | None = RECONFIGURE) -> list[str]:
    """The registered names that run on ``env`` (None: all), in registry order (for
    ``--controller`` choices)."""
    return [n for n, e in CONTROLLERS.items() if env is None or env in e.envs]


def takes_model(name: str) -> bool:
    """True when controller ``name`` runs a trained model (``--model``)."""
    return CONTROLLERS[name].takes_model


def load_controller(name: str, model: str | Path | None = None, **options: Any) -> ControllerSpec:
    """The ``ControllerSpec`` of controller ``name``.

    Args:
        name: A key of ``CONTROLLERS``.
        model: A trained policy's path, for controllers that take one.
        options: Other options; those the controller does not take are ignored (so that one
            command line can serve every controller), a ``model`` it does not take is an error.

    Raises:
        ValueError: unknown name, a model for a controller that takes none, or a controller
            whose optional dependencies are missing.
    """
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; allowed: {controller_names(None)}")
    entry = CONTROLLERS[name]
    if model is not None and not entry.takes_model:
        takes = [n for n, e in CONTROLLERS.items() if e.takes_model]
        raise ValueError(f"--model applies to {takes} only, not to {name!r}")
    kwargs = {k: v for k, v in options.items() if k in entry.options}
    if entry.takes_model:
        kwargs["model"] = model
    module, function = entry.target.split(":")
    try:
        spec = getattr(importlib.import_module(module), function)
    except ImportError as exc:  # an optional extra (stable-baselines3, torch) is missing
        raise ValueError(f"the {name} controller is not available: {exc}") from None
    return spec(**kwargs)


def env_arguments(
    name: str,
    spec: ControllerSpec,
    defaults: Mapping[str, Any] | None = None,
    fixed: Mapping[str, tuple[Any, str]] | None = None,
) -> dict[str, Any]:
    """The arguments an env for controller ``name`` is made with, by the one rule every
    command follows: the command's ``defaults``, the spec's ``env_kwargs`` merged over them,
    then the command's ``fixed`` arguments, which the spec may not change.

    Args:
        name: The controller's registry name (for the error).
        spec: Its ``ControllerSpec``.
        defaults: What the command uses unless the controller says otherwise (a flag left at
            its default, the command's usual action mode).
        fixed: ``{argument: (value, who asked)}``: what the user set (``"--time 8"``) or the
            command needs (``"crawler record"``).

    Raises:
        ValueError: the spec sets a fixed argument to another value (one line naming both).
    """
    merged = {**(defaults or {}), **spec.env_kwargs}
    for key, (value, asked_by) in (fixed or {}).items():
        if key in spec.env_kwargs and not _same(spec.env_kwargs[key], value):
            raise ValueError(
                f"the {name} controller makes its env with {key}={spec.env_kwargs[key]!r}, "
                f"but {asked_by} asks for {key}={value!r}"
            )
        merged[key] = value
    return merged


def make_env(
    name: str,
    spec: ControllerSpec,
    env_id: str = RECONFIGURE,
    defaults: Mapping[str, Any] | None = None,
    fixed: Mapping[str, tuple[Any, str]] | None = None,
) -> gym.Env:
    """``gymnasium.make(env_id, ...)`` with ``env_arguments(name, spec, defaults, fixed)``,
    after checking that controller ``name`` runs on ``env_id``."""
    from crawler_env import make

    runs_on = CONTROLLERS[name].envs if name in CONTROLLERS else (env_id,)
    if env_id not in runs_on:
        raise ValueError(f"the {name} controller runs on {list(runs_on)}, not on {env_id}")
    return make(env_id, **env_arguments(name, spec, defaults, fixed))


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):  # a JSON config's lists
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    try:
        return bool(a == b)
    except (TypeError, ValueError):  # arrays and the like compare element-wise
        return a is b
