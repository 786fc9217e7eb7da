"""One evaluation for every env: ``crawler evaluate --env ID --controller NAME``.

Each env with held-out episodes has one ``EnvEvaluation`` in ``EVALUATIONS``: how many
episodes it runs by default and at most, the jobs (batch items of ``crawler_env.runs.batch``)
for a controller, the function that runs one, and the summary. Every summary has ``overall``
(its ``success_rate`` where the task has a success) and ``episodes``, the per-episode list:

* ``CrawlerReconfigure-v1``: the held-out tasks of ``evaluation.held_out_tasks``, the same
  number from each corrector region 2, 1, 3, 4; the summary adds ``by_region``;
* ``CrawlerGoal-v0``, the goal-conditioned ``CrawlerGoalDict*`` ladder and ``CrawlerStages-v1``:
  the held-out goals of ``locomotion_eval.held_out_goals``, each at its env's tolerance;
* ``CrawlerLocomotion-v0``: the forward task, one episode per seed of
  ``locomotion_eval.FORWARD_SEEDS`` (it starts from the same state every time: no success,
  speed, slip and cost of transport).

A new env's evaluation is one ``EnvEvaluation`` here.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from crawler_env import ENV_ID, GOAL_ENV_ID, LOCOMOTION_ENV_ID
from crawler_env.control.registry import GOAL_DICT, STAGE_ENVS
from crawler_env.runs import evaluation as reconfigure
from crawler_env.runs import locomotion_eval as locomotion


@dataclass(frozen=True)
class EnvEvaluation:
    """How one env's controllers are evaluated.

    Attributes:
        env_id: The env.
        episodes: What its episodes are (for ``--help`` and the report).
        default_episodes: Episodes of ``crawler evaluate`` without ``--episodes``.
        episode_range: The allowed ``--episodes``, (lowest, highest).
        jobs: ``jobs(controller, episodes, model)``: the batch items.
        run_job: Runs one item (in any process) and returns its metrics.
        summarize: The metrics of every item -> ``{"overall": ..., "episodes": [...]}``.
    """

    env_id: str
    episodes: str
    default_episodes: int
    episode_range: tuple[int, int]
    jobs: Callable[[str, int, str | None], list]
    run_job: Callable[[Any], Any]
    summarize: Callable[[Sequence[Any]], dict]

    def check_episodes(self, episodes: int) -> int:
        """``episodes`` if it lies in ``episode_range``, else a ValueError naming the range."""
        lo, hi = self.episode_range
        if not lo <= episodes <= hi:
            raise ValueError(
                f"--episodes={episodes} is outside the allowed range [{lo}, {hi}] "
                f"for {self.env_id} ({self.episodes})"
            )
        return episodes


def _reconfigure_jobs(controller: str, episodes: int, model: str | None) -> list:
    tasks = reconfigure.held_out_tasks(n_per_region=max(1, episodes // 4))
    return reconfigure.episode_jobs(controller, tasks, model)


def _goal_jobs(env_id: str) -> Callable[[str, int, str | None], list]:
    def jobs(controller: str, episodes: int, model: str | None) -> list:
        return [
            locomotion.LocomotionJob(controller, env_id, goal, 0, model)
            for goal in locomotion.held_out_goals(episodes)
        ]

    return jobs


def _forward_jobs(controller: str, episodes: int, model: str | None) -> list:
    return [
        locomotion.LocomotionJob(controller, LOCOMOTION_ENV_ID, None, seed, model)
        for seed in locomotion.FORWARD_SEEDS[:episodes]
    ]


def _locomotion_summary(key: str) -> Callable[[Sequence[Any]], dict]:
    def summarize(metrics: Sequence[Any]) -> dict:
        return {
            "overall": locomotion.summarize(metrics)[key],
            "episodes": locomotion.as_dicts(metrics),
        }

    return summarize


EVALUATIONS: dict[str, EnvEvaluation] = {
    ENV_ID: EnvEvaluation(
        ENV_ID,
        "held-out tasks of the paper's family, split evenly over the corrector regions 2, 1, 3, 4",
        100,
        (4, 4 * reconfigure.MAX_PER_REGION),
        _reconfigure_jobs,
        reconfigure.run_job,
        reconfigure.summarize,
    ),
    **{
        env_id: EnvEvaluation(
            env_id,
            "held-out goals drawn with a fixed seed from the env's distribution",
            40,
            (1, 1000),
            _goal_jobs(env_id),
            locomotion.run_job,
            _locomotion_summary("goal"),
        )
        for env_id in (GOAL_ENV_ID, *GOAL_DICT, *STAGE_ENVS)
    },
    LOCOMOTION_ENV_ID: EnvEvaluation(
        LOCOMOTION_ENV_ID,
        "the forward task from its one start state",
        len(locomotion.FORWARD_SEEDS),
        (1, len(locomotion.FORWARD_SEEDS)),
        _forward_jobs,
        locomotion.run_job,
        _locomotion_summary("forward"),
    ),
}
"""The evaluation of every env that has held-out episodes, by env id."""


def evaluate_on(
    env_id: str,
    controller: str,
    *,
    episodes: int | None = None,
    model: str | None = None,
    backend=None,
    progress: bool | str = False,
) -> dict:
    """Evaluate the registered ``controller`` on ``env_id``'s held-out episodes (on
    ``backend``: this process by default); return the env's summary with ``env_id``,
    ``controller`` and ``episodes`` (the per-episode list)."""
    from crawler_env.runs.batch import LOCAL, run_batch

    if env_id not in EVALUATIONS:
        raise ValueError(f"no evaluation for {env_id!r}; allowed: {sorted(EVALUATIONS)}")
    ev = EVALUATIONS[env_id]
    n = ev.check_episodes(ev.default_episodes if episodes is None else episodes)
    results = run_batch(
        ev.run_job, ev.jobs(controller, n, model), backend=backend or LOCAL, progress=progress
    )
    return {"env_id": env_id, "controller": controller, **ev.summarize(results)}
