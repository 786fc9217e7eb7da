"""The RL baseline as a policy object: an SB3 model plus its VecNormalize statistics.

``load_policy(path)`` takes a run folder (``model.zip``, ``vecnormalize.pkl``, ``config.json``)
or a ``.zip`` with a ``vecnormalize.pkl`` beside it, checks that both match the spaces of the
environment the run trained on (its ``config.json``; ``CrawlerReconfigure`` without one), and
returns an ``RLPolicy`` whose ``predict`` normalises observations exactly as the training
``VecNormalize`` did.
"""

from __future__ import annotations

import pickle
import re
import zipfile
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from crawler_env.control.registry import ControllerSpec
from crawler_env.envs import env_class

if TYPE_CHECKING:
    from gymnasium.spaces import Box

SHIPPED_POLICY = "ppo_crawler"
RANDOMIZED_POLICY = "ppo_crawler_dr"  # the same, fine-tuned with domain randomisation
DEFAULT_ENV = "CrawlerReconfigure-v1"  # what a run without a config.json trained on
SHIPPED_POLICIES = {
    # env id: the folder under crawler_env/control/policies of the baseline trained on it
    "CrawlerReconfigure-v1": SHIPPED_POLICY,
    "CrawlerLocomotion-v0": "ppo_locomotion",
    "CrawlerGoal-v0": "ppo_goal",
    "CrawlerGoalDictLoose-v0": "sac_her_loose",
    "CrawlerGoalDictMedium-v0": "sac_her_medium",
    "CrawlerGoalDict-v0": "sac_her_tight",
    "CrawlerStages-v1": "sac_stages",
}


def shipped_policy_dir(env_id: str = DEFAULT_ENV, name: str | None = None) -> Path:
    """Folder of the trained baseline shipped with the package for ``env_id`` (or of the
    shipped policy ``name``, a folder under ``crawler_env/control/policies``)."""
    if name is None:
        if env_id not in SHIPPED_POLICIES:
            raise ValueError(
                f"no policy is shipped for {env_id!r}; shipped: "
                f"{sorted(SHIPPED_POLICIES)} (train one with crawler train --env)"
            )
        name = SHIPPED_POLICIES[env_id]
    return Path(str(resources.files("crawler_env.control") / "policies" / name))


class RLPolicy:
    """A trained policy with observation normalisation (SB3 ``predict`` signature).

    ``obs_mean`` and ``obs_var`` are arrays for a ``Box`` observation, or dicts of arrays by
    key for a ``Dict`` one (the keys the training ``VecNormalize`` scaled; the others pass
    through unscaled).
    """

    def __init__(
        self,
        model,
        obs_mean: np.ndarray | dict[str, np.ndarray],
        obs_var: np.ndarray | dict[str, np.ndarray],
        clip_obs: float,
        epsilon: float,
        env_kwargs: dict | None = None,
        env_id: str = DEFAULT_ENV,
    ) -> None:
        self.model = model
        self.env_id = env_id  # the env it was trained on
        self.env_kwargs = dict(env_kwargs or {})  # how the env was made in training
        self.obs_size = None if isinstance(obs_mean, dict) else int(np.shape(obs_mean)[0])
        self.obs_mean, self.obs_var = obs_mean, obs_var
        self.clip_obs, self.epsilon = clip_obs, epsilon

    def _scaled(self, x: np.ndarray, mean: np.ndarray, var: np.ndarray) -> np.ndarray:
        z = (np.asarray(x, dtype=np.float64) - mean) / np.sqrt(var + self.epsilon)
        return np.clip(z, -self.clip_obs, self.clip_obs).astype(np.float32)

    def normalize(self, obs):
        """Apply the training ``VecNormalize`` observation transform."""
        if isinstance(self.obs_mean, dict):
            assert isinstance(self.obs_var, dict)
            return {
                key: self._scaled(value, self.obs_mean[key], self.obs_var[key])
                if key in self.obs_mean
                else np.asarray(value, dtype=np.float32)
                for key, value in obs.items()
            }
        assert isinstance(self.obs_var, np.ndarray)
        return self._scaled(obs, self.obs_mean, self.obs_var)

    def predict(
        self, obs, state=None, episode_start=None, deterministic: bool = True
    ) -> tuple[np.ndarray, None]:
        """Return the action for ``obs`` (one observation or a batch)."""
        if isinstance(self.obs_mean, dict):
            if not isinstance(obs, dict) or set(obs) != set(self.model.observation_space.spaces):
                raise ValueError(
                    f"observation must be a dict of {sorted(self.model.observation_space.spaces)}"
                )
        else:
            obs = np.asarray(obs)
            if obs.shape[-1] != self.obs_size:
                raise ValueError(
                    f"observation must have {self.obs_size} values, got shape {obs.shape}"
                )
        action, _ = self.model.predict(self.normalize(obs), deterministic=deterministic)
        return action, None


def load_policy(path: str | Path | None = None, env_id: str = DEFAULT_ENV) -> RLPolicy:
    """Load a trained policy; ``None`` loads the one shipped with the package for ``env_id``.

    Raises:
        FileNotFoundError: the model or its statistics are missing.
        ValueError: a corrupt file, or a model/statistics for other spaces.
    """
    path = shipped_policy_dir(env_id) if path is None else Path(path)
    model_path = path / "model.zip" if path.is_dir() else path
    if not model_path.is_file():
        raise FileNotFoundError(f"no policy model at {str(model_path)!r}")
    stats_path = vecnormalize_beside(model_path)
    if not zipfile.is_zipfile(model_path):
        raise ValueError(f"{str(model_path)!r} is not a Stable-Baselines3 model (.zip) file")
    try:
        with open(stats_path, "rb") as fh:
            stats = pickle.load(fh)
        rms = stats.obs_rms
        mean: np.ndarray | dict[str, np.ndarray]
        var: np.ndarray | dict[str, np.ndarray]
        if isinstance(rms, dict):  # a Dict observation: statistics per scaled key
            mean = {k: np.asarray(r.mean, dtype=np.float64) for k, r in rms.items()}
            var = {k: np.asarray(r.var, dtype=np.float64) for k, r in rms.items()}
        else:
            mean = np.asarray(rms.mean, dtype=np.float64)
            var = np.asarray(rms.var, dtype=np.float64)
        clip_obs, epsilon = float(stats.clip_obs), float(stats.epsilon)
    except Exception as exc:
        raise ValueError(
            f"{str(stats_path)!r} is not valid VecNormalize statistics: {type(exc).__name__}: {exc}"
        ) from None
    env_id, env_kwargs = _run_config(model_path.parent)
    obs_sizes, act_size = _space_sizes(env_id)
    stat_sizes: dict[str | None, int] = (
        {k: int(np.shape(v)[0]) for k, v in mean.items()}
        if isinstance(mean, dict)
        else {None: int(np.shape(mean)[0])}
    )
    if any(obs_sizes.get(k) != n for k, n in stat_sizes.items()):
        raise ValueError(
            f"normalisation statistics {str(stats_path)!r} are for observations "
            f"{_sizes(stat_sizes)}; {env_id}, which the run's config.json names, has "
            f"{_sizes(obs_sizes)}"
        )

    from stable_baselines3 import PPO, SAC

    model = None
    errors = []
    # no replay buffer for acting (HER's needs the training env to be built)
    inference: dict[str, Any] = {
        "replay_buffer_class": None,
        "replay_buffer_kwargs": {},
        "buffer_size": 1,
    }
    for cls in (PPO, SAC):
        try:
            model = cls.load(str(model_path), device="cpu", custom_objects=inference)
            break
        except Exception as exc:
            errors.append(f"{cls.__name__}: {type(exc).__name__}: {exc}")
    if model is None:
        raise ValueError(
            f"cannot load {str(model_path)!r} as a PPO or SAC model ({'; '.join(errors)[:300]})"
        )
    space = model.observation_space
    model_sizes: dict[str | None, int] = (
        {k: int(sub.shape[0]) for k, sub in space.spaces.items()}
        if hasattr(space, "spaces")
        else {None: int((space.shape or (0,))[0])}
    )
    act_shape = tuple(model.action_space.shape or ())
    if model_sizes != obs_sizes or act_shape != (act_size,):
        raise ValueError(
            f"model {str(model_path)!r} was trained for observations {_sizes(model_sizes)} "
            f"and actions {act_shape}; {env_id} has {_sizes(obs_sizes)} and ({act_size},)"
        )
    return RLPolicy(model, mean, var, clip_obs, epsilon, env_kwargs, env_id)


def _sizes(sizes: dict[str | None, int]) -> str:
    """``(35,)`` for a Box's size, ``{observation: 35, ...}`` for a Dict's."""
    if list(sizes) == [None]:
        return f"({sizes[None]},)"
    return "{" + ", ".join(f"{k}: {v}" for k, v in sizes.items()) + "}"


def _space_sizes(env_id: str) -> tuple[dict[str | None, int], int]:
    """(observation sizes: ``{None: n}`` for a Box, per key for a Dict; action size) of
    ``env_id`` (one env built to read them)."""
    env = env_class(env_id)()
    try:
        obs_space, act_space = env.observation_space, cast("Box", env.action_space)
        sizes: dict[str | None, int] = (
            {k: int(sub.shape[0]) for k, sub in obs_space.spaces.items()}
            if hasattr(obs_space, "spaces")
            else {None: int(cast("Box", obs_space).shape[0])}
        )
        return sizes, int(act_space.shape[0])
    finally:
        env.close()


def vecnormalize_beside(model_path: Path) -> Path:
    """The statistics saved with a model: ``*_vecnormalize_<N>_steps.pkl`` beside a checkpoint
    ``*_<N>_steps.zip``, else ``vecnormalize.pkl`` in the same folder."""
    m = re.fullmatch(r"(.*)_(\d+)_steps\.zip", model_path.name)
    candidates = (
        [model_path.with_name(f"{m.group(1)}_vecnormalize_{m.group(2)}_steps.pkl")] if m else []
    )
    candidates.append(model_path.with_name("vecnormalize.pkl"))
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(
        f"no normalisation statistics beside {str(model_path)!r} (looked "
        f"for {', '.join(c.name for c in candidates)})"
    )


def _run_config(folder: Path) -> tuple[str, dict]:
    """(env id, env arguments) the policy was trained with (``config.json``); without one,
    ``CrawlerReconfigure`` with absolute actions."""
    import json

    config = folder / "config.json"
    if not config.is_file() and folder.name == "checkpoints":  # a checkpoint of a run folder
        config = folder.parent / "config.json"
    if not config.is_file():
        return DEFAULT_ENV, {"action_mode": "absolute"}
    try:
        data = json.loads(config.read_text())
        env_id = str(data.get("env_id", DEFAULT_ENV))
        if env_id == "CrawlerReconfigure-v0":  # same env; its arguments are in env_kwargs
            env_id = DEFAULT_ENV
        return env_id, dict(data.get("env_kwargs", {"action_mode": "absolute"}))
    except (ValueError, AttributeError) as exc:
        raise ValueError(f"{str(config)!r} is not a valid run config: {exc}") from None


def spec(model: str | Path | None = None, env: str = DEFAULT_ENV) -> ControllerSpec:
    """The registry's entry: a trained policy (the one shipped for ``env`` when ``model`` is
    None), with the env settings it was trained with."""
    policy = load_policy(model, env)
    if policy.env_id != env:
        raise ValueError(f"the policy {str(model)!r} was trained on {policy.env_id}, not on {env}")
    return ControllerSpec(make=lambda env: policy, env_kwargs=policy.env_kwargs)


def randomized_spec() -> ControllerSpec:
    """The registry's entry: the shipped policy fine-tuned with domain randomisation."""
    return spec(shipped_policy_dir(name=RANDOMIZED_POLICY))
