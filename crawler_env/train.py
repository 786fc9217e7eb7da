"""Train an RL baseline on a crawler environment with Stable-Baselines3 (CleanRL-style).

Read top to bottom: arguments, environments, model, callbacks, training, outputs. The run folder
holds ``model.zip``, ``vecnormalize.pkl``, ``config.json``, ``learning_curve.csv/.png`` and
``checkpoints/``; ``--resume CHECKPOINT.zip`` continues a run from a checkpoint (its
``*_vecnormalize_*`` statistics beside it) up to ``--total-timesteps``.

Entry points: ``crawler train`` and ``python scripts/train_baseline.py`` (the same command).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

# Seeds of the training environments are ``seed * 1000 + rank``; the held-out evaluation set
# (crawler_env.evaluation) draws its tasks from its own generator, EVAL_SEED.
TRAIN_SEED_STRIDE = 1000


def _arg(default, help: str, **kw):
    return field(default=default, metadata={"help": help, **kw})


@dataclass
class TrainArgs:
    """Hyper-parameters and run settings (every field is a ``--flag``)."""

    algo: str = _arg("ppo", "algorithm: ppo or sac", choices=("ppo", "sac"))
    env: str = _arg("CrawlerReconfigure-v1", "environment id (CrawlerReconfigure-v1, "
                    "CrawlerLocomotion-v0, CrawlerGoal-v0, ...)")
    total_timesteps: int = _arg(10_000_000, "environment steps to train for, in total")
    n_envs: int = _arg(16, "parallel environments (more than the cores amortises the learner's "
                          "per-step work and the pipes)")
    n_processes: int = _arg(0, "processes stepping the environments, each its share in "
                               "sequence, the learner's one of them (ShardedVecEnv); 0 = one "
                               "per CPU core (at most n_envs); 1 = all in the learner's process")
    seed: int = _arg(1, "seed of the model and of the training environments")
    run_dir: str = _arg("runs/ppo", "output folder (created; an existing run is refused "
                                    "unless --resume or --overwrite)")
    resume: str | None = _arg(None, "checkpoint .zip to continue from (with its vecnormalize .pkl)")
    overwrite: bool = _arg(False, "allow writing into an existing run folder")
    n_steps: int = _arg(256, "PPO: steps per environment per rollout")
    batch_size: int = _arg(512, "minibatch size")
    n_epochs: int = _arg(5, "PPO: epochs per rollout")
    learning_rate: float = _arg(3e-4, "Adam learning rate (the initial one with --anneal-lr)")
    anneal_lr: bool = _arg(True, "decay the learning rate linearly to 0 over total_timesteps, "
                                 "as CleanRL's PPO (a resumed run takes --learning-rate constant)")
    gamma: float = _arg(0.99, "discount factor")
    gae_lambda: float = _arg(0.95, "PPO: GAE lambda")
    clip_range: float = _arg(0.2, "PPO: clip range")
    ent_coef: float = _arg(0.0, "PPO: entropy coefficient")
    net_arch: tuple[int, ...] = _arg((128, 128), "hidden layer sizes of policy and value nets")
    log_std_init: float = _arg(-1.0, "initial log std of the Gaussian policy: small, because "
                                     "white-noise setpoints at 50 Hz make the fixed supports slip")
    use_sde: bool = _arg(False, "PPO: state-dependent exploration (gSDE), smooth in time")
    action_mode: str = _arg("delta", "env action mode: delta (rate-limited setpoints, smooth) "
                                     "or absolute", choices=("delta", "absolute"))
    w_near: float = _arg(0.1, "CrawlerReconfigure: weight of the near-target tolerance term "
                              "per step")
    near_scale: float = _arg(0.05, "CrawlerReconfigure: width of the near-target tolerance "
                                   "term (E at which it falls to 1/e; smaller asks for precision)")
    w_success: float = _arg(100.0, "env reward: bonus on success (above what hovering near the "
                                   "target could collect)")
    eval_freq: int = _arg(200_000, "environment steps between evaluations (0 = none)")
    n_eval_episodes: int = _arg(20, "episodes per evaluation (validation tasks)")
    checkpoint_freq: int = _arg(200_000, "environment steps between checkpoints (0 = none)")
    progress_bar: bool = _arg(True, "show a progress bar")
    torch_threads: int = _arg(1, "torch CPU threads in the learner (workers use 1 each)")

    def __post_init__(self) -> None:
        positive = ("total_timesteps", "n_envs", "n_steps", "batch_size", "n_epochs",
                    "n_eval_episodes", "torch_threads")
        for name in positive:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        if isinstance(self.n_processes, bool) or not isinstance(self.n_processes, int) \
                or not 0 <= self.n_processes <= self.n_envs:
            raise ValueError(f"n_processes must be an integer in [0, n_envs={self.n_envs}], "
                             f"got {self.n_processes!r}")
        for name in ("eval_freq", "checkpoint_freq"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        from crawler_env.envs import ENVS, LEGACY

        if self.env not in ENVS and self.env not in LEGACY:
            raise ValueError(f"env must be one of {sorted([*ENVS, *LEGACY])}, got {self.env!r}")
        if self.algo not in ("ppo", "sac"):
            raise ValueError(f"algo must be 'ppo' or 'sac', got {self.algo!r}")
        for name, lo, hi in (("learning_rate", 0.0, 1.0), ("gamma", 0.0, 1.0),
                             ("gae_lambda", 0.0, 1.0), ("clip_range", 0.0, 1.0)):
            value = getattr(self, name)
            if not (lo < value <= hi) or not np.isfinite(value):
                raise ValueError(f"{name}={value!r} is outside the allowed range ({lo}, {hi}]")
        if not (self.near_scale > 0 and np.isfinite(self.near_scale)):
            raise ValueError(f"near_scale must be > 0, got {self.near_scale!r}")
        if self.ent_coef < 0 or not np.isfinite(self.ent_coef):
            raise ValueError(f"ent_coef must be >= 0, got {self.ent_coef!r}")
        if not self.net_arch or any(int(h) < 1 for h in self.net_arch):
            raise ValueError(f"net_arch must be positive layer sizes, got {self.net_arch!r}")
        if self.resume is not None and not Path(self.resume).is_file():
            raise FileNotFoundError(f"--resume checkpoint {self.resume!r} does not exist")


    @property
    def processes(self) -> int:
        """The processes that step the environments: n_processes, or one per core."""
        return self.n_processes or min(self.n_envs, os.cpu_count() or 1)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add one ``--flag`` per ``TrainArgs`` field to ``parser``."""
    for f in dataclasses.fields(TrainArgs):
        flag = "--" + f.name.replace("_", "-")
        meta = dict(f.metadata)
        helptext = f"{meta.pop('help')} (default {f.default})"
        if f.type in ("bool", bool):
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, default=f.default,
                                help=helptext)
        elif f.name == "net_arch":
            parser.add_argument(flag, type=int, nargs="+", default=f.default, help=helptext)
        else:
            kind = {"int": int, "float": float}.get(str(f.type), str)
            parser.add_argument(flag, type=kind, default=f.default, help=helptext, **meta)


def args_from_namespace(ns: argparse.Namespace) -> TrainArgs:
    """Convert parsed flags to a validated ``TrainArgs``."""
    values = {f.name: getattr(ns, f.name) for f in dataclasses.fields(TrainArgs)}
    values["net_arch"] = tuple(values["net_arch"])
    return TrainArgs(**values)


def make_env_fn(rank: int, seed: int, env_kwargs: dict | None = None,
                env_id: str = "CrawlerReconfigure-v1"):
    """A thunk creating one training environment seeded ``seed * 1000 + rank``."""

    def _init():
        import crawler_env

        env = crawler_env.make(env_id, disable_env_checker=True, **(env_kwargs or {}))
        env.reset(seed=seed * TRAIN_SEED_STRIDE + rank)
        env.action_space.seed(seed * TRAIN_SEED_STRIDE + rank)
        return env

    return _init


def env_kwargs_of(args: TrainArgs) -> dict:
    """The env arguments a run trains with (recorded in its config.json): the reward fields
    of ``TrainArgs`` that the env takes."""
    import inspect

    from crawler_env.envs import env_class

    takes = inspect.signature(env_class(args.env).__init__).parameters
    kwargs: dict = {"action_mode": args.action_mode}
    for name in ("w_near", "near_scale", "w_success"):
        if name in takes:
            kwargs[name] = getattr(args, name)
    return kwargs


def train(args: TrainArgs) -> dict:
    """Train, save the run folder, and return a summary (steps, wall time, throughput)."""
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import CallbackList, EvalCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor, VecNormalize

    from controllers.rl_policy import vecnormalize_beside
    from crawler_env.evaluation import VALIDATION_SEED
    from crawler_env.io import atomic_open
    from crawler_env.vec_env import ShardedVecEnv

    torch.set_num_threads(args.torch_threads)
    run_dir = Path(args.run_dir)
    if run_dir.exists() and any(run_dir.iterdir()) and not (args.resume or args.overwrite):
        raise ValueError(f"run folder {str(run_dir)!r} is not empty; pass --overwrite, "
                         "--resume CHECKPOINT or another --run-dir")
    (run_dir / "checkpoints").mkdir(parents=True, exist_ok=True)

    # --- environments: training (normalised obs and reward) and validation -------------------
    env_kwargs = env_kwargs_of(args)
    fns = [make_env_fn(rank, args.seed, env_kwargs, args.env) for rank in range(args.n_envs)]
    venv = ShardedVecEnv(fns, args.processes)
    venv = VecMonitor(venv, info_keywords=("is_success",))
    eval_env = VecMonitor(DummyVecEnv([make_env_fn(0, VALIDATION_SEED, env_kwargs,
                                                    args.env)]))

    algo_cls = {"ppo": PPO, "sac": SAC}[args.algo]
    if args.resume:
        stats = vecnormalize_beside(Path(args.resume))
        venv = VecNormalize.load(str(stats), venv)
        venv.training = True
        # The resumed run takes --learning-rate (a constant schedule), e.g. to fine-tune lower.
        lr = args.learning_rate
        model = algo_cls.load(args.resume, env=venv, device="cpu",
                              custom_objects={"learning_rate": lr, "lr_schedule": lambda _: lr})
    else:
        venv = VecNormalize(venv, norm_obs=True, norm_reward=True, clip_obs=10.0,
                            gamma=args.gamma)
        lr0 = args.learning_rate
        # SB3 calls the schedule with the remaining progress, 1 at the start and 0 at the end.
        schedule = (lambda remaining: lr0 * remaining) if args.anneal_lr else lr0
        common = dict(learning_rate=schedule, gamma=args.gamma, seed=args.seed,
                      batch_size=args.batch_size, device="cpu", verbose=0,
                      policy_kwargs=dict(net_arch=list(args.net_arch),
                                         log_std_init=args.log_std_init))
        if args.algo == "ppo":
            model = PPO("MlpPolicy", venv, n_steps=args.n_steps, n_epochs=args.n_epochs,
                        gae_lambda=args.gae_lambda, clip_range=args.clip_range,
                        ent_coef=args.ent_coef, use_sde=args.use_sde, **common)
        else:
            model = SAC("MlpPolicy", venv, **common)
    eval_env = VecNormalize(eval_env, training=False, norm_reward=False, clip_obs=10.0)

    with atomic_open(run_dir / "config.json") as fh:
        json.dump({**dataclasses.asdict(args), "env_id": args.env,
                   "env_kwargs": env_kwargs,
                   "observation_size": int(venv.observation_space.shape[0]),
                   "action_size": int(venv.action_space.shape[0])}, fh, indent=2)

    # --- callbacks: evaluation on validation tasks, atomic checkpoints ------------------------
    callbacks = []
    per_env = lambda steps: max(1, steps // args.n_envs)  # noqa: E731 - SB3 counts calls
    if args.eval_freq:
        callbacks.append(EvalCallback(eval_env, n_eval_episodes=args.n_eval_episodes,
                                      eval_freq=per_env(args.eval_freq),
                                      log_path=str(run_dir), best_model_save_path=None,
                                      deterministic=True, verbose=0))
    if args.checkpoint_freq:
        callbacks.append(atomic_checkpoint(per_env(args.checkpoint_freq), run_dir / "checkpoints",
                                           name_prefix=f"{args.algo}_crawler"))

    # --- training -------------------------------------------------------------------------------
    remaining = max(0, args.total_timesteps - model.num_timesteps)
    start_steps = model.num_timesteps
    start = time.perf_counter()
    model.learn(total_timesteps=remaining, callback=CallbackList(callbacks),
                reset_num_timesteps=not args.resume, progress_bar=args.progress_bar)
    wall = time.perf_counter() - start

    # --- outputs ----------------------------------------------------------------------------------
    save_model(model, venv, run_dir)
    curve = write_learning_curve(run_dir)
    venv.close()
    eval_env.close()
    steps = model.num_timesteps - start_steps
    summary = {"run_dir": str(run_dir), "num_timesteps": int(model.num_timesteps),
               "trained_steps": int(steps), "wall_time_s": wall,
               "steps_per_second": steps / wall if wall > 0 else float("nan"),
               "learning_curve_points": curve}
    with atomic_open(run_dir / "train_summary.json") as fh:
        json.dump(summary, fh, indent=2)
    return summary


def save_model(model, venv, run_dir: Path) -> None:
    """Write ``model.zip`` and ``vecnormalize.pkl`` atomically."""
    from crawler_env.io import atomic_path

    with atomic_path(run_dir / "model.zip") as tmp:
        model.save(str(tmp))
    with atomic_path(run_dir / "vecnormalize.pkl") as tmp:
        venv.save(str(tmp))


def write_learning_curve(run_dir: Path) -> int:
    """Turn EvalCallback's ``evaluations.npz`` into ``learning_curve.csv`` and ``.png``."""
    from crawler_env.io import atomic_open, atomic_path

    npz = run_dir / "evaluations.npz"
    if not npz.is_file():
        return 0
    data = np.load(npz)
    steps = data["timesteps"]
    reward = data["results"].mean(axis=1)
    success = data["successes"].mean(axis=1) if "successes" in data and data["successes"].size \
        else np.full(len(steps), np.nan)
    with atomic_open(run_dir / "learning_curve.csv") as fh:
        fh.write("timesteps,mean_eval_return,eval_success_rate\n")
        for row in zip(steps, reward, success, strict=True):
            fh.write(f"{int(row[0])},{row[1]:.6g},{row[2]:.6g}\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(steps, reward, color="tab:blue", marker="o", ms=3)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("mean evaluation return", color="tab:blue")
    ax2 = ax.twinx()
    ax2.plot(steps, 100 * success, color="tab:green", marker="s", ms=3)
    ax2.set_ylabel("evaluation success [%]", color="tab:green")
    ax2.set_ylim(-2, 102)
    ax.set_title("RL baseline learning curve (validation tasks, deterministic policy)")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    with atomic_path(run_dir / "learning_curve.png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return len(steps)


def atomic_checkpoint(save_freq: int, save_path: Path, name_prefix: str):
    """A callback saving model and VecNormalize every ``save_freq`` calls, each atomically.

    Statistics first, then the model: a checkpoint ``.zip`` is never seen without its ``.pkl``.
    (SB3's CheckpointCallback writes in place, so a kill mid-save can corrupt the newest one.)
    """
    from stable_baselines3.common.callbacks import BaseCallback

    from crawler_env.io import atomic_path

    class AtomicCheckpoint(BaseCallback):
        def _on_step(self) -> bool:
            if self.n_calls % save_freq == 0:
                n = self.num_timesteps
                stats = save_path / f"{name_prefix}_vecnormalize_{n}_steps.pkl"
                with atomic_path(stats) as tmp:
                    self.model.get_vec_normalize_env().save(str(tmp))
                with atomic_path(save_path / f"{name_prefix}_{n}_steps.zip") as tmp:
                    self.model.save(str(tmp))
            return True

    return AtomicCheckpoint()


def checkpoints(run_dir: str | Path) -> list[tuple[int, Path]]:
    """(steps, path) of every ``*_N_steps.zip`` in ``run_dir/checkpoints``, by steps."""
    found = []
    for p in Path(run_dir, "checkpoints").glob("*_steps.zip"):
        m = re.search(r"_(\d+)_steps\.zip$", p.name)
        if m:
            found.append((int(m.group(1)), p))
    return sorted(found)


def latest_checkpoint(run_dir: str | Path) -> Path | None:
    """The checkpoint .zip with the most steps in ``run_dir/checkpoints`` (None if none)."""
    found = checkpoints(run_dir)
    return found[-1][1] if found else None
