"""Sections 6 and 8 of ``crawler bench``: PPO training throughput with the training
script's defaults, on the reconfiguration, the locomotion and the goal-conditioned task, and
the stage env's decisions per second."""

from __future__ import annotations

from crawler_env.bench.common import (
    TARGET_TRAINING,
    BenchConfig,
    Row,
    cpu_times,
    measure_training_throughput,
    status,
    steal_share,
)


def bench_training(cfg: BenchConfig) -> list[Row]:
    """Section 6: PPO training throughput with the training script's defaults."""
    name, target = "PPO training, TrainArgs defaults", ">= 2,500"
    if cfg.training_steps == 0:
        return [
            Row(
                "6a",
                name,
                None,
                "steps/s",
                target=target,
                status="SKIP",
                note="skipped (training steps 0; --quick skips it by default)",
            )
        ]
    cpu_start = cpu_times()
    rate = measure_training_throughput(cfg.training_steps)
    if rate is None:
        return [
            Row(
                "6a",
                name,
                None,
                "steps/s",
                target=target,
                status="SKIP",
                note="not available yet: crawler_env.rl.train is missing",
            )
        ]
    steal = steal_share(cpu_start, cpu_times())  # the row most sensitive to the host's load
    note = f"n = {cfg.training_steps}: rate from runs of n and 2n steps"
    if steal is not None:
        note += f"; CPU steal {100 * steal:.1f} % during this row"
    return [
        Row(
            "6a",
            name,
            rate,
            "steps/s",
            rate / TARGET_TRAINING,
            "rate / target",
            target,
            status(rate >= TARGET_TRAINING),
            note,
        )
    ]


TARGET_LOCOMOTION_TRAINING = 2500.0  # PPO env steps per second


def bench_locomotion_training(cfg: BenchConfig) -> list[Row]:
    """Section 8: PPO on ``CrawlerLocomotion-v0`` and on the goal-conditioned
    ``CrawlerGoalDict-v0`` with the training script's defaults, and the stage env."""
    return (
        _training_row(cfg, "8a", "CrawlerLocomotion-v0")
        + _training_row(cfg, "8b", "CrawlerGoalDict-v0")
        + bench_stage_env(cfg)
    )


def _training_row(cfg: BenchConfig, key: str, env: str) -> list[Row]:
    name, target = f"PPO training, {env}, TrainArgs defaults", ">= 2,500"

    def skipped(note: str) -> list[Row]:
        return [Row(key, name, None, "steps/s", target=target, status="SKIP", note=note)]

    if cfg.training_steps == 0:
        return skipped("skipped (training steps 0; --quick skips it by default)")
    rate = measure_training_throughput(cfg.training_steps, env=env)
    if rate is None:
        return skipped("not available yet: crawler_env.rl.train is missing")
    return [
        Row(
            key,
            name,
            rate,
            "steps/s",
            rate / TARGET_LOCOMOTION_TRAINING,
            "rate / target",
            target,
            status(rate >= TARGET_LOCOMOTION_TRAINING),
            f"n = {cfg.training_steps}: rate from runs of n and 2n steps",
        )
    ]


def bench_stage_env(cfg: BenchConfig) -> list[Row]:
    """Row 8c: decisions per second of ``CrawlerStages-v1`` (each a primitive of two stages
    in closed-loop physics), drawn at random with a fixed seed."""
    import time

    import numpy as np

    import crawler_env

    decisions = max(4, cfg.steps // 25)
    env = crawler_env.make("CrawlerStages-v1")
    try:
        rng = np.random.default_rng(0)
        env.reset(seed=0)
        sim_s = 0.0
        start = time.perf_counter()
        for _ in range(decisions):
            *_, terminated, truncated, info = env.step(rng.uniform(-1, 1, 6).astype(np.float32))
            sim_s += info["elapsed_s"]
            if terminated or truncated:
                env.reset()
        wall = time.perf_counter() - start
    finally:
        env.close()
    return [
        Row(
            "8c",
            "CrawlerStages-v1 step: one primitive (two stages) in closed-loop physics",
            decisions / wall,
            "decisions/s",
            sim_s / wall,
            "simulated s / wall s",
            note=f"{decisions} random decisions, seed 0, one process",
        )
    ]
