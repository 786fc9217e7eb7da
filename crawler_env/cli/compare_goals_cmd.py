"""``crawler compare-goals``: every goal-reaching controller on the same goals, at every level
of the tolerance ladder."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from crawler_env.control.registry import GOAL_DICT

DEFAULT = ["gait", "goto-planned", "stages-planned", "stages", "stages-scripted", "sac-her", "rl"]
GOAL_ENVS = ("CrawlerGoal-v0", *GOAL_DICT)
BEHIND_GOAL = (-0.9, 0.3, 0.0)
"""The GIFs' goal: 1.6 BL behind the robot, a little to its left, the start's heading."""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    from crawler_env.cli.compare_gaits_cmd import add_goal_set_arguments
    from crawler_env.control.registry import controller_names
    from crawler_env.runs.batch import add_backend_arguments

    names = sorted({n for env in GOAL_ENVS for n in controller_names(env)})
    p = subparsers.add_parser(
        "compare-goals",
        help="every goal-reaching controller on the same held-out goals and success map",
        description=(
            "Run each controller on the held-out goals of CrawlerGoal-v0 (drawn with a fixed "
            "seed, 60 s each) and on a grid of goal positions (heading 0), on every goal env "
            "it runs on: CrawlerGoal-v0 (the gait block, the stage learner, PPO) or each "
            "level of the CrawlerGoalDict ladder (SAC+HER, one policy per level). Reports, "
            "per controller and env, the success and mean time to goal at each level of the "
            "ladder (the first time the pose came within it), BL/s, the largest fixed-support "
            "slip and the cost of transport; writes compare_goals.md, compare_goals.json, "
            "goal_success_maps.png, learning_curves.png (the shipped policies') and, with "
            "--gifs, <name>_behind.gif: each controller (a ladder level's policy: "
            "<name>_<level>_behind.gif) reaching a goal behind the robot."
        ),
    )
    add_goal_set_arguments(
        p,
        names,
        DEFAULT,
        goals_help="held-out goals per controller and env, in {range} (default 40)",
        map_help="spacing of the success maps' goal grid [BL], in {range} (default 0.8: 44 cells)",
    )
    p.add_argument(
        "--gifs",
        action=argparse.BooleanOptionalAction,
        default=False,
        help=f"write <name>_behind.gif: each controller reaching the goal {BEHIND_GOAL} "
        "(x_m, y_m, heading_deg), behind the robot (needs MUJOCO_GL=egl or osmesa without a "
        "display)",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("out/compare_goals"),
        metavar="DIR",
        help="output folder, created if missing (default out/compare_goals)",
    )
    add_backend_arguments(p)
    p.set_defaults(func=run)


def runs_on(name: str) -> list[str]:
    """The goal envs controller ``name`` runs on: CrawlerGoal-v0 when it does, else every
    level of the Dict ladder it runs on."""
    from crawler_env.control.registry import CONTROLLERS

    envs = CONTROLLERS[name].envs
    if "CrawlerGoal-v0" in envs:
        return ["CrawlerGoal-v0"]
    return [e for e in GOAL_ENVS if e in envs]


def run(args: argparse.Namespace) -> int:
    from crawler_env.common.io import atomic_open
    from crawler_env.control.registry import controller_names, load_controller
    from crawler_env.runs import locomotion_eval as le
    from crawler_env.runs.batch import backend_from_args, run_batch

    names = [n.strip() for n in args.controllers.split(",") if n.strip()]
    allowed = sorted({n for env in GOAL_ENVS for n in controller_names(env)})
    unknown = [n for n in names if n not in allowed]
    if not names or unknown:
        raise ValueError(
            f"--controllers: unknown {unknown or args.controllers!r}; allowed: {allowed}"
        )
    rows = [(name, env_id) for name in names for env_id in runs_on(name)]
    for name, env_id in rows:  # a missing policy fails before any work
        load_controller(name, env=env_id)
    if args.gifs:  # and so does a machine that cannot render them
        from crawler_env.viz.video import check_rendering

        check_rendering()
    goals, grid = le.held_out_goals(args.goals), le.map_goals(step_bl=args.map_step)
    jobs = [
        le.LocomotionJob(name, env_id, goal, 0, None)
        for name, env_id in rows
        for goal in goals + grid
    ]
    args.out.mkdir(parents=True, exist_ok=True)
    results = run_batch(le.run_job, jobs, backend=backend_from_args(args), progress="episodes")
    goal_set, grid_set = set(goals), set(grid)
    summaries, maps, held_out = {}, {}, {}
    for name, env_id in rows:
        key = label(name, env_id)
        mine = [r for r in results if r.controller == name and r.env_id == env_id]
        held_out[key] = [r for r in mine if tuple(r.goal) in goal_set]
        maps[key] = [r for r in mine if tuple(r.goal) in grid_set]
        summaries[key] = {"env_id": env_id, **le.summarize(held_out[key])["goal"]}
    table = format_table(summaries)
    with atomic_open(args.out / "compare_goals.md") as fh:
        fh.write(f"# Every controller on the same goals\n\n{table}\n")
    with atomic_open(args.out / "compare_goals.json") as fh:
        json.dump(
            {
                "summaries": summaries,
                "goals": goals,
                "episodes": {k: le.as_dicts(v) for k, v in held_out.items()},
                "maps": {k: le.as_dicts(v) for k, v in maps.items()},
            },
            fh,
            indent=1,
        )
    le.plot_maps(maps, args.out / "goal_success_maps.png")
    written = ["compare_goals.md", "compare_goals.json", "goal_success_maps.png"]
    if plot_learning_curves(rows, args.out / "learning_curves.png"):
        written.append("learning_curves.png")
    if args.gifs:
        for name, env_id in rows:
            path = args.out / f"{file_label(name, env_id)}_behind.gif"
            le.record_goal(name, env_id, BEHIND_GOAL, path)
            written.append(path.name)
    print(table)
    print(f"crawler compare-goals: wrote {args.out}/" + f", {args.out}/".join(written))
    return 0


def label(name: str, env_id: str) -> str:
    """The table's name of a controller on an env: with the ladder's level for a Dict env."""
    from crawler_env.envs import SPEC_KWARGS

    level = SPEC_KWARGS.get(env_id, {}).get("tolerance")
    return name if level is None else f"{name} ({level})"


def file_label(name: str, env_id: str) -> str:
    """``label`` as a file name: ``sac-her_loose`` for ``sac-her (loose)``."""
    return label(name, env_id).replace(" (", "_").replace(")", "")


def format_table(summaries: dict[str, dict]) -> str:
    """Markdown: one row per controller and env."""

    def f(v, fmt: str) -> str:
        return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)

    rows = [
        "| controller | env | success loose / medium / tight | time to goal loose / medium / "
        "tight [s] | BL/s | max slip fixed [% l0] | cost of transport |",
        "|---|---|---|---|---|---|---|",
    ]
    for key, s in summaries.items():
        by, t = s["success_by_level"], s["time_to_goal_by_level_s"]
        rows.append(
            f"| {key} | {s['env_id']} | "
            + " / ".join(f"{by[k]:.0%}" for k in ("loose", "medium", "tight"))
            + " | "
            + " / ".join(f(t[k], ".1f") for k in ("loose", "medium", "tight"))
            + f" | {f(s['speed_bl_per_s'], '.3f')} | {f(100 * s['max_slip_fixed_rel'], '.2f')} "
            f"| {f(s['cost_of_transport'], '.3f')} |"
        )
    return "\n".join(rows)


def plot_learning_curves(rows: list[tuple[str, str]], path: Path) -> bool:
    """The learning curves of the shipped policies among ``rows`` (evaluation success and
    return against training steps); False when none has one."""
    import csv

    from crawler_env.control.registry import CONTROLLERS
    from crawler_env.control.rl_policy import SHIPPED_POLICIES, shipped_policy_dir

    curves = {}
    for name, env_id in rows:
        entry = CONTROLLERS[name]
        trained_on = entry.policy_env or env_id
        if not entry.takes_model or trained_on not in SHIPPED_POLICIES:
            continue
        csv_path = shipped_policy_dir(trained_on) / "learning_curve.csv"
        if csv_path.is_file():
            with csv_path.open() as fh:
                curves[label(name, env_id)] = list(csv.DictReader(fh))
    if not curves:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from crawler_env.common.io import atomic_path

    fig, axes = plt.subplots(1, len(curves), figsize=(4.4 * len(curves), 3.6), squeeze=False)
    for ax, (key, points) in zip(axes[0], curves.items(), strict=True):
        steps = [int(p["timesteps"]) for p in points]
        success = [100 * float(p["eval_success_rate"]) for p in points]
        ax.plot(steps, success, "s-", color="tab:green", ms=3)
        ax.set_ylim(-2, 102)
        ax.set_title(key, fontsize=10)
        ax.set_xlabel("training steps")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("validation success [%]")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return True
