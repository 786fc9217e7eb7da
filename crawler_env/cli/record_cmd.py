"""``crawler record``: one episode of the paper's maneuver, recorded to a Rerun ``.rrd`` file."""

from __future__ import annotations

import argparse
from pathlib import Path

from crawler_env.cli import add_task_arguments


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "record", help="record one episode (reference controller or RL policy) to a .rrd file",
        description=(
            "Run one episode of the configuration change with O1 and O4 fixed in MuJoCo and "
            "write it to a Rerun recording: the robot in 3D (telescopic elements 4 and 5, "
            "supports coloured by friction mode, their traces, the corrector's reference as a "
            "ghost), l_i and φ_i against their references, the corrector stage, the reward "
            "terms and the events (stage changes, motion impossible, success). The episode "
            "always runs the full T + settle. View the file with `crawler playback FILE`. Exit "
            "code 0 when the episode ends in success, 1 otherwise."))
    p.add_argument("--controller", choices=("analytic", "rl"), default="analytic",
                   help="analytic: the paper's three-level reference controller; rl: the "
                        "trained policy of --model (default analytic)")
    p.add_argument("--model", type=Path, default=None, metavar="PATH",
                   help="rl only: a training run folder (model.zip + vecnormalize.pkl) or its "
                        "model .zip (default: the policy shipped with the package)")
    add_task_arguments(p, settle_help="simulated seconds after T, >= 0 (default 2)")
    p.add_argument("--seed", type=int, default=0, help="seed of the env reset (default 0)")
    p.add_argument("--out", type=Path, default=Path("out/record.rrd"), metavar="FILE",
                   help="the .rrd file to write; its folder is created if missing "
                        "(default out/record.rrd)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from crawler_env.tasks import ReconfigurationTask
    from crawler_env.validation import check_scalar

    if args.out.suffix != ".rrd":
        raise ValueError(f"--out {str(args.out)!r} must be a .rrd file")
    if args.controller == "analytic" and args.model is not None:
        raise ValueError("--model is for --controller rl")
    task = ReconfigurationTask.from_paper(args.phi_star, args.dl1, args.p)
    check_scalar("--time", args.time, 0.0, 3600.0, lo_open=True)
    check_scalar("--settle", args.settle, 0.0, 3600.0)
    try:
        from crawler_env.recording import RerunRecorder
    except ImportError as exc:
        raise ValueError(str(exc)) from None
    policy = _load_policy(args.model) if args.controller == "rl" else None
    args.out.parent.mkdir(parents=True, exist_ok=True)

    recorders: list[RerunRecorder] = []

    def wrap(env):
        recorders.append(RerunRecorder(env, args.out,
                                       recording_name=f"crawler record ({args.controller})"))
        return recorders[-1]

    if policy is None:
        from crawler_env.maneuver import run_maneuver

        result = run_maneuver(task, maneuver_time_s=args.time, settle_time_s=args.settle,
                              law=args.law, seed=args.seed, wrap_env=wrap)
        success = result.success
        if result.motion_impossible:
            print(f"crawler record: {result.message}; the robot was not moved")
    else:
        success = _run_policy(policy, task, args, wrap)
    rec = recorders[0]
    print(f"crawler record: {'SUCCESS' if success else 'FAILED'}; wrote {rec.path} "
          f"({rec.frames} frames: reset + {rec.steps} steps)")
    return 0 if success else 1


def _load_policy(path: Path | None):
    """The RL policy (``controllers.rl_policy.load_policy``), or a one-line ``ValueError``."""
    try:
        from controllers.rl_policy import load_policy

        return load_policy(path)
    except ImportError as exc:  # the module, or its extra (stable-baselines3, torch)
        raise ValueError(f"the RL policy is not available: {exc}") from None


def _run_policy(policy, task, args: argparse.Namespace, wrap) -> bool:
    """Roll ``policy`` out for one full episode (no early stop, as with ``run_maneuver``)."""
    import gymnasium as gym

    from crawler_env import ENV_ID

    env = gym.make(ENV_ID, maneuver_time_s=args.time, settle_time_s=args.settle,
                   terminate_on_success=False, **getattr(policy, "env_kwargs", {}))
    try:
        env = wrap(env)
        obs, info = env.reset(seed=args.seed, options={"task": task})
        done = False
        while not done:
            action, _ = policy.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        return bool(info.get("is_success", False))
    finally:
        env.close()
