"""A vector env for few cores: n environments in k processes, the calling process one of them.

SB3's ``SubprocVecEnv`` runs one environment per process and pays one pipe round trip per
environment per step, while the learner's process sits idle. On a machine with few cores
the pipes cost more than the physics (measured on two cores: two single-env workers step
slower than one env in the main process). ``ShardedVecEnv`` splits the environments into
``n_processes`` contiguous shards, each stepped in sequence by an SB3 ``DummyVecEnv``: shard
0 in the calling
process, the others in worker processes, so a step of the vector env is one message per worker
each way, and the learner's core steps environments while the workers do.

The shards skip ``DummyVecEnv``'s deep copy of the info dicts, which protects nothing when, as
ours, an env returns a fresh info dict (and fresh arrays in it) each step.

Semantics are those of ``DummyVecEnv`` (auto-reset, ``terminal_observation`` in ``info``,
``reset_infos``, ``seed``/``set_options`` before ``reset``), which ``tests/test_rl.py`` checks
against a ``DummyVecEnv`` of the same environments, step by step.
"""

from __future__ import annotations

import itertools
import multiprocessing as mp
import signal
from collections.abc import Callable, Sequence
from typing import Any, cast

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv
from stable_baselines3.common.vec_env.base_vec_env import (
    CloudpickleWrapper,
    VecEnv,
    VecEnvIndices,
    VecEnvStepReturn,
)

from controllers.validation import check_int


class _Shard(DummyVecEnv):
    """``DummyVecEnv`` returning its envs' info dicts themselves, not deep copies."""

    def step_wait(self) -> VecEnvStepReturn:
        for i, env in enumerate(self.envs):
            obs, self.buf_rews[i], terminated, truncated, info = env.step(self.actions[i])
            self.buf_dones[i] = terminated or truncated
            info["TimeLimit.truncated"] = truncated and not terminated  # as DummyVecEnv
            if self.buf_dones[i]:
                info["terminal_observation"] = obs
                obs, self.reset_infos[i] = env.reset()
            self.buf_infos[i] = info
            self._save_obs(i, obs)
        return (
            self._obs_from_buf(),
            np.copy(self.buf_rews),
            np.copy(self.buf_dones),
            list(self.buf_infos),
        )


def _concatenate(parts: Sequence[Any]) -> Any:
    """The shards' observations as one batch: arrays end to end, a ``Dict`` space's key by key."""
    if isinstance(parts[0], dict):
        return {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}
    return np.concatenate(parts)


MAX_PROCESSES = 16
"""Most processes of a ``ShardedVecEnv``: each holds about 300 MB (torch, SB3, MuJoCo)."""


def _worker(remote, parent_remote, env_fns: CloudpickleWrapper) -> None:
    # Ctrl-C reaches every process of a terminal's group: the parent decides (``terminate``).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent_remote.close()
    venv = _Shard(env_fns.var)
    try:
        while True:
            cmd, data = remote.recv()
            if cmd == "step":
                venv.step_async(data)
                remote.send(venv.step_wait())
            elif cmd == "reset":
                venv._seeds, venv._options = data  # what VecEnv.seed / set_options store
                obs = venv.reset()
                remote.send((obs, venv.reset_infos))
            elif cmd == "close":
                venv.close()
                remote.close()
                break
            else:
                remote.send(_LOCAL_COMMANDS[cmd](venv, *data))
    except (EOFError, KeyboardInterrupt):
        venv.close()


class ShardedVecEnv(VecEnv):
    """``n_envs = len(env_fns)`` environments in ``n_processes`` contiguous shards.

    Shard 0 runs in the calling process; shards 1.. in worker processes.

    Args:
        env_fns: Thunks creating the environments, as for ``SubprocVecEnv``.
        n_processes: In [1, min(len(env_fns), ``MAX_PROCESSES``)]; one per core is the point
            (1 is a ``DummyVecEnv``). The workers ignore Ctrl-C; ``terminate`` stops them.
        start_method: ``multiprocessing`` start method of the workers (default ``forkserver``
            where available, as ``SubprocVecEnv``).
    """

    def __init__(
        self,
        env_fns: Sequence[Callable[[], gym.Env]],
        n_processes: int,
        start_method: str | None = None,
    ) -> None:
        n = len(env_fns)
        check_int(
            "n_processes",
            n_processes,
            1,
            min(n, MAX_PROCESSES),
            note=f"at most the {n} envs and {MAX_PROCESSES}",
        )
        if start_method is None:
            start_method = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
        ctx = cast(
            "mp.context.ForkContext | mp.context.ForkServerContext | mp.context.SpawnContext",
            mp.get_context(start_method),
        )
        bounds = np.linspace(0, n, n_processes + 1).round().astype(int)
        self._slices = [slice(int(a), int(b)) for a, b in itertools.pairwise(bounds)]
        self.remotes, self.processes = [], []
        for sl in self._slices[1:]:
            remote, work_remote = ctx.Pipe()
            process = ctx.Process(
                target=_worker,
                daemon=True,
                args=(work_remote, remote, CloudpickleWrapper(env_fns[sl])),
            )
            process.start()
            work_remote.close()
            self.remotes.append(remote)
            self.processes.append(process)
        self.local = _Shard(list(env_fns[self._slices[0]]))
        self.waiting = False
        self.closed = False
        super().__init__(n, self.local.observation_space, self.local.action_space)

    # --- stepping and resetting ----------------------------------------------------------------

    def step_async(self, actions: np.ndarray) -> None:
        for remote, sl in zip(self.remotes, self._slices[1:], strict=True):
            remote.send(("step", actions[sl]))
        self.local.step_async(actions[self._slices[0]])
        self.waiting = True

    def step_wait(self) -> VecEnvStepReturn:
        results = [self.local.step_wait()]  # the workers step meanwhile
        results += [remote.recv() for remote in self.remotes]
        self.waiting = False
        obs, rewards, dones, infos = zip(*results, strict=True)
        return (
            _concatenate(obs),
            np.concatenate(rewards),
            np.concatenate(dones),
            [info for shard in infos for info in shard],
        )

    def reset(self) -> np.ndarray:
        for remote, sl in zip(self.remotes, self._slices[1:], strict=True):
            remote.send(("reset", (self._seeds[sl], self._options[sl])))
        sl = self._slices[0]
        self.local._seeds, self.local._options = self._seeds[sl], self._options[sl]
        results = [(self.local.reset(), self.local.reset_infos)]
        results += [remote.recv() for remote in self.remotes]
        self.reset_infos = [info for _, infos in results for info in infos]
        self._reset_seeds()
        self._reset_options()
        return _concatenate([obs for obs, _ in results])

    def terminate(self) -> None:
        """Stop the workers at once (after Ctrl-C: a step may be half sent or received)."""
        for process in self.processes:
            process.terminate()
        for process in self.processes:
            process.join(timeout=1.0)
            if process.is_alive():
                process.kill()
                process.join()
        for remote in self.remotes:
            remote.close()
        self.local.close()
        self.closed = True

    def close(self) -> None:
        if self.closed:
            return
        if self.waiting:
            for remote in self.remotes:
                remote.recv()
        for remote in self.remotes:
            remote.send(("close", None))
        for process in self.processes:
            process.join()
        self.local.close()
        self.closed = True

    # --- attributes and methods of the sub-environments ----------------------------------------

    def _ask(self, cmd: str, make_data, indices: VecEnvIndices) -> list[Any]:
        """Run ``cmd`` on the shards holding ``indices``; results in the order of the envs."""
        wanted = self._get_indices(indices)
        routes = []
        for k, sl in enumerate(self._slices):
            local = [i - sl.start for i in wanted if sl.start <= i < sl.stop]
            if local:
                routes.append((k, local))
        for k, local in routes:
            if k > 0:
                self.remotes[k - 1].send((cmd, make_data(local)))
        out: list[Any] = []
        for k, local in routes:
            if k == 0:
                result = _LOCAL_COMMANDS[cmd](self.local, *make_data(local))
            else:
                result = self.remotes[k - 1].recv()
            out.extend(result if result is not None else [])
        return out

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return self._ask("get_attr", lambda local: (attr_name, local), indices)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        self._ask("set_attr", lambda local: (attr_name, value, local), indices)

    def env_method(
        self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs
    ) -> list[Any]:
        return self._ask(
            "env_method", lambda local: (method_name, method_args, method_kwargs, local), indices
        )

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        return self._ask("is_wrapped", lambda local: (wrapper_class, local), indices)

    def get_images(self) -> Sequence[np.ndarray | None]:
        return self.env_method("render")


# What a worker does for each command, on its DummyVecEnv (shard 0 runs it in the caller).
_LOCAL_COMMANDS: dict[str, Callable[..., Any]] = {
    "env_method": lambda venv, name, args, kwargs, indices: venv.env_method(
        name, *args, indices=indices, **kwargs
    ),
    "get_attr": lambda venv, name, indices: venv.get_attr(name, indices),
    "set_attr": lambda venv, name, value, indices: venv.set_attr(name, value, indices),
    "is_wrapped": lambda venv, wrapper, indices: venv.env_is_wrapped(wrapper, indices),
}
