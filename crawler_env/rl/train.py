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
import itertools
import json
import math
import os
import re
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np

from controllers.validation import check_choice, check_int, check_scalar, format_duration
from crawler_env import ENV_ID
from crawler_env.common.budget import CORES, add_bounded, format_megabytes
from crawler_env.envs import ENVS
from crawler_env.model.mismatch import RANDOMIZATIONS

GOAL_FRAMES = ("world", "robot")
"""``--goal-frame``: world (SB3's ``CombinedExtractor``, the keys flattened and joined) or robot
(``crawler_env.rl.goal_features.RobotFrameGoalExtractor``)."""

# Seeds of the training environments are ``seed * 1000 + rank``; the held-out evaluation set
# (crawler_env.runs.evaluation) draws its tasks from its own generator, EVAL_SEED.
TRAIN_SEED_STRIDE = 1000

# What a run costs on a 2-core machine (the up-front estimate, ``estimate``).
PPO_STEPS_PER_SECOND = 2500.0  # the TrainArgs defaults (`crawler bench` row 6a)
SAC_GRADIENT_STEP_S = 0.02  # one SAC gradient step, batch 256 (with HER's relabelling)
DEFAULT_ENV_STEP_S = 1 / 1200  # one step of a MuJoCo env of ours in one process
ENV_STEP_S = {
    "CrawlerStages-v1": 1 / 16,
    "CrawlerStagesResidual-v1": 1 / 16,
    "CrawlerStages-v0": 1 / 13,
    "CrawlerStagesResidual-v0": 1 / 13,
}  # one decision: a primitive of two stages
EVAL_EPISODE_S = 0.5  # one validation episode of the policy on the default env, 500 steps
EVAL_EPISODE_S_PER_STEP = EVAL_EPISODE_S / 500
EPISODE_STEPS = ENVS[ENV_ID][1]  # the registered TimeLimit of the default env (500 steps)
LEARNER_BYTES = 400e6  # the learner's process: torch, SB3, MuJoCo, the model and its shard
WORKER_BYTES = 380e6  # a worker process (300 MB) and the forkserver's share (80 MB)
ENV_BYTES = 6e6  # one environment (model, data, renderer-free)
ROLLOUT_BYTES_PER_STEP = 2 * 196  # PPO's rollout buffer (float32) and its flattened copy
REPLAY_BYTES_PER_TRANSITION = 640.0  # SAC's replay buffer (float64 observations)
CHECKPOINT_BYTES_PER_PARAM = 12  # weights and Adam's two moments, float32
MAX_ROLLOUT = 2**20
"""Most samples of a PPO rollout, n_steps x n_envs (about 400 MB of buffer)."""
MAX_CHECKPOINTS = 10_000
MAX_CHECKPOINT_DISK = 20e9
"""Most bytes of checkpoints one run may write (estimated from the network's size)."""
MAX_LAYER = 1024
MAX_LAYERS = 8
MAX_SEED = (2**32 - 1) // TRAIN_SEED_STRIDE - 256  # seed * 1000 + rank stays below 2**32


def _stored_timesteps(model_zip: Path) -> int:
    """``num_timesteps`` of a Stable-Baselines3 model file (its ``data`` entry); 0 if unreadable."""
    import json
    import zipfile

    try:
        with zipfile.ZipFile(model_zip) as z:
            return int(json.loads(z.read("data"))["num_timesteps"])
    except (OSError, KeyError, ValueError, TypeError, zipfile.BadZipFile):
        return 0


def _arg(
    default,
    help: str,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    **kw,
):
    """A field with its help and, for numbers, its allowed range (checked and shown)."""
    bounds = {} if lo is None and hi is None else {"bounds": (lo, hi, lo_open)}
    return field(default=default, metadata={"help": help, **bounds, **kw})


@dataclass
class TrainArgs:
    """Hyper-parameters and run settings (every field is a ``--flag``, with its range).

    The bounds keep one run within a 24 GB, 2-core machine: memory grows with ``n_envs``
    (6 MB each), ``n_processes`` (300 MB each), the rollout ``n_steps`` x ``n_envs`` (<= 2^20,
    400 MB) and the network (<= 8 layers of <= 1024); time with ``total_timesteps`` (<= 1e9,
    4.6 days at 2,500 steps/s); disk with the checkpoints (<= 10,000 and 20 GB). Evaluation may
    cost at most as many steps as training (``eval_freq`` >= 500 x ``n_eval_episodes``).
    ``estimate`` says what a run will take.
    """

    algo: str = _arg("ppo", "algorithm: ppo or sac", choices=("ppo", "sac"))
    env: str = _arg(
        "CrawlerReconfigure-v1",
        "environment id (CrawlerReconfigure-v1, CrawlerLocomotion-v0, CrawlerGoal-v0, ...)",
    )
    total_timesteps: int = _arg(
        10_000_000, "environment steps to train for, in total", lo=1, hi=1_000_000_000
    )
    n_envs: int = _arg(
        16,
        "parallel environments (more than the cores amortises the learner's "
        "per-step work and the pipes), about 6 MB each",
        lo=1,
        hi=256,
    )
    n_processes: int = _arg(
        0,
        "processes stepping the environments, each its share in "
        "sequence, the learner's one of them (ShardedVecEnv); 0 = one "
        "per CPU core (at most n_envs); 1 = all in the learner's "
        "process; about 300 MB each",
        lo=0,
        hi=16,
    )
    seed: int = _arg(
        1,
        "seed of the model and of the training environments (seed * 1000 + rank)",
        lo=0,
        hi=MAX_SEED,
    )
    run_dir: str = _arg(
        "runs/ppo",
        "output folder (created; an existing run is refused unless --resume or --overwrite)",
    )
    resume: str | None = _arg(None, "checkpoint .zip to continue from (with its vecnormalize .pkl)")
    overwrite: bool = _arg(False, "allow writing into an existing run folder")
    n_steps: int = _arg(
        256,
        f"PPO: steps per environment per rollout (n_steps x n_envs <= {MAX_ROLLOUT})",
        lo=1,
        hi=65536,
    )
    batch_size: int = _arg(512, "minibatch size", lo=2, hi=65536)
    n_epochs: int = _arg(5, "PPO: epochs per rollout", lo=1, hi=100)
    learning_rate: float = _arg(
        3e-4, "Adam learning rate (the initial one with --anneal-lr)", lo=0.0, hi=1.0, lo_open=True
    )
    anneal_lr: bool = _arg(
        True,
        "decay the learning rate linearly to 0 over total_timesteps, "
        "as CleanRL's PPO (a resumed run takes --learning-rate constant)",
    )
    gamma: float = _arg(0.99, "discount factor", lo=0.0, hi=1.0, lo_open=True)
    gae_lambda: float = _arg(0.95, "PPO: GAE lambda", lo=0.0, hi=1.0, lo_open=True)
    clip_range: float = _arg(0.2, "PPO: clip range", lo=0.0, hi=1.0, lo_open=True)
    ent_coef: float = _arg(0.0, "PPO: entropy coefficient", lo=0.0, hi=1.0)
    net_arch: tuple[int, ...] = _arg(
        (128, 128),
        f"hidden layer sizes of policy and value nets, 1 to {MAX_LAYERS} layers",
        lo=1,
        hi=MAX_LAYER,
    )
    log_std_init: float = _arg(
        -1.0,
        "initial log std of the Gaussian policy: small, because "
        "white-noise setpoints at 50 Hz make the fixed supports "
        "slip",
        lo=-20.0,
        hi=2.0,
    )
    use_sde: bool = _arg(
        False,
        "state-dependent exploration (gSDE), smooth in time: PPO's noise drawn once per "
        "rollout, SAC's once per --train-freq vector steps",
    )
    action_mode: str = _arg(
        "delta",
        "env action mode: delta (rate-limited setpoints, smooth) or absolute",
        choices=("delta", "absolute"),
    )
    w_near: float = _arg(
        0.1, "CrawlerReconfigure: weight of the near-target tolerance term per step", lo=0.0, hi=1e6
    )
    near_scale: float = _arg(
        0.05,
        "CrawlerReconfigure: width of the near-target tolerance "
        "term (E at which it falls to 1/e; smaller asks for precision)",
        lo=0.0,
        hi=100.0,
        lo_open=True,
    )
    w_success: float = _arg(
        100.0,
        "env reward: bonus on success (above what hovering near the target could collect)",
        lo=0.0,
        hi=1e6,
    )
    goal_spread: float = _arg(
        1.0,
        "CrawlerGoal: share of the goal distribution drawn (a "
        "curriculum: distance, bearing and heading scaled)",
        lo=0.0,
        hi=1.0,
        lo_open=True,
    )
    reward_type: str = _arg(
        "sparse",
        "CrawlerGoalDict: the goal-conditioned reward, sparse (0 on success, else -1) or dense "
        "(minus the distance in goal space)",
        choices=("sparse", "dense"),
    )
    her_goals: int = _arg(
        4,
        "SAC on a goal-conditioned Dict env (CrawlerGoalDict): goals relabelled per stored "
        "transition by hindsight experience replay ('future' strategy); 0 = no relabelling",
        lo=0,
        hi=16,
    )
    goal_frame: str = _arg(
        "world",
        "CrawlerGoalDict: the frame the policy sees the goal in: world (the keys flattened, "
        "as the replay buffer holds them) or robot (the offset and heading error in the "
        "robot's frame, crawler_env.rl.goal_features)",
        choices=GOAL_FRAMES,
    )
    sac_ent_coef: str = _arg(
        "auto",
        "SAC: the entropy coefficient, a number, 'auto' (learned, from 1) or 'auto_X' (learned, "
        "from X; small keeps a residual policy near the chooser it corrects)",
    )
    gradient_steps: int = _arg(
        1, "SAC: gradient steps per vector step (of n_envs transitions)", lo=1, hi=64
    )
    train_freq: int = _arg(
        1,
        "SAC: vector steps collected between gradient phases (each of train_freq x "
        "gradient_steps steps; with --use-sde, the span one exploration noise lasts)",
        lo=1,
        hi=1000,
    )
    buffer_size: int = _arg(
        1_000_000, "SAC: transitions the replay buffer holds", lo=1000, hi=10_000_000
    )
    frame_skip: int = _arg(
        0,
        "physics steps per env step (the control period = frame_skip x 2 ms); 0 = the env's "
        "default (10: 50 Hz). Longer periods shorten the horizon that credit has to cross "
        "(CrawlerGoalDict: 60 s is 3,000 steps at 50 Hz, 600 at 10 Hz)",
        lo=0,
        hi=1000,
    )
    demonstrations: int = _arg(
        0,
        "SAC: episodes of the env's demonstrator (CrawlerStages-v1: goto's rules with "
        "backward crawling, stage_env.ScriptedChooser) stored in the replay buffer before "
        "training; 0 = none",
        lo=0,
        hi=10_000,
    )
    stage_rewards: str = _arg(
        "",
        "CrawlerStages: the reward's weights as KEY=VALUE,... (fields of "
        "crawler_env.control.stage_env.StageRewards, e.g. w_time=0.3,slip_free_rel=0.006); "
        "empty: the env's defaults",
    )
    residual_reach: float = _arg(
        0.0,
        "CrawlerStagesResidual*: the correction's reach, a share of stage_env.RESIDUAL_SCALE "
        "(below 0.5 the policy tunes the chooser's parameters and cannot change its "
        "primitive); 0 = the env's (1)",
        lo=0.0,
        hi=1.0,
    )
    switch_from: str = _arg(
        "",
        "CrawlerReconfigure: the modes the pads rest in before each episode, comma-separated "
        "(e.g. free,fixed,fixed,free: the stage before the maneuver), so that with pads that "
        "take time to switch (--randomize switching) the maneuver starts with them switching; "
        "empty: the maneuver's own modes",
    )
    eval_freq: int = _arg(
        200_000,
        "environment steps between evaluations (0 = none; else at "
        f"least {EPISODE_STEPS} x n_eval_episodes)",
        lo=0,
        hi=1_000_000_000,
    )
    n_eval_episodes: int = _arg(20, "episodes per evaluation (validation tasks)", lo=1, hi=1000)
    checkpoint_freq: int = _arg(
        200_000,
        "environment steps between checkpoints (0 = none; at "
        f"most {MAX_CHECKPOINTS} and "
        f"{MAX_CHECKPOINT_DISK / 1e9:.0f} GB of them)",
        lo=0,
        hi=1_000_000_000,
    )
    progress_bar: bool = _arg(True, "show a progress bar")
    torch_threads: int = _arg(
        1, "torch CPU threads in the learner (workers use 1 each)", lo=1, hi=CORES
    )
    randomize: str = _arg(
        "none",
        "domain randomisation of the training environments, by name "
        "(crawler_env.model.mismatch.RANDOMIZATIONS): each episode's "
        "plant drawn from its ranges, which config.json records; the "
        "validation tasks stay on the nominal plant",
        choices=tuple(RANDOMIZATIONS),
    )

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if "bounds" in f.metadata and f.name != "net_arch":
                lo, hi, lo_open = f.metadata["bounds"]
                if f.type in ("int", int):
                    check_int(f.name, getattr(self, f.name), lo, hi)
                else:
                    check_scalar(f.name, getattr(self, f.name), lo, hi, lo_open=lo_open)
        from crawler_env.envs import ENVS, LEGACY

        check_choice("env", self.env, sorted([*ENVS, *LEGACY]))
        check_choice("algo", self.algo, ("ppo", "sac"))
        check_choice("reward_type", self.reward_type, ("sparse", "dense"))
        if not re.fullmatch(r"auto(_\d*\.?\d+(e-?\d+)?)?|\d*\.?\d+(e-?\d+)?", self.sac_ent_coef):
            raise ValueError(
                f"sac_ent_coef={self.sac_ent_coef!r} must be a number, 'auto' or 'auto_X'"
            )
        check_choice("action_mode", self.action_mode, ("delta", "absolute"))
        check_choice("goal_frame", self.goal_frame, GOAL_FRAMES)
        if self.goal_frame == "robot":
            from crawler_env.envs import env_class
            from crawler_env.envs.goal import CrawlerGoalDictEnv

            if not issubclass(env_class(self.env), CrawlerGoalDictEnv):
                raise ValueError(
                    f"goal_frame='robot' needs a CrawlerGoalDict env, got env={self.env!r}"
                )
        check_choice("randomize", self.randomize, list(RANDOMIZATIONS))
        if self.stage_rewards:
            stage_rewards_of(self.stage_rewards, self.env)
        if self.residual_reach:
            env_kwargs_of(self)  # the env takes it
        if self.switch_from:
            from controllers.gait.stages import parse_modes

            parse_modes(tuple(m.strip() for m in self.switch_from.split(",")))
        check_int(
            "n_processes",
            self.n_processes,
            0,
            min(self.n_envs, 16),
            note=f"at most n_envs={self.n_envs}",
        )
        if not isinstance(self.net_arch, tuple | list):
            raise ValueError(f"net_arch must be a sequence of layer sizes, got {self.net_arch!r}")
        check_int(
            "len(net_arch)",
            len(self.net_arch),
            1,
            MAX_LAYERS,
            note="hidden layers of policy and value nets",
        )
        for i, size in enumerate(self.net_arch):
            check_int(f"net_arch[{i}]", size, 1, MAX_LAYER)
        if self.algo == "ppo":
            check_int(
                "n_steps x n_envs",
                self.n_steps * self.n_envs,
                2,
                MAX_ROLLOUT,
                note=f"the rollout buffer, about {ROLLOUT_BYTES_PER_STEP} bytes a sample",
            )
        if self.eval_freq:
            check_int(
                "eval_freq",
                self.eval_freq,
                self.episode_steps * self.n_eval_episodes,
                1_000_000_000,
                note=f"0 = none; n_eval_episodes={self.n_eval_episodes} "
                f"episodes of up to {self.episode_steps} steps may cost at most what "
                "they follow",
            )
        if self.checkpoint_freq:
            count = check_int(
                "checkpoints (total_timesteps / checkpoint_freq)",
                self.total_timesteps // self.checkpoint_freq,
                0,
                MAX_CHECKPOINTS,
            )
            disk = self.checkpoints_bytes
            check_scalar(
                "checkpoint disk [bytes]",
                disk,
                0.0,
                MAX_CHECKPOINT_DISK,
                note=f"{count} checkpoints of {format_megabytes(disk / max(1, count))}",
            )
        if self.resume is not None and not Path(self.resume).is_file():
            raise FileNotFoundError(f"--resume checkpoint {self.resume!r} does not exist")

    @property
    def processes(self) -> int:
        """The processes that step the environments: n_processes, or one per core."""
        return self.n_processes or min(self.n_envs, os.cpu_count() or 1)

    @property
    def steps_done(self) -> int:
        """The steps of the ``resume`` checkpoint (its name's N in ``*_<N>_steps.zip``, else
        the ``num_timesteps`` it stores; 0 when neither says or without one)."""
        if self.resume is None:
            return 0
        m = re.search(r"_(\d+)_steps\.zip$", str(self.resume))
        return int(m.group(1)) if m else _stored_timesteps(Path(self.resume))

    @property
    def steps_to_train(self) -> int:
        """``total_timesteps`` less ``steps_done``."""
        return max(0, self.total_timesteps - self.steps_done)

    @property
    def episode_steps(self) -> int:
        """The TimeLimit of ``env`` (its longest episode): the registered one, or the one
        ``frame_skip`` gives."""
        import gymnasium as gym

        from crawler_env.envs import ENVS, LEGACY, env_class

        registered = ENVS[LEGACY[self.env][0] if self.env in LEGACY else self.env][1]
        if not self.frame_skip:
            return registered
        kwargs = {**gym.spec(self.env).kwargs, "frame_skip": self.frame_skip}
        return env_class(self.env).time_limit_steps(**kwargs) or registered

    @property
    def parameters(self) -> int:
        """Parameters of the policy and value networks, bounded above for every env (at most
        40 observations and 9 actions)."""
        observations, actions = 40, 9
        sizes = [observations, *self.net_arch]
        hidden = sum((a + 1) * b for a, b in itertools.pairwise(sizes))
        return 2 * hidden + (self.net_arch[-1] + 1) * actions + (self.net_arch[-1] + 1) + actions

    @property
    def checkpoints_bytes(self) -> float:
        """Estimated disk of the run's checkpoints [bytes]."""
        if not self.checkpoint_freq:
            return 0.0
        each = CHECKPOINT_BYTES_PER_PARAM * self.parameters + 20e3  # + VecNormalize, zip
        return each * (self.total_timesteps // self.checkpoint_freq)


def env_step_seconds(args: TrainArgs, default_s: float = DEFAULT_ENV_STEP_S) -> float:
    """One env step's cost in one process: ``ENV_STEP_S``'s, or ``default_s`` at the default
    10 physics steps per env step, scaled by ``frame_skip``."""
    if args.env in ENV_STEP_S:
        return ENV_STEP_S[args.env]
    return default_s * (args.frame_skip or 10) / 10


def steps_per_second(args: TrainArgs) -> float:
    """Training throughput measured on 2 cores with the default network: PPO's, or SAC's
    from the cost of an env step (``ENV_STEP_S``, per process) and of a gradient step."""
    env_step_s = env_step_seconds(args)
    if args.algo == "ppo" and args.env not in ENV_STEP_S:
        return PPO_STEPS_PER_SECOND
    per_vector_step = args.n_envs * env_step_s / args.processes + args.gradient_steps * (
        SAC_GRADIENT_STEP_S if args.algo == "sac" else 0.0
    )
    return args.n_envs / per_vector_step


def estimate(args: TrainArgs) -> dict[str, float]:
    """What the run will take: ``train_s`` and ``eval_s`` [s], ``memory_bytes`` (all
    processes), ``checkpoints`` and ``disk_bytes``, from the rates measured on 2 cores."""
    steps = args.steps_to_train
    evaluations = steps // args.eval_freq if args.eval_freq else 0
    envs_per_process = math.ceil(args.n_envs / args.processes)
    memory = (
        LEARNER_BYTES
        + (args.processes - 1) * WORKER_BYTES
        + args.processes * envs_per_process * ENV_BYTES
        + 16 * args.parameters
        + (
            ROLLOUT_BYTES_PER_STEP * args.n_steps * args.n_envs
            if args.algo == "ppo"
            else REPLAY_BYTES_PER_TRANSITION * args.buffer_size
        )
    )
    return {
        "train_s": steps / steps_per_second(args),
        "eval_s": evaluations
        * args.n_eval_episodes
        * args.episode_steps
        * env_step_seconds(args, EVAL_EPISODE_S_PER_STEP),  # at most: every episode whole
        "evaluations": evaluations,
        "memory_bytes": memory,
        "checkpoints": steps // args.checkpoint_freq if args.checkpoint_freq else 0,
        "disk_bytes": args.checkpoints_bytes,
    }


def describe_estimate(args: TrainArgs) -> str:
    """The up-front line of ``crawler train``."""
    e = estimate(args)
    text = (
        f"{args.steps_to_train:,} steps of {args.algo.upper()} in {args.n_envs} envs "
        f"({args.processes} processes): about {format_duration(e['train_s'])} at "
        f"~{steps_per_second(args):,.0f} steps/s (2 cores, default network)"
    )
    if e["evaluations"]:
        text += (
            f" + up to {format_duration(e['eval_s'])} for {e['evaluations']:,} evaluations of "
            f"{args.n_eval_episodes} episodes"
        )
    text += f"; memory about {format_megabytes(e['memory_bytes'])}"
    if e["checkpoints"]:
        text += (
            f"; {e['checkpoints']:,} checkpoints, about {format_megabytes(e['disk_bytes'])} "
            f"in {Path(args.run_dir) / 'checkpoints'}"
        )
    return text + "; Ctrl-C stops and keeps the checkpoints"


def add_arguments(
    parser: argparse.ArgumentParser,
    names: Sequence[str] | None = None,
    defaults: dict[str, Any] | None = None,
) -> None:
    """Add one ``--flag`` per ``TrainArgs`` field (or per field of ``names``) to ``parser``,
    with its range; ``defaults`` replaces the fields' defaults."""
    for f in dataclasses.fields(TrainArgs):
        if names is not None and f.name not in names:
            continue
        flag = "--" + f.name.replace("_", "-")
        meta = dict(f.metadata)
        default = (defaults or {}).get(f.name, f.default)
        helptext = f"{meta.pop('help')} (default {default})"
        bounds = meta.pop("bounds", None)
        if f.type in ("bool", bool):
            parser.add_argument(
                flag, action=argparse.BooleanOptionalAction, default=default, help=helptext
            )
        elif bounds is not None:
            lo, hi, lo_open = bounds
            kind: type = int if f.type in ("int", "tuple[int, ...]") else float
            nargs: dict[str, Any] = {"nargs": "+"} if f.name == "net_arch" else {}
            add_bounded(
                parser,
                flag,
                type=kind,
                lo=lo,
                hi=hi,
                lo_open=lo_open,
                default=default,
                help=helptext,
                **nargs,
                **meta,
            )
        else:
            kind = {"int": int, "float": float}.get(str(f.type), str)
            parser.add_argument(flag, type=kind, default=default, help=helptext, **meta)


def args_from_namespace(ns: argparse.Namespace) -> TrainArgs:
    """Convert parsed flags to a validated ``TrainArgs``."""
    values = {f.name: getattr(ns, f.name) for f in dataclasses.fields(TrainArgs)}
    values["net_arch"] = tuple(values["net_arch"])
    return TrainArgs(**values)


def make_env_fn(
    rank: int, seed: int, env_kwargs: dict | None = None, env_id: str = "CrawlerReconfigure-v1"
):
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
    if args.frame_skip:
        kwargs["frame_skip"] = args.frame_skip
    for name in ("w_near", "near_scale", "w_success", "goal_spread", "reward_type"):
        if name in takes:
            kwargs[name] = getattr(args, name)
    config = getattr(env_class(args.env), "CONFIG", None)
    if args.stage_rewards:
        kwargs.update(stage_rewards_of(args.stage_rewards, args.env))
    if args.residual_reach:
        import gymnasium

        import crawler_env  # noqa: F401  (registers the ids)

        if not gymnasium.spec(args.env).kwargs.get("residual", False):
            raise ValueError(
                f"--residual-reach applies to the residual stage envs, not to {args.env}"
            )
        kwargs["residual_reach"] = args.residual_reach
    if args.switch_from:
        if config is None or "switch_from_modes" not in {
            f.name for f in dataclasses.fields(config)
        }:
            raise ValueError(f"--switch-from applies to CrawlerReconfigure, not to {args.env}")
        kwargs["switch_from_modes"] = tuple(m.strip() for m in args.switch_from.split(","))
    return kwargs


def stage_rewards_of(text: str, env: str) -> dict[str, float]:
    """``--stage-rewards`` (KEY=VALUE,...) as the stage env's keyword arguments, checked: a
    stage env, known keys, numbers within ``StageRewards``' ranges."""
    from crawler_env.control.stage_env import STAGE_REWARD_FIELDS, CrawlerStagesEnv, StageRewards
    from crawler_env.envs import env_class

    if not issubclass(env_class(env), CrawlerStagesEnv):
        raise ValueError(f"--stage-rewards applies to the CrawlerStages envs, not to {env}")
    out: dict[str, float] = {}
    for item in text.split(","):
        key, sep, value = (part.strip() for part in item.partition("="))
        if not sep or key not in STAGE_REWARD_FIELDS:
            raise ValueError(
                f"--stage-rewards: {item.strip()!r} is not KEY=VALUE with KEY one of "
                f"{list(STAGE_REWARD_FIELDS)}"
            )
        try:
            out[key] = float(value)
        except ValueError:
            raise ValueError(f"--stage-rewards: {key}={value!r} is not a number") from None
    StageRewards(**out)  # the ranges
    return out


def robot_params_of(env_kwargs: dict) -> dict:
    """The plant's ``RobotParams`` a run trains on, as a JSON object (its config.json)."""
    from crawler_env.model.params import RobotParams, params_to_dict

    return params_to_dict(env_kwargs.get("robot_params") or RobotParams())


class TrainingInterrupted(KeyboardInterrupt):
    """Ctrl-C during ``train``: the run folder has no ``model.zip`` of this run; its complete
    checkpoints stay (``checkpoint``, the latest, or None)."""

    def __init__(self, num_timesteps: int, checkpoint: Path | None) -> None:
        where = (
            f"the last complete checkpoint is {checkpoint} (continue with --resume {checkpoint})"
            if checkpoint is not None
            else "no checkpoint was written yet"
        )
        super().__init__(f"stopped at {num_timesteps:,} steps; model.zip not written; {where}")
        self.num_timesteps, self.checkpoint = num_timesteps, checkpoint


def _model_and_normalized_env(args: TrainArgs, venv):
    """The model to train (``args.resume``'s, or a new PPO or SAC) and the training env
    wrapped in its ``VecNormalize`` (the resumed run's statistics, or new ones)."""
    import gymnasium as gym
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.vec_env import VecNormalize

    from crawler_env.control.rl_policy import vecnormalize_beside

    if args.resume:
        stats = vecnormalize_beside(Path(args.resume))
        venv = VecNormalize.load(str(stats), venv)
        venv.training = True
        # The resumed run takes --learning-rate (a constant schedule), e.g. to fine-tune.
        lr = args.learning_rate
        algos: dict[str, type[PPO] | type[SAC]] = {"ppo": PPO, "sac": SAC}
        algo_cls = algos[args.algo]
        model = algo_cls.load(
            args.resume,
            env=venv,
            device="cpu",
            custom_objects={"learning_rate": lr, "lr_schedule": lambda _: lr},
        )
        if isinstance(model, SAC):
            # a checkpoint holds no replay buffer: learning resumes once every env's first
            # episode of the resumed run has ended (HER samples whole episodes only) and a
            # batch is there to sample
            model.learning_starts = model.num_timesteps + max(
                args.episode_steps * args.n_envs if hindsight(args, venv.observation_space) else 0,
                args.batch_size,
            )
        return model, venv
    her = hindsight(args, venv.observation_space)
    venv = VecNormalize(
        venv,
        norm_obs=True,
        norm_reward=not her,  # relabelled rewards are recomputed from the goals, unscaled
        clip_obs=10.0,
        gamma=args.gamma,
        norm_obs_keys=normalized_keys(venv.observation_space),
    )
    lr0 = args.learning_rate
    # SB3 calls the schedule with the remaining progress, 1 at the start, 0 at the end.
    schedule = (lambda remaining: lr0 * remaining) if args.anneal_lr else lr0
    common: dict[str, Any] = dict(
        learning_rate=schedule,
        gamma=args.gamma,
        seed=args.seed,
        batch_size=args.batch_size,
        device="cpu",
        verbose=0,
        policy_kwargs=policy_kwargs(args),
    )
    if args.algo == "ppo":
        return PPO(
            policy_name(venv.observation_space),
            venv,
            n_steps=args.n_steps,
            n_epochs=args.n_epochs,
            gae_lambda=args.gae_lambda,
            clip_range=args.clip_range,
            ent_coef=args.ent_coef,
            use_sde=args.use_sde,
            **common,
        ), venv
    her_kwargs: dict[str, Any] = {}
    if her:
        from stable_baselines3 import HerReplayBuffer

        her_kwargs = dict(
            # HER samples from finished episodes only: every env's first one ends by then
            learning_starts=args.episode_steps * args.n_envs,
            replay_buffer_class=HerReplayBuffer,
            replay_buffer_kwargs=dict(
                n_sampled_goal=args.her_goals, goal_selection_strategy="future"
            ),
        )
    zero_start = bool(gym.spec(args.env).kwargs.get("residual", False))
    ent_coef: str | float = (
        args.sac_ent_coef if args.sac_ent_coef.startswith("auto") else float(args.sac_ent_coef)
    )
    model = SAC(
        policy_name(venv.observation_space),
        venv,
        ent_coef=ent_coef,
        gradient_steps=args.gradient_steps * args.train_freq,
        train_freq=args.train_freq,
        use_sde=args.use_sde,
        buffer_size=args.buffer_size,
        **her_kwargs,
        **common,
    )
    if zero_start:  # a residual policy starts at no correction (its mean's last layer at 0)
        import torch

        mu = cast(torch.nn.Linear, model.actor.mu)
        with torch.no_grad():
            mu.weight.zero_()
            mu.bias.zero_()
    return model, venv


def policy_kwargs(args: TrainArgs) -> dict[str, Any]:
    """The policy's network: ``net_arch`` and ``log_std_init``, and with ``goal_frame="robot"``
    the features extractor that puts the goal in the robot's frame."""
    kwargs: dict[str, Any] = dict(net_arch=list(args.net_arch), log_std_init=args.log_std_init)
    if args.goal_frame == "robot":
        from crawler_env.rl.goal_features import RobotFrameGoalExtractor

        kwargs["features_extractor_class"] = RobotFrameGoalExtractor
    return kwargs


def goal_conditioned(space: Any) -> bool:
    """True for a goal-conditioned ``Dict`` observation (``observation``, ``achieved_goal``,
    ``desired_goal``: the Gymnasium-Robotics convention)."""
    from gymnasium import spaces

    return isinstance(space, spaces.Dict) and {"achieved_goal", "desired_goal"} <= set(space)


def hindsight(args: TrainArgs, space: Any) -> bool:
    """Whether the run relabels goals (SAC, ``her_goals`` > 0, a goal-conditioned env)."""
    return args.algo == "sac" and args.her_goals > 0 and goal_conditioned(space)


def policy_name(space: Any) -> str:
    """SB3's policy for the observation space: ``MultiInputPolicy`` for a ``Dict``."""
    from gymnasium import spaces

    return "MultiInputPolicy" if isinstance(space, spaces.Dict) else "MlpPolicy"


def normalized_keys(space: Any) -> list[str] | None:
    """The keys of a ``Dict`` observation ``VecNormalize`` scales: ``observation`` alone in a
    goal-conditioned one (the goals stay in their units, so that relabelling and
    ``compute_reward`` see what the env sees); None (all) otherwise."""
    return ["observation"] if goal_conditioned(space) else None


def observation_sizes(space: Any) -> int | dict[str, int]:
    """The observation's size (a ``Dict``'s: per key), as config.json records it."""
    from gymnasium import spaces

    if isinstance(space, spaces.Dict):
        return {key: int(np.prod(sub.shape or (1,))) for key, sub in space.spaces.items()}
    return int(np.prod(space.shape or (1,)))


def _callbacks(args: TrainArgs, eval_env, run_dir: Path) -> tuple[list, Any]:
    """Evaluation on the validation tasks, atomic checkpoints and the progress bar (the last
    also returned, to be closed on Ctrl-C)."""
    from stable_baselines3.common.callbacks import EvalCallback, ProgressBarCallback

    callbacks: list = []
    bar = None
    per_env = lambda steps: max(1, steps // args.n_envs)  # noqa: E731 - SB3 counts calls
    if args.eval_freq:
        # EvalCallback rewrites its .npz in place; it writes a hidden one, published whole.
        evaluate = EvalCallback(
            eval_env,
            n_eval_episodes=args.n_eval_episodes,
            eval_freq=per_env(args.eval_freq),
            log_path=str(run_dir / _EVAL_DIR),
            best_model_save_path=None,
            deterministic=True,
            verbose=0,
            callback_after_eval=_publish_evaluations(run_dir),
        )
        if args.resume:
            continue_evaluations(evaluate, run_dir / "evaluations.npz", args.steps_done)
        callbacks.append(evaluate)
    if args.checkpoint_freq:
        callbacks.append(
            atomic_checkpoint(
                per_env(args.checkpoint_freq),
                run_dir / "checkpoints",
                name_prefix=f"{args.algo}_crawler",
            )
        )
    if args.progress_bar:
        bar = ProgressBarCallback()
        callbacks.append(bar)
    return callbacks, bar


def train(args: TrainArgs) -> dict:
    """Train, save the run folder, and return a summary (steps, wall time, throughput).

    Ctrl-C stops within a second: the environment workers are terminated, no ``model.zip``,
    ``vecnormalize.pkl`` or learning curve is written, and ``TrainingInterrupted`` names the
    last complete checkpoint.
    """
    import torch
    from stable_baselines3.common.callbacks import CallbackList, ProgressBarCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecMonitor, VecNormalize

    from crawler_env.common.io import atomic_open
    from crawler_env.rl.vec_env import ShardedVecEnv
    from crawler_env.runs.evaluation import VALIDATION_SEED

    torch.set_num_threads(args.torch_threads)
    run_dir = Path(args.run_dir)
    if run_dir.exists() and any(run_dir.iterdir()) and not (args.resume or args.overwrite):
        raise ValueError(
            f"run folder {str(run_dir)!r} is not empty; pass --overwrite, "
            "--resume CHECKPOINT or another --run-dir"
        )
    (run_dir / "checkpoints").mkdir(parents=True, exist_ok=True)
    sharded: ShardedVecEnv | None = None
    bar: ProgressBarCallback | None = None
    model = None
    try:
        # --- environments: training (normalised obs and reward) and validation ---------------
        env_kwargs = env_kwargs_of(args)
        ranges = RANDOMIZATIONS[args.randomize]
        train_kwargs = env_kwargs if ranges is None else {**env_kwargs, "randomize": ranges}
        fns = [make_env_fn(rank, args.seed, train_kwargs, args.env) for rank in range(args.n_envs)]
        sharded = ShardedVecEnv(fns, args.processes)
        venv = VecMonitor(sharded, info_keywords=("is_success",))
        eval_env: VecEnv = VecMonitor(
            DummyVecEnv([make_env_fn(0, VALIDATION_SEED, env_kwargs, args.env)])
        )

        model, venv = _model_and_normalized_env(args, venv)
        eval_env = VecNormalize(
            eval_env,
            training=False,
            norm_reward=False,
            clip_obs=10.0,
            norm_obs_keys=normalized_keys(eval_env.observation_space),
        )

        with atomic_open(run_dir / "config.json") as fh:
            json.dump(
                {
                    **dataclasses.asdict(args),
                    "env_id": args.env,
                    "env_kwargs": env_kwargs,
                    "robot_params": robot_params_of(env_kwargs),
                    "randomize_ranges": None if ranges is None else dataclasses.asdict(ranges),
                    "observation_size": observation_sizes(venv.observation_space),
                    "action_size": int(venv.action_space.shape[0]),
                },
                fh,
                indent=2,
            )

        if args.demonstrations:
            store_demonstrations(model, venv, args)
        callbacks, bar = _callbacks(args, eval_env, run_dir)

        # --- training ---------------------------------------------------------------------------
        remaining = max(0, args.total_timesteps - model.num_timesteps)
        start_steps = model.num_timesteps
        start = time.perf_counter()
        model.learn(
            total_timesteps=remaining,
            callback=CallbackList(callbacks),
            reset_num_timesteps=not args.resume,
        )
        wall = time.perf_counter() - start
    except KeyboardInterrupt:
        if bar is not None and getattr(bar, "pbar", None) is not None:
            bar.pbar.close()
        if sharded is not None:
            sharded.terminate()
        _remove_hidden_evaluations(run_dir)
        steps = 0 if model is None else int(model.num_timesteps)
        raise TrainingInterrupted(steps, latest_checkpoint(run_dir)) from None
    _remove_hidden_evaluations(run_dir)

    # --- outputs ----------------------------------------------------------------------------------
    save_model(model, venv, run_dir)
    curve = write_learning_curve(run_dir)
    venv.close()
    eval_env.close()
    steps = model.num_timesteps - start_steps
    summary = {
        "run_dir": str(run_dir),
        "num_timesteps": int(model.num_timesteps),
        "trained_steps": int(steps),
        "wall_time_s": wall,
        "steps_per_second": steps / wall if wall > 0 else float("nan"),
        "learning_curve_points": curve,
    }
    with atomic_open(run_dir / "train_summary.json") as fh:
        json.dump(summary, fh, indent=2)
    return summary


def store_demonstrations(model, venv, args: TrainArgs) -> int:
    """Run ``args.demonstrations`` episodes of the env's demonstrator in the training envs
    and store their transitions in SAC's replay buffer (unnormalised, as SB3 stores its own;
    the ``VecNormalize`` statistics learn from them too). Returns the transitions stored."""
    from crawler_env.envs import env_class

    demonstrator = getattr(env_class(args.env), "demonstrator", None)
    if demonstrator is None or args.algo != "sac":
        raise ValueError(
            f"--demonstrations applies to SAC on an env with a demonstrator "
            f"(CrawlerStages-v1), not to {args.algo} on {args.env}"
        )
    chooser = demonstrator(**env_kwargs_of(args))
    venv.reset()
    obs = venv.get_original_obs()
    episodes = stored = 0
    while episodes < args.demonstrations:
        actions, _ = chooser.predict(obs)
        _, _, dones, infos = venv.step(actions)
        new_obs, rewards = venv.get_original_obs(), venv.get_original_reward()
        next_obs = new_obs.copy()
        for i, done in enumerate(dones):
            if done and infos[i].get("terminal_observation") is not None:
                next_obs[i] = venv.unnormalize_obs(infos[i]["terminal_observation"])
        model.replay_buffer.add(obs, next_obs, actions, rewards, dones, infos)
        stored += len(dones)
        episodes += int(np.sum(dones))
        obs = new_obs
    return stored


def continue_evaluations(callback, npz: Path, up_to_steps: int) -> int:
    """Give a resumed run's ``EvalCallback`` the evaluations of the run it continues (those
    of ``npz`` at most ``up_to_steps``), so that its learning curve goes on from them.
    Returns how many it took over."""
    if not npz.is_file():
        return 0
    data = np.load(npz)
    keep = data["timesteps"] <= up_to_steps
    callback.evaluations_timesteps = [int(t) for t in data["timesteps"][keep]]
    callback.evaluations_results = [list(r) for r in data["results"][keep]]
    callback.evaluations_length = [list(n) for n in data["ep_lengths"][keep]]
    if "successes" in data and len(data["successes"]) == len(keep):
        callback.evaluations_successes = [list(x) for x in data["successes"][keep]]
    return int(keep.sum())


_EVAL_DIR = ".evaluations"  # where EvalCallback writes, beside the published evaluations.npz


def _publish_evaluations(run_dir: Path):
    """A callback moving EvalCallback's fresh ``evaluations.npz`` onto the run folder's."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Publish(BaseCallback):
        def _on_step(self) -> bool:
            fresh = run_dir / _EVAL_DIR / "evaluations.npz"
            if fresh.is_file():
                os.replace(fresh, run_dir / "evaluations.npz")
            return True

    return Publish()


def _remove_hidden_evaluations(run_dir: Path) -> None:
    import shutil

    shutil.rmtree(run_dir / _EVAL_DIR, ignore_errors=True)


def save_model(model, venv, run_dir: Path) -> None:
    """Write ``model.zip`` and ``vecnormalize.pkl`` atomically."""
    from crawler_env.common.io import atomic_path

    with atomic_path(run_dir / "model.zip") as tmp:
        model.save(str(tmp))
    with atomic_path(run_dir / "vecnormalize.pkl") as tmp:
        venv.save(str(tmp))


def write_learning_curve(run_dir: Path) -> int:
    """Turn EvalCallback's ``evaluations.npz`` into ``learning_curve.csv`` and ``.png``."""
    from crawler_env.common.io import atomic_open, atomic_path

    npz = run_dir / "evaluations.npz"
    if not npz.is_file():
        return 0
    data = np.load(npz)
    steps = data["timesteps"]
    reward = data["results"].mean(axis=1)
    success = (
        data["successes"].mean(axis=1)
        if "successes" in data and data["successes"].size
        else np.full(len(steps), np.nan)
    )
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

    Statistics first, then the model: a checkpoint ``.zip`` is never seen without its ``.pkl``,
    and an exception (Ctrl-C) between the two removes the ``.pkl``. (SB3's CheckpointCallback
    writes in place, so a kill mid-save can corrupt the newest one.)
    """
    from stable_baselines3.common.callbacks import BaseCallback

    from crawler_env.common.io import atomic_path

    class AtomicCheckpoint(BaseCallback):
        def _on_step(self) -> bool:
            if self.n_calls % save_freq == 0:
                n = self.num_timesteps
                stats = save_path / f"{name_prefix}_vecnormalize_{n}_steps.pkl"
                zip_path = save_path / f"{name_prefix}_{n}_steps.zip"
                normalize = self.model.get_vec_normalize_env()
                assert normalize is not None  # train wraps the training env in VecNormalize
                try:
                    with atomic_path(stats) as tmp:
                        normalize.save(str(tmp))
                    with atomic_path(zip_path) as tmp:
                        self.model.save(str(tmp))
                except BaseException:  # Ctrl-C between the two: no statistics without a model
                    if not zip_path.exists():
                        stats.unlink(missing_ok=True)
                    raise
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
