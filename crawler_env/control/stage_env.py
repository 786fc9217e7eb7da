"""A learner over the gait block's stages: one decision is one primitive run in physics.

``CrawlerStagesEnv`` (``CrawlerStages-v1``) is the goal task at a higher level: its action
chooses the next primitive of the gait library and its parameters
(``controllers.gait.primitives``: crawl forward or backward by a distance, step by (Δx, Δy,
Δψ), or goto's fine approach), and its step runs that primitive's two stages on
``CrawlerGoal`` in closed-loop MuJoCo through the gait controller (reference-input block,
link control block, friction commands). The learner decides the sequence; the gait block
executes it (options, in the hierarchical-RL sense).

``StagePolicy`` is the same loop as a controller of ``CrawlerGoal-v0``: a trained policy of
this env chooses each primitive from the locomotion observation, so that the learned
sequence runs through every command that takes ``--controller``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from controllers.gait.catalogue import SETTLE_S, STAGE_TIME_S, GaitSettings
from controllers.gait.lattice import LatticeSettings, PrimitiveCosts, plan
from controllers.gait.primitives import (
    ACTION_SIZE,
    DEFAULT_STAGE_LAW,
    PRIMITIVES,
    STAGE_LAWS,
    Primitive,
    PrimitiveGait,
    PrimitiveScales,
    PrimitiveTiming,
    decode,
    encode,
)
from controllers.gait.stages import body_pose
from controllers.validation import check_choice, check_scalar
from crawler_env.control.gait_controller import GaitController, measured_chain
from crawler_env.control.registry import STAGE_ENVS, STAGES, ControllerSpec
from crawler_env.envs.goal import TOLERANCES
from crawler_env.envs.locomotion import CrawlerLocomotionEnv
from crawler_env.model.lumped import lumped_chain

HEADING_BL_PER_RAD = 0.3
"""Weight of the heading error in the progress term: 1 rad of heading counts as 0.3 BL."""
OBS_SIZE = 11
MAX_DECISIONS = 80
"""Decisions of one episode (the ``TimeLimit``): 80 primitives of at least 3 s outlast 60 s."""
OBSERVATION_STRUCTURE = {
    "goal": slice(0, 4),  # the goal in the robot's frame: Δx/BL, Δy/BL, cos Δψ, sin Δψ
    "l_rel": slice(4, 7),  # (l_i − l_i^0) / l_i^0
    "phi_rel": slice(7, 10),  # φ_i − ψ: each link's angle from the body's heading [rad]
    "time": slice(10, 11),  # t / episode_time_s
}


@dataclass(frozen=True)
class StageRewards:
    """The stage env's reward weights (each in [0, 1e6]; ``w_residual`` counts in the
    residual env only) and ``slip_free_rel``, the slip [l^0] a primitive may have before
    ``w_slip`` charges it (in [0, 0.1]; 0 charges every slip)."""

    w_progress: float = 10.0
    w_time: float = 0.1
    w_slip: float = 100.0
    w_refused: float = 1.0
    w_success: float = 10.0
    w_residual: float = 1.0
    slip_free_rel: float = 0.0

    def __post_init__(self) -> None:
        for name in ("w_progress", "w_time", "w_slip", "w_refused", "w_success", "w_residual"):
            check_scalar(name, getattr(self, name), 0.0, 1e6)
        check_scalar("slip_free_rel", self.slip_free_rel, 0.0, 0.1)


STAGE_REWARD_FIELDS = tuple(StageRewards.__dataclass_fields__)
"""The ``StageRewards`` fields the stage env takes as keyword arguments."""


def decision_observation(
    obs: np.ndarray, structure: dict[str, slice], l0: np.ndarray
) -> np.ndarray:
    """The stage env's observation (``OBSERVATION_STRUCTURE``) from a locomotion one."""
    chain = measured_chain(obs, structure, l0)
    _, _, heading = body_pose(chain.points())
    phi_rel = (chain.phi_rad - heading + math.pi) % (2.0 * math.pi) - math.pi
    return np.concatenate(
        (
            obs[structure["goal"]],
            obs[structure["l_rel"]],
            phi_rel,
            obs[structure["time"]],
        )
    ).astype(np.float64)


class PrimitiveRunner:
    """Runs one primitive at a time on a ``CrawlerGoal`` env through one gait controller,
    restarted with each primitive's gait (its link control block and model kept).

    Args:
        env: The locomotion env (``action_mode="absolute"``, task "goal").
        scales: What the action's parameters mean.
        stage_time_s, settle_s: The gait block's stage time and settle.
        timing: How the primitives' stages are timed (None: ``STAGE_LAWS[DEFAULT_STAGE_LAW]``).
    """

    def __init__(
        self,
        env: gym.Env,
        scales: PrimitiveScales | None = None,
        stage_time_s: float = STAGE_TIME_S,
        settle_s: float = SETTLE_S,
        timing: PrimitiveTiming | None = None,
    ) -> None:
        u = cast("CrawlerLocomotionEnv", env.unwrapped)
        p = u.params
        self.env = env
        self.scales = scales or PrimitiveScales()
        self.body_length_m = float(sum(p.l0_m))
        self.l0 = np.asarray(p.l0_m, dtype=float)
        self.structure = u.observation_structure
        self.settings = GaitSettings(
            l_min_m=p.l_min_m,
            l_max_m=p.l_max_m,
            stage_time_s=stage_time_s,
            settle_s=settle_s,
            body_length_m=self.body_length_m,
            switch_engage_s=p.switch_engage_s,
            switch_release_s=p.switch_release_s,
            chain=lumped_chain(p),
        )
        self.timing = timing if timing is not None else STAGE_LAWS[DEFAULT_STAGE_LAW]
        self.controller: GaitController | None = None
        self.primitive: Primitive | None = None

    def observation(self, obs: np.ndarray) -> np.ndarray:
        """The decision's observation from the locomotion one."""
        return decision_observation(obs, self.structure, self.l0)

    def start(self, action: np.ndarray) -> Primitive:
        """Begin the primitive that ``action`` chooses (``primitives.decode``)."""
        primitive = decode(action, self.body_length_m, self.scales)
        gait = PrimitiveGait(self.settings, primitive, name=primitive.kind, timing=self.timing)
        if self.controller is None:
            self.controller = GaitController.for_env(self.env, lambda goal: gait)
        else:
            self.controller.restart(lambda goal: gait)
        self.primitive = primitive
        return primitive

    def end(self) -> None:
        """Forget the primitive (an episode's start): ``predict`` answers None until the
        next ``start``."""
        self.primitive = None

    def predict(self, obs: np.ndarray) -> np.ndarray | None:
        """The env action for ``obs`` (drive setpoints and friction commands), or None once
        the primitive is over (its last stage settled, or refused by the message module)."""
        if self.controller is None or self.primitive is None:
            return None
        action, _ = self.controller.predict(obs)
        if self.controller.done:
            return None
        return action

    @property
    def refused(self) -> bool:
        """True when the message module refused the primitive's first stage."""
        c = self.controller
        return c is not None and c.done and not any(not s.impossible for s in c.stages)


class CrawlerStagesEnv(gym.Env):
    r"""Reach a goal pose by choosing the gait block's primitives, one per step.

    Registered as ``CrawlerStages-v1`` (the tightest level of the goal ladder, 3 % of BL and
    3°, 60 s of simulated time, at most 80 decisions).

    ## Action space
    ``Box(-1, 1, (6,), float32)``: the scores of ``crawl``, ``step``, ``approach`` (the
    highest picks the primitive), then p0, p1, p2, scaled by ``PrimitiveScales``: crawl p0 ·
    0.4 BL (signed); step (p0, p1) · 0.2 BL and p2 · 45°; approach takes none.

    ## Observation space
    ``Box(-inf, inf, (11,), float64)``, ``observation_structure``:

    | idx | name | observation | unit |
    |---|---|---|---|
    | 0-3 | goal | the goal in the robot's frame: Δx/BL, Δy/BL, cos Δψ, sin Δψ | – |
    | 4-6 | l_rel | (l_i − l_i^0) / l_i^0 | – |
    | 7-9 | phi_rel | φ_i − ψ, each link from the body's heading | rad |
    | 10 | time | t / episode_time_s | – |

    ## Rewards
    ``w_progress · (D_before − D_after) − w_time · Δt − w_slip · max(0, s − slip_free_rel) −
    w_refused · refused + w_success · success − w_residual · mean(a²)``, where D = distance
    [BL] + 0.3 · |heading error| [rad], Δt the primitive's simulated seconds, s the largest
    slip of a fixed support over the primitive [l^0] (``slip_free_rel`` 0 by default: every
    slip costs), refused 1 when the message module refused its first stage
    (nothing moved), and the last term only in the residual env (``residual=True``): the
    correction's size, so that the policy departs from its base chooser's choice where that pays.

    ## Episode end
    Terminates on success (the inner ``CrawlerGoal``'s: within the tolerance at any control
    step, the primitive cut there) or an unstable simulation; truncates at
    ``episode_time_s`` of simulated time (the primitive cut there) and after 80 decisions
    (the ``TimeLimit``).

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | tolerance | "tight" | a level of ``crawler_env.envs.goal.TOLERANCES`` |
    | episode_time_s | 60 | simulated seconds of one episode |
    | stage_time_s, settle_s | 1.3, 0.2 | the gait block's stage time and settle |
    | stage_law | "min-time" | ``STAGE_LAWS``: the crawl at its minimum time, or "quintic" |
    | rewards | ``StageRewards()`` | the weights above; or w_progress=..., slip_free_rel=... |
    | scales | ``PrimitiveScales()`` | what the action's ±1 mean |
    | residual | False | the action corrects a chooser's choice (``residual_action``) |
    | residual_base | "scripted" | that chooser: ``RESIDUAL_BASES`` (goto's rules or the planner) |
    | residual_reach | 1 | × ``RESIDUAL_SCALE``, in (0, 1]; below 0.5 only the parameters change |
    | render_mode, robot_params, goal, ... | | ``CrawlerLocomotionEnv``'s |

    ## Info
    ``primitive`` (its kind), ``stages`` (their names), ``sim_time_s``, ``elapsed_s``,
    ``max_slip_fixed_rel`` (of l^0), ``refused``, ``is_success``, ``distance_to_goal_bl``,
    ``heading_error_deg``, ``decisions``.

    ## Version history
    - v1: the crawl's stages at their minimum time (``stage_law="min-time"``): a crawl of
      0.4 BL in 1.9 s instead of 3.0 s.
    - v0: initial release (every stage at the quintic: ``stage_law="quintic"``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}  # noqa: RUF012
    observation_structure = OBSERVATION_STRUCTURE
    EPISODE_SECONDS_ARGS = ()

    def __init__(
        self,
        tolerance: str = "tight",
        episode_time_s: float = 60.0,
        stage_time_s: float = STAGE_TIME_S,
        settle_s: float = SETTLE_S,
        rewards: StageRewards | None = None,
        scales: PrimitiveScales | None = None,
        action_mode: str = "absolute",
        residual: bool = False,
        stage_law: str = DEFAULT_STAGE_LAW,
        residual_base: str = "scripted",
        residual_reach: float = 1.0,
        **kwargs: Any,
    ) -> None:
        check_choice("tolerance", tolerance, list(TOLERANCES))
        check_choice("stage_law", stage_law, list(STAGE_LAWS))
        check_choice("residual_base", residual_base, list(RESIDUAL_BASES))
        self.stage_law = stage_law
        self.residual = bool(residual)
        self.residual_base = residual_base
        self.residual_reach = check_scalar("residual_reach", residual_reach, 0.0, 1.0, lo_open=True)
        check_choice("action_mode", action_mode, ["absolute"])  # the gait block's, always
        weights = {k: kwargs.pop(k) for k in list(kwargs) if k in STAGE_REWARD_FIELDS}
        self.rewards = rewards if rewards is not None else StageRewards(**weights)
        self.scales = scales or PrimitiveScales()
        tol_bl, tol_deg = TOLERANCES[tolerance]
        self.tolerance = tolerance
        self.inner = CrawlerLocomotionEnv(
            task="goal",
            action_mode="absolute",
            episode_time_s=episode_time_s,
            goal_tol_bl=tol_bl,
            goal_tol_heading_deg=tol_deg,
            **kwargs,
        )
        self.render_mode = self.inner.render_mode
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.inner.dt)}
        self.episode_time_s = float(episode_time_s)
        self.runner = PrimitiveRunner(
            self.inner, self.scales, stage_time_s, settle_s, STAGE_LAWS[stage_law]
        )
        self.base = base_chooser(residual_base, self.runner)
        self.params = self.inner.params
        self.l0_m = self.inner.l0_m
        self.body_length_m = self.runner.body_length_m
        self._modes_slice = self.inner.observation_structure["support_modes"]
        self._mode_changes = np.zeros(4)
        self.action_space = spaces.Box(-1.0, 1.0, (ACTION_SIZE,), np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (OBS_SIZE,), np.float64)
        self._obs: np.ndarray | None = None
        self._info: dict[str, Any] = {}
        self._decisions = 0

    @staticmethod
    def demonstrator(**env_kwargs: Any) -> ScriptedChooser:
        """The scripted chooser whose episodes ``crawler train --demonstrations`` stores in
        SAC's replay buffer before training."""
        scales = env_kwargs.get("scales")
        return ScriptedChooser(scales if isinstance(scales, PrimitiveScales) else None)

    @property
    def reset_options(self) -> frozenset[str]:
        """The reset options it takes: ``CrawlerGoal``'s (``goal``, ``perturbation``)."""
        return frozenset(self.inner.reset_options)

    @classmethod
    def time_limit_steps(cls, **kwargs: Any) -> int:
        """The ``TimeLimit``: ``MAX_DECISIONS`` decisions."""
        return MAX_DECISIONS

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._obs, self._info = self.inner.reset(seed=seed, options=options)
        self._goal = self._info["goal"]
        self._decisions = 0
        self._mode_changes = np.zeros(4)
        self.runner.controller = None
        return self.runner.observation(self._obs), self._stage_info(self._info)

    def step(self, action: np.ndarray):
        if self._obs is None:
            raise RuntimeError("call reset before step")
        before = self._distance(self._info)
        t0 = float(self._info["time_s"])
        action = np.asarray(action)
        correction = 0.0
        if self.residual:
            decode(action, self.body_length_m, self.scales)  # its bounds
            correction = float(np.mean(np.square(action)))
            action = residual_action(
                self.base, self.runner.observation(self._obs), action, self.residual_reach
            )
        primitive = self.runner.start(action)
        self._decisions += 1
        terminated = truncated = False
        slip = 0.0
        while True:
            act = self.runner.predict(self._obs)
            if act is None:
                break
            modes = self._obs[self._modes_slice]
            self._obs, _, term, trunc, self._info = self.inner.step(act)
            self._mode_changes += np.abs(self._obs[self._modes_slice] - modes)
            slip = max(slip, float(self._info["max_slip_fixed_m"]))
            if term or trunc or self._info["time_s"] >= self.episode_time_s - 1e-9:
                terminated = bool(term)
                truncated = not term
                break
        controller = self.runner.controller
        assert controller is not None  # start made it
        refused = self.runner.refused
        success = bool(self._info["is_success"])
        elapsed = float(self._info["time_s"]) - t0
        slip_rel = slip / float(self.runner.l0.mean())
        r = self.rewards
        reward = (
            r.w_progress * (before - self._distance(self._info))
            - r.w_time * elapsed
            - r.w_slip * max(0.0, slip_rel - r.slip_free_rel)
            - r.w_refused * float(refused)
            + r.w_success * float(success)
            - r.w_residual * correction
        )
        info = self._stage_info(self._info)
        info.update(
            primitive=primitive.kind,
            stages=[s.name for s in controller.stages if not s.impossible],
            elapsed_s=elapsed,
            max_slip_fixed_rel=slip_rel,
            refused=refused,
        )
        return self.runner.observation(self._obs), float(reward), terminated, truncated, info

    def _distance(self, info: dict[str, Any]) -> float:
        return float(info["distance_to_goal_bl"]) + HEADING_BL_PER_RAD * math.radians(
            float(info["heading_error_deg"])
        )

    def _stage_info(self, info: dict[str, Any]) -> dict[str, Any]:
        return {
            "is_success": bool(info["is_success"]),
            "sim_unstable": bool(info["sim_unstable"]),
            "sim_time_s": float(info["time_s"]),
            "distance_to_goal_bl": float(info["distance_to_goal_bl"]),
            "heading_error_deg": float(info["heading_error_deg"]),
            "x_m": float(info["x_m"]),
            "y_m": float(info["y_m"]),
            "heading_deg": float(info["heading_deg"]),
            "goal": self._goal,
            "decisions": self._decisions,
            # the inner env's episode measures, for the evaluations
            "time_s": float(info["time_s"]),
            "energy_j": float(info["energy_j"]),
            "switches": int(info["switches"]),
            "switch_cycles": float(self._mode_changes.max() / 2.0),
            "max_slip_fixed_m": float(info["max_slip_fixed_m"]),
            **(
                {"cost_of_transport": float(info["cost_of_transport"])}
                if "cost_of_transport" in info
                else {}
            ),
        }

    def render(self):
        return self.inner.render()

    def close(self) -> None:
        self.inner.close()


RESIDUAL_SCALE = np.array([2.0] * len(PRIMITIVES) + [1.0] * (ACTION_SIZE - len(PRIMITIVES)))
"""A residual action's reach: ±2 on the scores (enough to pick another primitive than the
scripted one), ±1 on the parameters."""


def residual_action(
    chooser: Chooser, obs: np.ndarray, action: np.ndarray, reach: float = 1.0
) -> np.ndarray:
    """The primitive action of a residual policy: ``chooser``'s for ``obs``, plus
    ``action`` scaled by ``reach`` · ``RESIDUAL_SCALE``, clipped to [-1, 1]."""
    base, _ = chooser.predict(obs)
    out: np.ndarray = np.clip(base + reach * RESIDUAL_SCALE * np.asarray(action), -1.0, 1.0)
    return out


class StagePolicy:
    """A policy of ``CrawlerStages-v1`` as a controller of ``CrawlerGoal-v0``: at every
    primitive's end it chooses the next from the locomotion observation and runs it.

    Args:
        policy: Anything with an SB3 ``predict`` on the stage env's observation.
        env: The ``CrawlerGoal`` env it drives (``action_mode="absolute"``).
    """

    MAX_REFUSALS = 8  # refused decisions in a row before the controller holds

    def __init__(
        self,
        policy: Any,
        env: gym.Env,
        residual: bool = False,
        residual_base: str = "scripted",
        residual_reach: float = 1.0,
        **runner_kwargs: Any,
    ) -> None:
        self.policy = policy
        self.residual = residual  # the policy corrects the base chooser's choice
        self.residual_reach = residual_reach
        self.runner = PrimitiveRunner(env, **runner_kwargs)
        self.base = base_chooser(residual_base, self.runner)
        self.primitives: list[str] = []  # the kinds chosen this episode

    def predict(
        self, obs: np.ndarray, state=None, episode_start=None, deterministic: bool = True
    ) -> tuple[np.ndarray, None]:
        obs = np.asarray(obs, dtype=float)
        if float(obs[self.runner.structure["time"].start]) == 0.0:
            self.runner.end()
            self.primitives = []
        for _ in range(self.MAX_REFUSALS):
            act = self.runner.predict(obs)
            if act is not None:
                return act, None
            decision_obs = self.runner.observation(obs)
            choice, _ = self.policy.predict(decision_obs, deterministic=True)
            choice = np.clip(choice, -1.0, 1.0)
            if self.residual:
                choice = residual_action(self.base, decision_obs, choice, self.residual_reach)
            self.primitives.append(self.runner.start(choice).kind)
        # every choice refused: hold the chain where it is
        assert self.runner.controller is not None
        action, _ = self.runner.controller.predict(obs)
        return action, None


class Chooser:
    """A chooser of primitives from the stage observation, with SB3's ``predict``: a
    subclass sets ``scales`` and ``body_length_m`` and implements ``choose``."""

    scales: PrimitiveScales
    body_length_m: float

    def choose(self, obs: np.ndarray) -> Primitive:
        """The primitive for one stage observation."""
        raise NotImplementedError

    def predict(
        self, obs: np.ndarray, state=None, episode_start=None, deterministic: bool = True
    ) -> tuple[np.ndarray, None]:
        obs = np.asarray(obs, dtype=float)
        if obs.ndim == 2:
            return np.stack([self.predict(o)[0] for o in obs]), None
        return encode(self.choose(obs), self.body_length_m, self.scales).astype(np.float32), None


class ScriptedChooser(Chooser):
    """Goto's rules as a chooser of primitives, crawling backward to a goal behind the robot
    (bearing beyond 90°; ``Goto`` itself weighs the turning both ways): a demonstrator for
    the stage learner and a baseline beside it (SB3 ``predict`` on the stage observation).

    Far from the goal (more than ``near_bl``), turn by steps of at most 45° until the goal
    lies within ``aim_deg`` of the heading or of the tail's direction, then crawl towards it,
    forward or backward, to within ``near_bl / 2``; near it, approach (goto's fine steps).
    """

    def __init__(
        self,
        scales: PrimitiveScales | None = None,
        near_bl: float = 0.25,
        aim_deg: float = 8.0,
        body_length_m: float = 0.6,
    ) -> None:
        self.scales = scales or PrimitiveScales()
        self.near_bl, self.aim_rad = near_bl, math.radians(aim_deg)
        self.body_length_m = body_length_m

    def choose(self, obs: np.ndarray) -> Primitive:
        """The primitive for one stage observation."""
        gx, gy = float(obs[0]), float(obs[1])
        distance = math.hypot(gx, gy)
        if distance <= self.near_bl:
            return Primitive("approach")
        bearing = math.atan2(gy, gx)
        back = abs(bearing) > math.pi / 2
        aim = bearing - math.copysign(math.pi, bearing) if back else bearing
        if abs(aim) > self.aim_rad:
            turn = math.radians(self.scales.turn_max_deg)
            return Primitive("step", dpsi_rad=max(-turn, min(turn, aim)))
        along = (distance - 0.5 * self.near_bl) * self.body_length_m
        return Primitive("crawl", distance_m=-along if back else along)


class PlannedChooser(Chooser):
    """The lattice planner as a chooser of primitives: at every decision, the first primitive
    of the least-time plan from the measured pose (``controllers.gait.lattice.plan``); the
    approach once the goal is within ``LatticeSettings.near_bl`` (SB3 ``predict`` on the
    stage observation).

    Args:
        costs: The primitives' durations (the gait block's plan for each).
        lattice: The search's lattice and primitives.
    """

    def __init__(self, costs: PrimitiveCosts, lattice: LatticeSettings | None = None) -> None:
        self.costs = costs
        self.lattice = lattice or LatticeSettings()
        self.body_length_m = costs.settings.body_length
        self.scales = costs.scales

    def choose(self, obs: np.ndarray) -> Primitive:
        """The primitive for one stage observation."""
        bl = self.body_length_m
        error = (float(obs[0]) * bl, float(obs[1]) * bl, math.atan2(float(obs[3]), float(obs[2])))
        return plan(error, self.costs, self.lattice).primitives[0]


RESIDUAL_BASES = ("scripted", "planned")
"""The choosers a residual policy corrects: ``ScriptedChooser`` (goto's rules with backward
crawling) or ``PlannedChooser`` (the least-time lattice planner)."""


def base_chooser(name: str, runner: PrimitiveRunner) -> Chooser:
    """The chooser ``name`` of ``RESIDUAL_BASES`` for the primitives ``runner`` runs."""
    check_choice("residual_base", name, list(RESIDUAL_BASES))
    if name == "planned":
        return PlannedChooser(PrimitiveCosts(runner.settings, runner.scales, runner.timing))
    return ScriptedChooser(runner.scales, body_length_m=runner.body_length_m)


def scripted_spec(env: str = "CrawlerGoal-v0") -> ControllerSpec:
    """The registry's entry ``stages-scripted``: ``ScriptedChooser`` choosing primitives on
    ``CrawlerGoal-v0``, or acting on ``CrawlerStages-v1`` itself."""
    chooser = ScriptedChooser()
    if env == STAGES:
        return ControllerSpec(make=lambda env: chooser, env_kwargs={})
    return ControllerSpec(
        make=lambda env: StagePolicy(chooser, env), env_kwargs={"action_mode": "absolute"}
    )


def planned_spec(env: str = "CrawlerGoal-v0") -> ControllerSpec:
    """The registry's entry ``stages-planned``: ``PlannedChooser`` (the lattice planner over
    the primitives, with the durations the gait block plans for the robot of the env)
    choosing primitives on ``CrawlerGoal-v0``, or acting on ``CrawlerStages-v1`` itself."""
    if env == STAGES:
        return ControllerSpec(
            make=lambda env: PlannedChooser(PrimitiveCosts(env.unwrapped.runner.settings)),
            env_kwargs={},
        )

    def make(env) -> StagePolicy:
        controller = StagePolicy(None, env)
        controller.policy = PlannedChooser(PrimitiveCosts(controller.runner.settings))
        return controller

    return ControllerSpec(make=make, env_kwargs={"action_mode": "absolute"})


def spec(model: str | Path | None = None, env: str = "CrawlerGoal-v0") -> ControllerSpec:
    """The registry's entry ``stages``: the trained stage policy (the shipped one when
    ``model`` is None) choosing primitives on ``CrawlerGoal-v0``, or acting on
    ``CrawlerStages-v1`` itself."""
    from crawler_env.control.rl_policy import load_policy

    policy = load_policy(model, STAGES)
    trained = {**gym.spec(policy.env_id).kwargs, **policy.env_kwargs}
    residual = bool(trained.get("residual", False))
    base = str(trained.get("residual_base", "scripted"))
    reach = float(trained.get("residual_reach", 1.0))
    law = str(trained.get("stage_law", DEFAULT_STAGE_LAW))
    if env in STAGE_ENVS:
        wanted = gym.spec(env).kwargs
        if (
            bool(wanted.get("residual", False)) != residual
            or (residual and wanted.get("residual_base", "scripted") != base)
            or law != DEFAULT_STAGE_LAW
        ):
            raise ValueError(
                f"the stage policy {str(model)!r} was trained on {policy.env_id}, not on {env}"
            )
        # the env as trained: the correction's reach of the run
        return ControllerSpec(
            make=lambda env: policy, env_kwargs={"residual_reach": reach} if residual else {}
        )

    def make(env) -> StagePolicy:
        return StagePolicy(
            policy,
            env,
            residual=residual,
            residual_base=base,
            residual_reach=reach,
            timing=STAGE_LAWS[law],
        )

    return ControllerSpec(make=make, env_kwargs={"action_mode": "absolute"})


__all__ = [
    "MAX_DECISIONS",
    "OBSERVATION_STRUCTURE",
    "PRIMITIVES",
    "STAGE_REWARD_FIELDS",
    "CrawlerStagesEnv",
    "PlannedChooser",
    "PrimitiveRunner",
    "ScriptedChooser",
    "StagePolicy",
    "StageRewards",
    "planned_spec",
    "scripted_spec",
    "spec",
]
