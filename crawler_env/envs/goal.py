"""Task: reach a goal pose as a goal-conditioned env (the Gymnasium-Robotics ``GoalEnv`` shape).

``CrawlerGoalDict`` is ``CrawlerGoal`` with a ``Dict`` observation (``observation``,
``achieved_goal``, ``desired_goal``) and a vectorised ``compute_reward``, so that
hindsight relabelling (SB3's ``HerReplayBuffer`` with ``MultiInputPolicy``) works as it is;
the success tolerance is a ladder of named levels.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import spaces, utils

from controllers.validation import check_choice
from crawler_env.envs.locomotion import GOAL_DISTANCE_BL, CrawlerLocomotionEnv, check_goal

TOLERANCES: dict[str, tuple[float, float]] = {
    # level: (goal_tol_bl [BL], goal_tol_heading_deg [deg])
    "loose": (0.30, 30.0),
    "medium": (0.10, 10.0),
    "tight": (0.03, 3.0),
}
REWARD_TYPES = ("sparse", "dense")
GOAL_SIZE = 4
"""A goal: x/BL, y/BL, cos ψ, sin ψ in the world frame (the start pose at its origin)."""
_LOCOMOTION = CrawlerLocomotionEnv.observation_structure
_GOAL_SLICE = _LOCOMOTION["goal"]
_GOAL_WIDTH = _GOAL_SLICE.stop - _GOAL_SLICE.start
OBS_SIZE = _LOCOMOTION["velocity"].stop - _GOAL_WIDTH


def _without_goal(structure: dict[str, slice]) -> dict[str, slice]:
    """The locomotion observation's slices with the goal slice taken out."""
    out = {}
    for name, s in structure.items():
        if s == _GOAL_SLICE:
            continue
        shift = _GOAL_WIDTH if s.start >= _GOAL_SLICE.stop else 0
        out[name] = slice(s.start - shift, s.stop - shift)
    return out


def check_goal_pose(goal: Any, body_length_m: float | None = None) -> None:
    """Refuse a goal that is not 3 finite numbers or (with ``body_length_m``) lies beyond
    ``locomotion.check_goal``'s range, naming the value and the range."""
    try:
        x, y, heading_deg = (float(v) for v in np.asarray(goal, dtype=np.float64).reshape(3))
    except (TypeError, ValueError):
        raise ValueError(f"goal must be 3 numbers (x_m, y_m, heading_deg), got {goal!r}") from None
    if not all(map(math.isfinite, (x, y, heading_deg))):
        raise ValueError(
            f"goal={(x, y, heading_deg)} must be finite: (x_m, y_m) within "
            f"{GOAL_DISTANCE_BL[1]:g} BL of the start, heading_deg in [-360, 360]"
        )
    if body_length_m is not None:
        check_goal((x, y, heading_deg), body_length_m)


def goal_errors(achieved_goal: Any, desired_goal: Any) -> tuple[np.ndarray, np.ndarray]:
    """(distance [BL], |heading error| [rad]) between goals of shape (..., 4), element-wise.

    Raises:
        ValueError: when the shapes do not broadcast or the last axis is not 4.
    """
    a, d = np.asarray(achieved_goal, np.float64), np.asarray(desired_goal, np.float64)
    try:
        a, d = np.broadcast_arrays(a, d)
    except ValueError:
        raise ValueError(
            f"achieved_goal {a.shape} and desired_goal {d.shape} do not broadcast"
        ) from None
    if a.ndim == 0 or a.shape[-1] != GOAL_SIZE:
        raise ValueError(f"a goal has {GOAL_SIZE} entries on its last axis, got shape {a.shape}")
    distance = np.linalg.norm(a[..., :2] - d[..., :2], axis=-1)
    cross = a[..., 2] * d[..., 3] - a[..., 3] * d[..., 2]
    dot = a[..., 2] * d[..., 2] + a[..., 3] * d[..., 3]
    return distance, np.abs(np.arctan2(cross, dot))


class CrawlerGoalDictEnv(CrawlerLocomotionEnv):
    r"""Reach a goal pose (x, y, heading): ``CrawlerGoal`` as a goal-conditioned env.

    Registered as ``CrawlerGoalDict-v0`` (level "tight", ``CrawlerGoal-v0``'s 3 % / 3°),
    ``CrawlerGoalDictMedium-v0`` ("medium") and ``CrawlerGoalDictLoose-v0`` ("loose"), each
    60 s. The robot, its start, the action, the goals drawn and the physics are
    ``CrawlerGoal``'s (``CrawlerLocomotionEnv`` with ``task="goal"``); the observation, the
    reward and success are the goal-conditioned convention's.

    ## Observation space
    ``Dict`` of three ``float64`` Boxes:

    | key | shape | entries | unit |
    |---|---|---|---|
    | observation | (35,) | ``CrawlerLocomotion``'s observation without its goal slice | – |
    | achieved_goal | (4,) | the pose: x/BL, y/BL, cos ψ, sin ψ | – |
    | desired_goal | (4,) | the goal: g_x/BL, g_y/BL, cos g_ψ, sin g_ψ | – |

    Goals are in the world frame, in which the start pose is the origin heading along +x, so
    that ``desired_goal`` is fixed within an episode, ``achieved_goal`` depends on the state
    alone and ``observation`` on neither goal: a relabelled transition is one the env could
    have produced. ``observation_structure`` names the slices of ``observation``:
    ``CrawlerLocomotion``'s table without ``goal`` (26-29), the later slices moved down by 4
    (``setpoints`` 26-30, ``time`` 31, ``velocity`` 32-34). The sensor noise of a
    ``Perturbation`` is on ``observation`` only.

    ## Rewards
    ``compute_reward(achieved_goal, desired_goal, info)``, vectorised over leading axes, gives
    the step's reward (also ``info["reward_goal"]``):

    - "sparse" (default): 0 on success, else −1;
    - "dense": ``−‖achieved_goal − desired_goal‖₂``, the distance in goal space: the
      distance in BL and the chord 2 sin(|Δψ|/2) of the heading error, combined.

    Success (``is_success``, ``compute_terminated``): distance ≤ ``goal_tol_bl`` and heading
    error ≤ ``goal_tol_heading_deg``, the error from the two (cos, sin) pairs.

    ## Episode end
    Terminates on success and on ``sim_unstable`` (reward from the last sound observation);
    ``compute_truncated`` is False, the ``TimeLimit`` (``episode_time_s`` / dt steps, 3000)
    truncates.

    ## Tolerance ladder

    | tolerance | goal_tol_bl | goal_tol_heading_deg | id |
    |---|---|---|---|
    | "loose" | 0.30 | 30 | ``CrawlerGoalDictLoose-v0`` |
    | "medium" | 0.10 | 10 | ``CrawlerGoalDictMedium-v0`` |
    | "tight" | 0.03 | 3 | ``CrawlerGoalDict-v0`` (``CrawlerGoal-v0``'s) |

    A level sets both tolerances over the ``config``'s; an explicit ``goal_tol_bl`` or
    ``goal_tol_heading_deg`` keyword replaces that one of the level's. ``tolerance=None``
    keeps the config's (default 0.03 and 3). With "loose", a goal drawn within 0.30 BL of the
    start at a heading within 30° (about 0.3 % of the draws) is reached on the first step.

    ## Arguments
    ``CrawlerLocomotionEnv``'s (its config fields, the robot base's), without ``task``, and:

    | argument | default | meaning |
    |---|---|---|
    | tolerance | None | a level of the ladder above, or None |
    | reward_type | "sparse" | "sparse" or "dense" |
    | goal | None | a fixed goal (x_m, y_m, heading_deg), within 3 BL and ±360°; None draws one |

    ## Version history
    - v0: initial release.
    """

    reward_terms = ("goal",)
    observation_structure = _without_goal(_LOCOMOTION)

    def __init__(
        self,
        tolerance: str | None = None,
        reward_type: str = "sparse",
        goal: tuple[float, float, float] | None = None,
        **kwargs: Any,
    ) -> None:
        if "task" in kwargs:  # always "goal"
            raise ValueError(
                f"{type(self).__name__} takes no task argument, got {kwargs['task']!r}"
            )
        own = {"tolerance": tolerance, "reward_type": reward_type, "goal": goal}
        self.tolerance = (
            None if tolerance is None else check_choice("tolerance", tolerance, list(TOLERANCES))
        )
        self.reward_type = check_choice("reward_type", reward_type, REWARD_TYPES)
        if goal is not None:  # finite here; its range once BL is known
            check_goal_pose(goal)
        task_kwargs = dict(kwargs)
        if self.tolerance is not None:
            tol_bl, tol_deg = TOLERANCES[self.tolerance]
            task_kwargs.setdefault("goal_tol_bl", tol_bl)
            task_kwargs.setdefault("goal_tol_heading_deg", tol_deg)
        super().__init__(task="goal", goal=goal, **task_kwargs)
        utils.EzPickle.__init__(self, **own, **kwargs)
        if goal is not None:
            check_goal_pose(goal, self.body_length_m)

    def _observation_space(self) -> spaces.Dict:
        inf = np.inf
        goal = spaces.Box(
            np.array([-inf, -inf, -1.0, -1.0]), np.array([inf, inf, 1.0, 1.0]), dtype=np.float64
        )
        return spaces.Dict(
            {
                "observation": spaces.Box(-inf, inf, (OBS_SIZE,), np.float64),
                "achieved_goal": goal,
                "desired_goal": goal,
            }
        )

    # --- the goal-conditioned convention ------------------------------------------------------

    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any) -> np.ndarray:
        """The reward of reaching ``achieved_goal`` when ``desired_goal`` is sought (any
        leading axes; ``info`` unused)."""
        if self.reward_type == "dense":
            a, d = np.asarray(achieved_goal, np.float64), np.asarray(desired_goal, np.float64)
            goal_errors(a, d)  # the shapes
            return -np.linalg.norm(a - d, axis=-1)
        return self.compute_terminated(achieved_goal, desired_goal, info).astype(np.float64) - 1.0

    def compute_terminated(self, achieved_goal: Any, desired_goal: Any, info: Any) -> np.ndarray:
        """Success: within ``goal_tol_bl`` and ``goal_tol_heading_deg`` (any leading axes)."""
        distance, heading_error = goal_errors(achieved_goal, desired_goal)
        return (distance <= self.goal_tol_bl) & (heading_error <= self.goal_tol_heading_rad)

    def compute_truncated(self, achieved_goal: Any, desired_goal: Any, info: Any) -> np.ndarray:
        """False: only the ``TimeLimit`` truncates."""
        return np.zeros(np.shape(goal_errors(achieved_goal, desired_goal)[0]), dtype=bool)

    # --- Gymnasium API --------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if options and "goal" in options:
            check_goal_pose(options["goal"], self.body_length_m)
        obs, info = super().reset(seed=seed, options=options)
        self._last_goal_obs = self._goal_observation(obs)
        return _copy(self._last_goal_obs), info

    def step(self, action: np.ndarray):
        obs, _, _, truncated, info = super().step(action)
        unstable = bool(info["sim_unstable"])
        if not unstable:
            self._last_goal_obs = self._goal_observation(obs)
        goal_obs = _copy(self._last_goal_obs)
        achieved, desired = goal_obs["achieved_goal"], goal_obs["desired_goal"]
        reached = self._reached(achieved, desired)
        if self.reward_type == "dense":
            reward = float(self.compute_reward(achieved, desired, info))
        else:
            reward = float(reached) - 1.0
        success = reached and not unstable
        info = {k: v for k, v in info.items() if not k.startswith("reward_")}
        info.update(reward_goal=reward, is_success=success)
        return goal_obs, reward, success or unstable, truncated, info

    def _reached(self, achieved: np.ndarray, desired: np.ndarray) -> bool:
        """``compute_terminated`` of one pair of goals on Python floats (the same arithmetic
        as ``goal_errors``' without numpy's per-call cost, a fifth of a step's)."""
        a0, a1, a2, a3 = achieved.tolist()
        d0, d1, d2, d3 = desired.tolist()
        dx, dy = a0 - d0, a1 - d1
        distance = math.sqrt(dx * dx + dy * dy)
        heading = abs(math.atan2(a2 * d3 - a3 * d2, a2 * d2 + a3 * d3))
        return distance <= self.goal_tol_bl and heading <= self.goal_tol_heading_rad

    def _goal_observation(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        assert self.goal is not None  # task "goal" always has one
        x, y, heading = self._pose
        gx, gy, g_heading = self.goal
        bl = self.body_length_m
        return {
            "observation": np.concatenate((obs[: _GOAL_SLICE.start], obs[_GOAL_SLICE.stop :])),
            "achieved_goal": np.array([x / bl, y / bl, math.cos(heading), math.sin(heading)]),
            "desired_goal": np.array([gx / bl, gy / bl, math.cos(g_heading), math.sin(g_heading)]),
        }


def _copy(obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {k: v.copy() for k, v in obs.items()}
