"""Benchmark suite: physics, env, vector env, corrector, closed loop and training.

Every comparison is measured in the same run and interleaved: each round runs every case of a
section once, in order (A, B, A, B, ...), after one untimed warm-up round. A value is the
median over the rounds; a ratio is the median of the per-round ratios, so the slow drifts of
a shared machine cancel. The method of each row is written into ``BENCHMARKS.md`` (``METHOD``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import importlib
import importlib.metadata
import math
import os
import platform
import tempfile
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import gymnasium as gym
import mujoco
import numpy as np

from controllers.corrector import paper_task, plan
from controllers.regions import boundary_sweep, phi_grid_deg
from controllers.validation import check_int
from crawler_env import ENV_ID, make
from crawler_env.envs.reconfigure import ReconfigurationTask
from crawler_env.io import atomic_open

SWIMMER_ID = "Swimmer-v5"
DEMO_TASK = (30.0, 0.25, 1.0)  # φ* [deg], Δl_1m, p of `crawler demo`
DEMO_ENV_KWARGS = {"maneuver_time_s": 8.0, "settle_time_s": 2.0, "terminate_on_success": False,
                   "action_mode": "absolute"}
TARGET_OVERHEAD_SHARE = 0.25
TARGET_CLOSED_LOOP = 50.0  # simulated seconds per wall-clock second
TARGET_TRAINING = 2500.0  # PPO env steps per second
_STATE = mujoco.mjtState.mjSTATE_INTEGRATION
_SECTIONS = 10

METHOD = """\
- **Interleaving.** Each section runs its cases once per round, in order (A, B, A, B, ...), after
  one untimed warm-up round. Values are medians over the rounds; ratios are medians of the
  per-round ratios.
- **1 Raw physics.** `mujoco.mj_step(model, data, nstep=frame_skip)` on a fresh `MjData` of the
  env's model, from the state after `reset` of the demo task, setting `data.ctrl` before each
  call: either the reset setpoints held (at rest) or the controls recorded from the closed-loop
  demo maneuver (replay). Rate = physics steps (`frame_skip` per control step) per second.
- **2 Env step.** Both envs via `gymnasium.make` (with their default wrappers). Ours replays the
  actions recorded from the demo maneuver; Swimmer-v5 takes seeded uniform random actions.
  Each env.step is timed, and inside it the env's own physics call: the instance's
  `_step_mujoco_simulation` (which `MujocoEnv.do_simulation` calls: `mj_step(nstep=
  frame_skip)` + `mj_rnePostConstraint` for Swimmer-v5; ours overrides it without
  `mj_rnePostConstraint`, which nothing reads) is wrapped by a timer for the round. Python
  overhead of a step = its env.step time − its physics time (timing the same physics on a
  copy of the state after the step would run on a cache the env's call had just warmed, about
  30 µs faster for our model). Each round
  reports the medians over its steps (robust to the preemptions of a shared machine, which
  hit single steps); env.step rate = 1 / median step time.
- **3 Vector env.** `gymnasium.make_vec(ID, num_envs=n, vectorization_mode="async")`, seeded
  random actions, autoreset included; rate = env steps (n per vector step) per second. Beside
  them the training's `crawler_env.vec_env.ShardedVecEnv` in `TrainArgs`' default layout (16
  envs, one process per core, the caller's among them), seeded random actions; its ratio is to
  make_vec's 2 workers.
- **4 Corrector.** `crawler_env.benchmarks.corrector_timings(quick)`, the corrector's own timings
  (medians over its own repeats, not interleaved: nothing to compare with but the targets): one
  1,000-sample `plan` of its busiest paper task (φ* = 30°, Δl_1m = 0.16, p = 1: stages 2, 1, 3,
  1, 2), the Fig. 9 set (p = 0.5, 1, 2 × φ* = 10°..170° at 1°, boundaries to 1e-4), the
  Fig. 10 sweep (p = 0.2..2 at 0.1) and a 3-sample `plan` of the same task: the fixed cost of
  the block's numpy calls, under any number of samples.
- **5 Closed loop.** `crawler_env.maneuver.run_maneuver` of the demo task (what `crawler demo`
  runs), simulated time over its own `wall_time_s` (the control loop, without env creation and
  planning); beside it the same actions replayed open loop through `env.step`, and
  `AnalyticController.predict` alone on the recorded observations.
- **6 Training.** `crawler_env.train.train` with its `TrainArgs` defaults but
  `total_timesteps`, run for n and 2n env steps in a temporary directory: rate = Δsteps / Δwall
  of the two runs (steps and wall time as `train` reports them), so start-up cancels.
- **7 Gait block.** `controllers.planner.plan_configuration_change` once per held-out task (25
  per region; 5 with `--quick`) after a warm-up plan: median and 95th percentile; then
  `crawler_env.crawl.run_gait("inchworm")` over 4 cycles (1 with `--quick`), simulated time
  over its control loop's wall time, median over the rounds.
- **8 Locomotion training.** As section 6, on `CrawlerLocomotion-v0`.
- **9 Batch backends.** `crawler_env.evaluation.compare` with the command's defaults (the
  analytic, planner and RL controllers on the held-out set and the p = 1 map, one batch;
  `--quick`: 8 episodes, the small map, the analytic controller), once each: on a local Ray
  instance of 2 CPUs started for the call (what `--ray` pays), in this process, on a process
  pool of 2, then twice on one Ray instance kept running (`batch.session`), timing the second:
  its workers have imported the package, as on a running cluster (`--ray-address`).
- **10 Robustness sweep.** `crawler_env.robustness_sweep.bench_sweep_level`: one level of
  `crawler robustness` (masses at ±30 %) with every controller of its defaults on its default
  tasks, on a process pool of 2 workers, pool start included; the default sweep's time is
  projected as that × the number of its levels (nominal included).
"""


@dataclass(frozen=True)
class BenchConfig:
    """Sizes of one benchmark run.

    Attributes:
        repeats: Timed rounds per section (values are medians over them), in [1, 100].
        steps: Control steps per timed block of sections 1-3 and 5, in [10, 10000] (the env
            blocks are capped at one episode: 500 steps for the demo, 1,000 for Swimmer-v5;
            the vector-env blocks are not, about 2 ms per step and round).
        training_steps: n of the training row (runs n and 2n PPO steps), in [0, 1e6] (3e6
            steps are 20 min); 0 skips the row.
        quick: The ``--quick`` preset (recorded in the report).

    ``seconds`` estimates the run's wall time (the largest sizes: about 80 min).
    """

    repeats: int = 7
    steps: int = 500
    training_steps: int = 16384
    quick: bool = False

    BOUNDS: ClassVar[dict[str, tuple[int, int]]] = {
        "repeats": (1, 100), "steps": (10, 10_000), "training_steps": (0, 1_000_000)}

    def __post_init__(self) -> None:
        for name, (low, high) in self.BOUNDS.items():
            check_int(name, getattr(self, name), low, high)

    @property
    def seconds(self) -> float:
        """Estimated wall time of the run on 2 cores [s] (fixed set-up, rounds, training)."""
        # measured: 11 s for 3 rounds of 1,000 steps, 14 s for 7 of 500, without training
        rounds = (self.repeats + 1) * (0.8 + 2e-3 * self.steps)
        training = 3 * self.training_steps / TARGET_TRAINING + 10.0 if self.training_steps else 0.0
        gaits = 2.0 + 0.5 * self.repeats  # section 7: the planner's tasks, a crawl per round
        backends = 20.0 if self.quick else 140.0  # section 9: five `compare` runs
        sweep = 3.0 if self.quick else 40.0  # section 10, one level of the sweep
        return 5.0 + rounds + 2 * training + gaits + backends + sweep  # training: rows 6a, 8a

    @classmethod
    def preset(cls, quick: bool = False, **overrides: int | None) -> BenchConfig:
        """The full or ``--quick`` sizes, with any non-None ``overrides`` applied."""
        sizes: dict = {"repeats": 3, "steps": 100, "training_steps": 0} if quick else {}
        sizes.update({k: v for k, v in overrides.items() if v is not None})
        return cls(quick=bool(quick), **sizes)


@dataclass(frozen=True)
class Row:
    """One line of the results table."""

    key: str
    name: str
    value: float | None  # None: not measured (status SKIP)
    unit: str
    ratio: float | None = None
    ratio_of: str = ""  # what the ratio divides, e.g. "ours / Swimmer-v5"
    target: str = ""
    status: str = "INFO"  # PASS, MISS, INFO or SKIP
    note: str = ""


@dataclass
class BenchReport:
    """Rows, machine and timing of one run."""

    config: BenchConfig
    rows: list[Row] = field(default_factory=list)
    machine: dict[str, str] = field(default_factory=dict)
    started: str = ""
    wall_s: float = 0.0


@dataclass(frozen=True)
class DemoRecording:
    """The demo maneuver in closed loop, recorded for open-loop replays."""

    task: ReconfigurationTask
    obs: np.ndarray  # (N, OBS_SIZE) observation each action was computed from
    actions: np.ndarray  # (N, 5) float32, the controller's actions
    ctrl: np.ndarray  # (N, 5) drive setpoints applied during each step
    state0: np.ndarray  # MuJoCo integration state after reset
    ctrl0: np.ndarray  # setpoints after reset (the robot at rest)


# --- measuring ---------------------------------------------------------------------------------

def interleave(cases: Mapping[str, Callable[[], float]], repeats: int) -> dict[str, np.ndarray]:
    """Run every case once per round, in order, after a warm-up round; return each one's values."""
    for case in cases.values():
        case()
    values: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(repeats):
        for name, case in cases.items():
            values[name].append(case())
    return {name: np.array(v) for name, v in values.items()}


def paired_ratio(a: np.ndarray, b: np.ndarray) -> float:
    """Median over the rounds of a / b."""
    return float(np.median(np.asarray(a) / np.asarray(b)))


def _med(x: np.ndarray) -> float:
    return float(np.median(x))


def _status(ok: bool) -> str:
    return "PASS" if ok else "MISS"


def _get_state(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    state = np.empty(mujoco.mj_stateSize(model, _STATE))
    mujoco.mj_getState(model, data, state, _STATE)
    return state


def record_demo(env: gym.Env) -> DemoRecording:
    """Run the demo maneuver on ``env`` with the analytic controller; record it."""
    from controllers.analytic import AnalyticController

    task = ReconfigurationTask.from_paper(*DEMO_TASK)
    controller = AnalyticController.for_env(env)
    obs, _ = env.reset(seed=0, options={"task": task})
    u = env.unwrapped
    state0, ctrl0 = _get_state(u.model, u.data), u.data.ctrl.copy()
    rows: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    done = False
    while not done:
        action, _ = controller.predict(obs)
        rows.append((obs, action))
        obs, _, terminated, truncated, _ = env.step(action)
        rows[-1] += (u.data.ctrl.copy(),)
        done = terminated or truncated
    o, a, c = (np.array(col) for col in zip(*rows, strict=True))
    return DemoRecording(task=task, obs=o, actions=a, ctrl=c, state0=state0, ctrl0=ctrl0)


def _replay(model: mujoco.MjModel, state0: np.ndarray, ctrls: np.ndarray,
            frame_skip: int) -> Callable[[], float]:
    """A case timing ``mj_step`` over ``ctrls``; returns seconds per physics step."""
    data = mujoco.MjData(model)

    def case() -> float:
        mujoco.mj_setState(model, data, state0, _STATE)
        start = time.perf_counter()
        for c in ctrls:
            data.ctrl[:] = c
            mujoco.mj_step(model, data, nstep=frame_skip)
        return (time.perf_counter() - start) / (len(ctrls) * frame_skip)
    return case


def bench_physics(model: mujoco.MjModel, rec: DemoRecording, frame_skip: int,
                  cfg: BenchConfig) -> list[Row]:
    """Section 1: raw ``mj_step`` rate at rest and replaying the demo's controls."""
    n = min(cfg.steps, len(rec.ctrl))
    v = interleave({"rest": _replay(model, rec.state0, np.tile(rec.ctrl0, (n, 1)), frame_skip),
                    "maneuver": _replay(model, rec.state0, rec.ctrl[:n], frame_skip)},
                   cfg.repeats)
    note = f"{n} control steps x {frame_skip} physics steps per round"
    return [Row("1a", "mj_step, ours at rest", 1.0 / _med(v["rest"]), "steps/s", note=note),
            Row("1b", "mj_step, ours during the demo maneuver", 1.0 / _med(v["maneuver"]),
                "steps/s", paired_ratio(v["rest"], v["maneuver"]), "maneuver / rest", note=note)]


def _step_vs_physics(env: gym.Env, reset: Callable[[], object],
                     actions: np.ndarray) -> Callable[[], tuple[float, float, float]]:
    """A case timing each env.step and, inside it, the env's own physics call.

    The env instance's ``_step_mujoco_simulation`` (what ``MujocoEnv.do_simulation`` calls,
    and ours overrides) is wrapped by a timer for the round, so a step's physics time is the
    time spent in exactly the MuJoCo calls that step made, cache misses included. The case
    returns the medians over its steps of the env.step time, of the physics time and of their
    difference (the Python overhead), in seconds.
    """
    u = env.unwrapped
    clock = time.perf_counter
    t_env, t_phys = np.empty(len(actions)), np.empty(len(actions))
    spent = [0.0]

    def timed_physics(ctrl, n_frames) -> None:
        t0 = clock()
        type(u)._step_mujoco_simulation(u, ctrl, n_frames)
        spent[0] += clock() - t0

    def case() -> tuple[float, float, float]:
        reset()
        u._step_mujoco_simulation = timed_physics  # instance attribute: this env only
        try:
            for k, a in enumerate(actions):
                spent[0] = 0.0
                t0 = clock()
                env.step(a)
                t_env[k], t_phys[k] = clock() - t0, spent[0]
        finally:
            del u._step_mujoco_simulation
        return _med(t_env), _med(t_phys), _med(t_env - t_phys)
    return case


def bench_env_step(env: gym.Env, rec: DemoRecording, cfg: BenchConfig) -> list[Row]:
    """Section 2: env.step of ours vs Swimmer-v5 and the Python overhead of each."""
    swimmer = gym.make(SWIMMER_ID)
    try:
        n = min(cfg.steps, len(rec.actions))
        n_sw = min(cfg.steps, swimmer.spec.max_episode_steps or cfg.steps)
        sw_actions = np.random.default_rng(0).uniform(-1.0, 1.0, (n_sw, 2)).astype(np.float32)
        cases = {
            "ours": _step_vs_physics(
                env, lambda: env.reset(seed=0, options={"task": rec.task}), rec.actions[:n]),
            "swimmer": _step_vs_physics(swimmer, lambda: swimmer.reset(seed=0), sw_actions),
        }
        pairs = {k: np.array(v) for k, v in interleave(cases, cfg.repeats).items()}
    finally:
        swimmer.close()
    (o_step, o_phys, o_over), (s_step, s_phys, s_over) = pairs["ours"].T, pairs["swimmer"].T
    share = paired_ratio(o_over, o_step)
    resolved = bool(np.all(s_over > 0))  # else the peer's overhead drowned in timing noise
    over_ratio = paired_ratio(o_over, s_over) if resolved else None
    us = 1e6
    return [
        Row("2a", "env.step, ours", 1.0 / _med(o_step), "steps/s",
            paired_ratio(s_step, o_step), "ours / Swimmer-v5", note=f"{n} steps per round"),
        Row("2b", "env.step, Swimmer-v5", 1.0 / _med(s_step), "steps/s",
            note=f"{n_sw} steps per round"),
        Row("2c", "physics per env.step, ours", us * _med(o_phys), "µs",
            paired_ratio(o_phys, o_step), "physics / env.step"),
        Row("2d", "physics per env.step, Swimmer-v5", us * _med(s_phys), "µs",
            paired_ratio(s_phys, s_step), "physics / env.step"),
        Row("2e", "Python overhead per step, ours", us * _med(o_over), "µs", over_ratio,
            "ours / Swimmer-v5", "<= Swimmer-v5's",
            _status(over_ratio <= 1.0) if over_ratio is not None else "INFO",
            "" if resolved else "Swimmer-v5's overhead not resolved (<= 0 in a round)"),
        Row("2f", "Python overhead per step, Swimmer-v5", us * _med(s_over), "µs"),
        Row("2g", "overhead share of env.step, ours", 100.0 * share, "%", share,
            "overhead / env.step", "<= 25 %", _status(share <= TARGET_OVERHEAD_SHARE)),
    ]


def bench_vector(cfg: BenchConfig) -> list[Row]:
    """Section 3: ``gymnasium.make_vec`` with 1 and 2 async workers; the training's vector env."""
    envs: dict = {n: gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="async") for n in (1, 2)}
    try:
        from crawler_env.train import TrainArgs, make_env_fn
        from crawler_env.vec_env import ShardedVecEnv
    except ModuleNotFoundError:  # Stable-Baselines3 is not installed: no sharded row
        sharded = None
    else:  # the training's defaults: its envs, its process count (one per core)
        layout = TrainArgs()
        n_envs, n_proc = layout.n_envs, layout.processes
        sharded = ShardedVecEnv([make_env_fn(rank, 0) for rank in range(n_envs)], n_proc)
        sharded.reset()
    sharded_steps = max(1, cfg.steps // 8)
    try:
        cases = {}
        for n, venv in envs.items():
            venv.reset(seed=0)
            acts = np.random.default_rng(n).uniform(-1, 1, (cfg.steps, n, 5)).astype(np.float32)
            cases[n] = _vector_case(venv.step, acts)
        if sharded is not None:
            acts = np.random.default_rng(3).uniform(-1, 1, (sharded_steps, sharded.num_envs, 5))
            cases["sharded"] = _vector_case(sharded.step, acts.astype(np.float32))
        v = interleave(cases, cfg.repeats)
    finally:
        for venv in envs.values():
            venv.close()
        if sharded is not None:
            sharded.close()
    note = f"{cfg.steps} vector steps per round, random tasks and actions"
    rows = [Row("3a", "make_vec async, 1 worker", 1.0 / _med(v[1]), "steps/s", note=note),
            Row("3b", "make_vec async, 2 workers", 1.0 / _med(v[2]), "steps/s",
                paired_ratio(v[1], v[2]), "2 workers / 1 worker", note=note)]
    if sharded is not None:
        rows.append(Row("3c", f"ShardedVecEnv, {n_envs} envs in {n_proc} processes",
                        1.0 / _med(v["sharded"]), "steps/s", paired_ratio(v[2], v["sharded"]),
                        "sharded / make_vec 2 workers",
                        note=f"{sharded_steps} vector steps per round, the training's layout"))
    return rows


def _vector_case(step: Callable[[np.ndarray], object], acts: np.ndarray) -> Callable[[], float]:
    """A case stepping a vector env through ``acts``; returns seconds per env step."""
    def case() -> float:
        start = time.perf_counter()
        for a in acts:
            step(a)
        return (time.perf_counter() - start) / acts[:, :, 0].size
    return case


FIG9_P = (0.5, 1.0, 2.0)


def _median_s(fn: Callable[[], object], repeats: int, inner: int = 1) -> float:
    """Median over ``repeats`` of the time of one call, each repeat averaging ``inner`` calls."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(inner):
            fn()
        times.append((time.perf_counter() - start) / inner)
    return float(np.median(times))


def corrector_timings(quick: bool = False) -> dict[str, dict[str, float]]:
    """Time one 1,000-sample trajectory, the Fig. 9 set, the Fig. 10 sweep and a 3-sample plan.

    The 3-sample plan (the fewest ``plan`` takes) is the fixed cost of the block's numpy calls,
    the floor under any trajectory.

    Fig. 9 set: p = 0.5, 1, 2 × φ* = 10°..170° at 1° (161 values), boundaries to 1e-4.
    Fig. 10 sweep: p = 0.2..2 at 0.1 (19 values) on the same grid.

    Returns:
        {name: {"median_s", "target_s" (NaN when none), "repeats"}}.
    """
    task = paper_task(30.0, 0.16, 1.0)          # the busiest case: stages 2, 1, 3, 1, 2
    grid = phi_grid_deg(10.0, 170.0, 1.0)
    p_fig10 = np.round(np.arange(0.2, 2.0 + 1e-9, 0.1), 10)
    reps = (3, 1, 1) if quick else (15, 3, 2)
    plan(task, 1000)                            # warm-up
    cases = {
        "trajectory_1000": (lambda: plan(task, 1000), 1e-4, reps[0], 20),
        "fig9_set": (lambda: boundary_sweep(np.array(FIG9_P), grid), 0.5, reps[1], 1),
        "fig10_sweep": (lambda: boundary_sweep(p_fig10, grid), float("nan"), reps[2], 1),
        "trajectory_3": (lambda: plan(task, 3), float("nan"), reps[0], 20),
    }
    return {name: {"median_s": _median_s(fn, repeats, inner), "target_s": target,
                   "repeats": float(repeats)}
            for name, (fn, target, repeats, inner) in cases.items()}


_CORRECTOR_ROWS = {  # corrector_timings' cases: row label, target as text
    "trajectory_1000": ("corrector plan, 1,000 samples", "< 0.1 ms"),
    "fig9_set": ("Fig. 9 set, 3 p x 161 φ*, tol 1e-4", "< 0.5 s"),
    "fig10_sweep": ("Fig. 10 sweep, 19 p x 161 φ*", ""),
    "trajectory_3": ("corrector plan, 3 samples (its fixed cost)", ""),
}


def bench_corrector(cfg: BenchConfig) -> list[Row]:
    """Section 4: the corrector's own timings (``corrector_timings``)."""
    rows = []
    for k, (name, r) in enumerate(corrector_timings(quick=cfg.quick).items()):
        label, target = _CORRECTOR_ROWS.get(name, (name, ""))
        median_s, target_s = float(r["median_s"]), float(r["target_s"])
        note = f"median of {int(r['repeats'])} by corrector_timings"
        scale, unit = (1e3, "ms") if median_s < 0.1 else (1.0, "s")
        if math.isfinite(target_s):
            rows.append(Row(f"4{'abcdefgh'[k]}", label, scale * median_s, unit,
                            median_s / target_s, "time / target", target or f"< {target_s:g} s",
                            _status(median_s < target_s), note))
        else:
            rows.append(Row(f"4{'abcdefgh'[k]}", label, scale * median_s, unit, note=note))
    return rows


def bench_closed_loop(env: gym.Env, rec: DemoRecording, cfg: BenchConfig) -> list[Row]:
    """Section 5: the ``crawler demo`` maneuver, its open-loop replay and the controller alone."""
    from controllers.analytic import AnalyticController
    from crawler_env.maneuver import run_maneuver

    dt = env.unwrapped.dt

    def closed() -> float:
        result = run_maneuver(rec.task)
        return result.wall_time_s / float(result.t_s[-1])

    def open_loop() -> float:
        env.reset(seed=0, options={"task": rec.task})
        start = time.perf_counter()
        for a in rec.actions:
            env.step(a)
        return (time.perf_counter() - start) / (len(rec.actions) * dt)

    controller = AnalyticController.for_env(env)

    def predict() -> float:
        controller.predict(rec.obs[0])  # plans at t = 0, untimed
        start = time.perf_counter()
        for obs in rec.obs[1:]:
            controller.predict(obs)
        return (time.perf_counter() - start) / (len(rec.obs) - 1)

    v = interleave({"closed": closed, "open": open_loop, "predict": predict}, cfg.repeats)
    rate = 1.0 / _med(v["closed"])
    step_s = v["closed"] * dt  # closed-loop wall time per control step
    return [
        Row("5a", "closed loop, `crawler demo`", rate, "sim s / s", rate / TARGET_CLOSED_LOOP,
            "rate / target", ">= 50", _status(rate >= TARGET_CLOSED_LOOP),
            f"{len(rec.actions)} control steps, {len(rec.actions) * dt:g} s simulated"),
        Row("5b", "open loop, same actions via env.step", 1.0 / _med(v["open"]), "sim s / s",
            paired_ratio(v["open"], v["closed"]), "closed / open loop"),
        Row("5c", "AnalyticController.predict", 1e6 * _med(v["predict"]), "µs",
            paired_ratio(v["predict"], step_s), "predict / closed-loop step"),
    ]


def measure_training_throughput(total_timesteps: int, env: str | None = None) -> float | None:
    """PPO env steps per second of ``crawler_env.train`` with its defaults (on ``env``, its
    default when None); None if it is missing.

    Contract: ``crawler_env.train`` has a ``TrainArgs`` dataclass with a ``total_timesteps``
    field and ``train(args)``. It runs for n and 2n steps in a temporary working directory (so
    relative output folders land there) and returns Δsteps / Δwall between the two runs, so
    start-up costs cancel. The steps and wall time are the ones ``train`` reports when it
    returns a summary with ``trained_steps`` and ``wall_time_s`` (or a model with
    ``num_timesteps``: Stable-Baselines3 rounds up to whole rollouts), else n and the call's time.
    """
    try:
        module = importlib.import_module("crawler_env.train")
    except ModuleNotFoundError as exc:
        if exc.name != "crawler_env.train":
            raise
        return None
    if total_timesteps < 1:
        raise ValueError(f"total_timesteps must be >= 1, got {total_timesteps}")
    runs = []
    with tempfile.TemporaryDirectory(prefix="crawler-bench-") as tmp:
        for n in (total_timesteps, 2 * total_timesteps):
            folder = Path(tmp, f"steps_{n}")  # a fresh working directory per run
            folder.mkdir()
            with contextlib.chdir(folder):
                args = dataclasses.replace(module.TrainArgs(), total_timesteps=n)
                if env is not None:
                    args = dataclasses.replace(args, env=env)
                start = time.perf_counter()
                try:
                    result = module.train(args)
                except KeyboardInterrupt:  # its checkpoints go with the temporary folder
                    raise KeyboardInterrupt("during the training row") from None
                runs.append(_steps_and_wall(result, n, time.perf_counter() - start))
    (n1, t1), (n2, t2) = runs
    if n2 > n1 and t2 > t1:
        return (n2 - n1) / (t2 - t1)
    return n2 / t2  # timing noise swamped the difference: the plain rate, start-up included


def _steps_and_wall(result: object, n: int, wall_s: float) -> tuple[int, float]:
    if isinstance(result, Mapping) and {"trained_steps", "wall_time_s"} <= result.keys():
        return int(result["trained_steps"]), float(result["wall_time_s"])
    return int(getattr(result, "num_timesteps", n)), wall_s


def bench_training(cfg: BenchConfig) -> list[Row]:
    """Section 6: PPO training throughput with the training script's defaults."""
    name, target = "PPO training, TrainArgs defaults", ">= 2,500"
    if cfg.training_steps == 0:
        return [Row("6a", name, None, "steps/s", target=target, status="SKIP",
                    note="skipped (training steps 0; --quick skips it by default)")]
    cpu_start = cpu_times()
    rate = measure_training_throughput(cfg.training_steps)
    if rate is None:
        return [Row("6a", name, None, "steps/s", target=target, status="SKIP",
                    note="not available yet: crawler_env.train is missing")]
    steal = steal_share(cpu_start, cpu_times())  # the row most sensitive to the host's load
    note = f"n = {cfg.training_steps}: rate from runs of n and 2n steps"
    if steal is not None:
        note += f"; CPU steal {100 * steal:.1f} % during this row"
    return [Row("6a", name, rate, "steps/s", rate / TARGET_TRAINING, "rate / target", target,
                _status(rate >= TARGET_TRAINING), note)]


def run_benchmarks(cfg: BenchConfig,
                   progress: Callable[[str], None] | None = None) -> BenchReport:
    """Run every section; ``progress`` receives one line per section."""
    say = progress or (lambda _msg: None)
    report = BenchReport(config=cfg, machine=machine_info(),
                         started=datetime.datetime.now().astimezone().isoformat(timespec="seconds"))
    start = time.perf_counter()
    cpu_start = cpu_times()
    env = make(ENV_ID, **DEMO_ENV_KWARGS)
    try:
        say(f"[bench 1/{_SECTIONS}] raw physics (recording the demo maneuver first)")
        rec = record_demo(env)
        u = env.unwrapped
        report.rows += bench_physics(u.model, rec, u.frame_skip, cfg)
        say(f"[bench 2/{_SECTIONS}] env.step: ours vs {SWIMMER_ID}")
        report.rows += bench_env_step(env, rec, cfg)
        say(f"[bench 3/{_SECTIONS}] vector env, 1 and 2 async workers")
        report.rows += bench_vector(cfg)
        say(f"[bench 4/{_SECTIONS}] corrector")
        report.rows += bench_corrector(cfg)
        say(f"[bench 5/{_SECTIONS}] closed loop, `crawler demo` maneuver")
        report.rows += bench_closed_loop(env, rec, cfg)
    finally:
        env.close()
    say(f"[bench 6/{_SECTIONS}] PPO training")
    report.rows += bench_training(cfg)
    from crawler_env import bench_gait_block as gb

    say(f"[bench 7/{_SECTIONS}] gait block: planner and gaits")
    report.rows += gb.bench_planner(cfg) + gb.bench_gaits(cfg)
    say(f"[bench 8/{_SECTIONS}] PPO training on CrawlerLocomotion-v0")
    report.rows += gb.bench_locomotion_training(cfg)
    say(f"[bench 9/{_SECTIONS}] batch backends: process pool and Ray")
    report.rows += gb.bench_backends(cfg)
    from crawler_env import robustness_sweep

    say(f"[bench 10/{_SECTIONS}] robustness sweep: one level, projected to the default levels")
    report.rows += robustness_sweep.bench_sweep_level(cfg)
    report.wall_s = time.perf_counter() - start
    if hasattr(os, "getloadavg"):  # other processes on the machine, the main source of noise
        report.machine["load average (1, 5, 15 min) at end"] = _load()
    steal = steal_share(cpu_start, cpu_times())
    if steal is not None:  # a virtual machine's host taking the CPUs: the other source
        report.machine["CPU steal during the run"] = f"{100 * steal:.1f} % of CPU time"
    return report


def cpu_times() -> list[int] | None:
    """The aggregate ``cpu`` line of /proc/stat (jiffies), None where there is none."""
    with contextlib.suppress(OSError, ValueError, IndexError):
        return [int(x) for x in Path("/proc/stat").read_text().splitlines()[0].split()[1:]]
    return None


def steal_share(before: list[int] | None, after: list[int] | None) -> float | None:
    """Share of CPU time the hypervisor took (``steal``, 8th field) between two readings."""
    if not before or not after or len(before) < 8 or len(after) < 8:
        return None
    total = sum(after[:8]) - sum(before[:8])  # user..steal; guest time is inside user
    return (after[7] - before[7]) / total if total > 0 else None


# --- reporting ---------------------------------------------------------------------------------

def machine_info() -> dict[str, str]:
    """CPU, cores, Python, library versions and BLAS threading variables, as seen from here."""
    cpu = platform.processor() or platform.machine()
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
    info = {"CPU": cpu, "cores": f"{os.cpu_count()} logical, {usable} usable by this process",
            "platform": platform.platform(),
            "Python": f"{platform.python_implementation()} {platform.python_version()}"}
    for dist in ("numpy", "mujoco", "gymnasium", "torch", "stable-baselines3"):
        try:
            info[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            info[dist] = "not installed"
    blas = sorted(k for k in os.environ if k.startswith("OPENBLAS"))
    for key in (*blas, "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        info[key] = os.environ.get(key, "unset")
    if not blas:
        info["OPENBLAS_*"] = "none set"
    if hasattr(os, "getloadavg"):
        info["load average (1, 5, 15 min) at start"] = _load()
    return info


def _load() -> str:
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


def _fmt(x: float | None, digits: int = 3) -> str:
    if x is None or not math.isfinite(x):
        return "–"
    return f"{x:,.0f}" if abs(x) >= 10 ** digits else f"{x:.{digits}g}"


_COLUMNS = ("#", "measurement", "value", "unit", "ratio", "ratio of", "target", "status", "note")


def _cells(row: Row) -> tuple[str, ...]:
    return (row.key, row.name, _fmt(row.value), row.unit, _fmt(row.ratio), row.ratio_of,
            row.target, row.status, row.note)


def format_table(rows: list[Row]) -> str:
    """The rows as a plain-text table (the notes left out)."""
    cells = [_COLUMNS[:-1], *(_cells(r)[:-1] for r in rows)]
    width = [max(len(c[i]) for c in cells) for i in range(len(cells[0]))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(line, width, strict=True)).rstrip()
                     for line in cells)


def markdown(report: BenchReport, command: str) -> str:
    """``BENCHMARKS.md``: the table, the method, the machine and the exact command."""
    cfg = report.config
    lines = ["# Benchmarks", "",
             f"Measured by `crawler bench` (`crawler_env/benchmarks.py`) on {report.started}, "
             f"{report.wall_s:.0f} s in all{' (--quick sizes)' if cfg.quick else ''}: "
             f"{cfg.repeats} interleaved rounds per section after a warm-up round. PASS/MISS "
             "compare with the targets; INFO rows have none.", "",
             "## Results", "", "| " + " | ".join(_COLUMNS) + " |",
             "|" + "|".join("---" for _ in _COLUMNS) + "|"]
    lines += ["| " + " | ".join(_cells(r)) + " |" for r in report.rows]
    lines += ["", "## How it is measured", "", METHOD.rstrip(), "", "## Machine", ""]
    lines += [f"- {k}: {v}" for k, v in report.machine.items()]
    lines += ["", "## Command", "", "```", command, "```", ""]
    return "\n".join(lines)


def write_markdown(report: BenchReport, path: str | os.PathLike[str], command: str) -> Path:
    """Write ``markdown(report, command)`` to ``path`` atomically."""
    with atomic_open(path, encoding="utf-8") as fh:
        fh.write(markdown(report, command))
    return Path(path)
