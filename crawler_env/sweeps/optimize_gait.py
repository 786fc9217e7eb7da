"""``crawler optimize-gait``: CMA-ES over a gait template in closed-loop physics.

Every candidate is one point of a template's unit box (``controllers.gait.templates``): its
gait runs ``EVAL_CYCLES`` cycles in MuJoCo (``gait_file.run_gait_file``, on every plant of the
robust set when asked) through the batch runner (in this process, a process pool or Ray).
A candidate is feasible when no stage stopped and every fixed support of every plant stayed
within the slip bound; its value is the objective on the worst plant (speed [BL/s], turn
rate [deg/s], or cost of transport, which is minimised). CMA-ES (the ``cma`` package) minimises
the score: minus the value for a feasible candidate (the cost of transport itself), and
1 + the slip over the bound (10 more for a stopped gait) for an infeasible one, so that
every feasible candidate ranks above every infeasible one.
"""

from __future__ import annotations

import csv
import itertools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from controllers.gait.templates import TEMPLATES, Template
from controllers.validation import check_scalar
from crawler_env.common.io import atomic_path
from crawler_env.model.mismatch import Perturbation
from crawler_env.model.params import RobotParams
from crawler_env.runs.batch import LOCAL, Backend, run_batch
from crawler_env.runs.gait_file import GaitFile

OBJECTIVES = ("speed", "turn-rate", "cost-of-transport")
EVAL_CYCLES = 3
"""Cycles per evaluation (speeds over at least 3 cycles, from the start)."""
SLIP_BOUND_REL = 0.005
MAX_BUDGET = 5000
"""Most gait evaluations of one run (each plant of a robust run counts)."""
ROBUST_LEVEL = 0.3
"""± share of f_max, f_min and the masses of the robust set's plants."""
MAX_ROBUST_LEVEL = 0.9
FLOOR_SEED = 2020
"""The seed of the uneven floor's patches on the robust set's plants."""
SIGMA0 = 0.25


def robust_plants(level: float = ROBUST_LEVEL, floor_rel: float = 0.0) -> list[Perturbation | None]:
    """The nominal plant and the corners ±``level`` of f_max, f_min and every mass
    (2³ = 8 plants, each group scaled alike), each on an uneven floor of ±``floor_rel``
    (square patches, ``FLOOR_SEED``) when that is not 0."""
    check_scalar("robust level", level, 0.0, MAX_ROBUST_LEVEL)
    check_scalar("floor_rel", floor_rel, 0.0, MAX_ROBUST_LEVEL)
    out: list[Perturbation | None] = [None]
    for fmax, fmin, mass in itertools.product((1 - level, 1 + level), repeat=3):
        out.append(
            Perturbation(
                link_mass_scale=(mass,) * 3,
                support_mass_scale=(mass,) * 4,
                f_max_scale=(fmax,) * 4,
                f_min_scale=(fmin,) * 4,
                floor_friction_rel=floor_rel,
                floor_seed=FLOOR_SEED,
            )
        )
    return out


@dataclass(frozen=True)
class Candidate:
    """One evaluation: a template's values on one plant (a batch item)."""

    template: str
    values: tuple[tuple[str, float], ...]
    robot: RobotParams
    plant: Perturbation | None = None
    cycles: int = EVAL_CYCLES

    def gait_file(self, name: str | None = None) -> GaitFile:
        t = TEMPLATES[self.template]
        return GaitFile(
            name=name or self.template, robot=self.robot, gait=t.describe(dict(self.values))
        )


def measure(candidate: Candidate) -> dict[str, Any]:
    """Run a candidate (a batch item): speed, turn rate, slip, cost of transport."""
    from crawler_env.runs.gait_file import run_gait_file

    kwargs = None if candidate.plant is None else {"perturbation": candidate.plant}
    try:
        result = run_gait_file(candidate.gait_file(), cycles=candidate.cycles, env_kwargs=kwargs)
    except ValueError as exc:  # a phase the template made that the gait block refuses
        return {
            "speed": 0.0,
            "turn_rate": 0.0,
            "slip": math.inf,
            "cot": math.inf,
            "stopped": str(exc),
            "sim_time_s": 0.0,
        }
    s = result.summary()
    t = s["sim_time_s"]
    # the env starts the chain along +x: a gait that crawls backward has a negative speed
    signed = s["displacement_m"] * (1.0 if result.pose[-1, 0] >= result.pose[0, 0] else -1.0)
    return {
        "speed": signed / t / result.body_length_m,
        "turn_rate": s["heading_change_deg_per_cycle"] * result.cycles / t,
        "slip": s["max_slip_fixed_rel"],
        "cot": s["cost_of_transport"] if s["cost_of_transport"] is not None else math.inf,
        "stopped": s["stopped"],
        "sim_time_s": t,
        "friction_use": max((st["friction_use"] for st in s["stages"]), default=0.0),
    }


def combine(measures: list[dict[str, Any]]) -> dict[str, Any]:
    """One candidate's measures over its plants: the worst of each."""
    return {
        "speed": min(m["speed"] for m in measures),
        "turn_rate": min(abs(m["turn_rate"]) for m in measures),
        "slip": max(m["slip"] for m in measures),
        "cot": max(m["cot"] for m in measures),
        "stopped": next((m["stopped"] for m in measures if m["stopped"]), None),
        "nominal_slip": measures[0]["slip"],
        "friction_use": max(m.get("friction_use", 0.0) for m in measures),
        "nominal_speed": measures[0]["speed"],
        "nominal_turn_rate": abs(measures[0]["turn_rate"]),
    }


def value_of(m: dict[str, Any], objective: str) -> float:
    """The objective's value: BL/s, deg/s, or the cost of transport."""
    return {"speed": m["speed"], "turn-rate": m["turn_rate"], "cost-of-transport": m["cot"]}[
        objective
    ]


def feasible(m: dict[str, Any], slip_bound_rel: float, objective: str) -> bool:
    """No stage stopped, the gait moves, every plant's fixed supports within
    ``slip_bound_rel`` and the nominal plant's within ``SLIP_BOUND_REL``."""
    moves = m["turn_rate"] > 0 if objective == "turn-rate" else m["speed"] > 0
    return (
        m["stopped"] is None
        and m["slip"] <= slip_bound_rel
        and m["nominal_slip"] <= SLIP_BOUND_REL
        and moves
    )


def score(m: dict[str, Any], objective: str, slip_bound_rel: float) -> float:
    """What CMA-ES minimises (the module's docstring)."""
    if feasible(m, slip_bound_rel, objective):
        v = value_of(m, objective)
        return v if objective == "cost-of-transport" else -v
    slip = m["slip"] if math.isfinite(m["slip"]) else 100.0
    return 1.0 + min(slip / slip_bound_rel, 100.0) + (10.0 if m["stopped"] else 0.0)


@dataclass
class Evaluation:
    """One candidate, measured."""

    index: int
    generation: int
    values: dict[str, float]
    measures: dict[str, Any]
    score: float
    feasible: bool


@dataclass
class OptimizationResult:
    """A run of ``optimize``: every evaluation and the best feasible one."""

    template: str
    objective: str
    robot: RobotParams
    robust: bool
    robust_level: float = ROBUST_LEVEL
    floor_rel: float = 0.0
    evaluations: list[Evaluation] = field(default_factory=list)
    interrupted: bool = False
    wall_s: float = 0.0

    @property
    def plants(self) -> int:
        """Plants each candidate runs on."""
        return len(robust_plants(self.robust_level, self.floor_rel)) if self.robust else 1

    @property
    def best(self) -> Evaluation | None:
        ok = [e for e in self.evaluations if e.feasible]
        return min(ok, key=lambda e: e.score) if ok else None

    def gait_file(self, name: str) -> GaitFile | None:
        """The best feasible gait as a gait file, with how it was found."""
        best = self.best
        if best is None:
            return None
        t = TEMPLATES[self.template]
        found = {
            "template": self.template,
            "objective": self.objective,
            "robust": self.robust,
            **(
                {"robust_level": self.robust_level, "floor_rel": self.floor_rel}
                if self.robust
                else {}
            ),
            "evaluations": len(self.evaluations),
            "values": best.values,
            "measured": {k: v for k, v in best.measures.items() if k != "stopped"},
            "slip_bound_rel": slip_bound_for(self.robust),
        }
        return GaitFile(name=name, robot=self.robot, gait=t.describe(best.values), found=found)


def slip_bound_for(robust: bool) -> float:
    """The slip bound a candidate must keep: 0.5 % of l^0, 1 % on the robust set's plants."""
    return 2 * SLIP_BOUND_REL if robust else SLIP_BOUND_REL


def check_search(
    template: str,
    objective: str,
    budget: int,
    robust: bool = False,
    robust_level: float = ROBUST_LEVEL,
    floor_rel: float = 0.0,
) -> list[Perturbation | None]:
    """The plants each candidate runs on, once the template, objective and budget are
    checked (one line naming the value and what is allowed; before any work)."""
    if template not in TEMPLATES:
        raise ValueError(f"unknown gait template {template!r}; allowed: {sorted(TEMPLATES)}")
    objectives = TEMPLATES[template].objectives
    if objective not in objectives:
        raise ValueError(
            f"--objective {objective} does not fit the {template} template; allowed: "
            f"{', '.join(objectives)}"
        )
    plants: list[Perturbation | None] = robust_plants(robust_level, floor_rel) if robust else [None]
    n = len(plants)
    if budget < 2 * n:
        raise ValueError(
            f"--budget {budget} is below two candidates' evaluations ({2 * n} with {n} "
            f"plant{'s' if n > 1 else ''} each)"
        )
    return plants


def optimize(
    template: str,
    objective: str,
    *,
    robot: RobotParams | None = None,
    budget: int = 200,
    backend: Backend = LOCAL,
    robust: bool = False,
    robust_level: float = ROBUST_LEVEL,
    floor_rel: float = 0.0,
    seed: int = 0,
    start: dict[str, float] | None = None,
    on_evaluation: Callable[[Evaluation], None] | None = None,
    result: OptimizationResult | None = None,
) -> OptimizationResult:
    """CMA-ES over ``template`` for ``objective`` with at most ``budget`` gait evaluations
    (each plant counts), starting from the template's defaults (or ``start``); ``robust``:
    on ``robust_plants(robust_level, floor_rel)``.

    Ctrl-C ends the search after the evaluations in flight: the result holds what was
    measured, ``interrupted`` set. ``result``: the object to fill (what was measured stays
    with the caller if the search fails)."""
    import cma

    plants = check_search(template, objective, budget, robust, robust_level, floor_rel)
    t: Template = TEMPLATES[template]
    robot = robot or RobotParams()
    bound = slip_bound_for(robust)
    per_candidate = len(plants)
    x0 = t.unit(start or t.defaults)
    popsize = max(2, min(4 + int(3 * math.log(len(t.params))), budget // per_candidate))
    es = cma.CMAEvolutionStrategy(
        np.clip(x0, 0.01, 0.99),
        SIGMA0,
        {"bounds": [0.0, 1.0], "popsize": popsize, "seed": seed + 1, "verbose": -9},
    )
    if result is None:
        result = OptimizationResult(template, objective, robot, robust, robust_level, floor_rel)
    begin = time.perf_counter()
    generation = 0
    try:
        first = True
        while (len(result.evaluations) + popsize) * per_candidate <= budget:
            xs = es.ask()
            if first:  # the hand-written values are the first candidate
                xs[0] = np.clip(x0, 0.0, 1.0)
                first = False
            values = [t.values(x) for x in xs]
            items = [
                Candidate(template, tuple(v.items()), robot, plant)
                for v in values
                for plant in plants
            ]
            measured = run_batch(measure, items, backend=backend)
            scores = []
            for i, v in enumerate(values):
                m = combine(measured[i * per_candidate : (i + 1) * per_candidate])
                s = score(m, objective, bound)
                e = Evaluation(
                    len(result.evaluations), generation, v, m, s, feasible(m, bound, objective)
                )
                result.evaluations.append(e)
                scores.append(s)
                if on_evaluation is not None:
                    on_evaluation(e)
            es.tell(xs, scores)
            generation += 1
    except KeyboardInterrupt:
        result.interrupted = True
    finally:
        result.wall_s = time.perf_counter() - begin
    return result


def read_history(
    path: str | Path, template: str, objective: str, robot: RobotParams, robust: bool = False
) -> OptimizationResult:
    """The evaluations of a ``history.csv`` (``write_history``), to plot them again."""
    t = TEMPLATES[template]
    out = OptimizationResult(template, objective, robot, robust)
    with open(path, newline="") as fh:
        for row in csv.DictReader(fh):
            measures: dict[str, Any] = {
                k: float(row[k]) for k in ("speed", "turn_rate", "slip", "cot", "friction_use")
            }
            measures["stopped"] = row["stopped"] or None
            out.evaluations.append(
                Evaluation(
                    int(row["evaluation"]),
                    int(row["generation"]),
                    {p.name: float(row[p.name]) for p in t.params},
                    measures,
                    float(row["score"]),
                    row["feasible"] == "True",
                )
            )
    return out


def write_history(result: OptimizationResult, path: str | Path) -> Path:
    """A CSV row per evaluation: its generation, values, measures, score."""
    t = TEMPLATES[result.template]
    names = [p.name for p in t.params]
    keys = ["speed", "turn_rate", "slip", "cot", "friction_use", "stopped"]
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["evaluation", "generation", *names, *keys, "score", "feasible"])
        for e in result.evaluations:
            w.writerow(
                [
                    e.index,
                    e.generation,
                    *(e.values[n] for n in names),
                    *(e.measures.get(k) for k in keys),
                    e.score,
                    e.feasible,
                ]
            )
    return Path(path)


def plot_convergence(result: OptimizationResult, path: str | Path, baseline: float | None) -> Path:
    """Every candidate's value (feasible: dots, infeasible: crosses) and the best feasible so
    far against the evaluations; ``baseline``: the first candidate's value (the template's
    defaults, or ``--start``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    xs = [e.index for e in result.evaluations]
    vals = [value_of(e.measures, result.objective) for e in result.evaluations]
    ok = [e.feasible for e in result.evaluations]
    minimise = result.objective == "cost-of-transport"
    ax.plot(
        [x for x, f in zip(xs, ok, strict=True) if f],
        [v for v, f in zip(vals, ok, strict=True) if f],
        ".",
        color="tab:blue",
        label="feasible candidate",
    )
    ax.plot(
        [x for x, f in zip(xs, ok, strict=True) if not f],
        [v for v, f in zip(vals, ok, strict=True) if not f],
        "x",
        color="tab:red",
        ms=4,
        alpha=0.5,
        label="slip over the bound or stopped",
    )
    best, curve = None, []
    for v, f in zip(vals, ok, strict=True):
        if f and (best is None or (v < best if minimise else v > best)):
            best = v
        curve.append(np.nan if best is None else best)
    ax.plot(xs, curve, "-", color="k", lw=1.5, label="best feasible")
    if baseline is not None:
        ax.axhline(baseline, color="0.5", ls="--", lw=1, label="start (the template's defaults)")
    unit = {
        "speed": "speed [BL/s]",
        "turn-rate": "turn rate [deg/s]",
        "cost-of-transport": "cost of transport",
    }[result.objective]
    ax.set_xlabel("gait evaluations")
    ax.set_ylabel(unit)
    finite = [v for v in vals if math.isfinite(v)]
    if finite:
        lo, hi = min(finite), max(finite)
        ax.set_ylim(lo - 0.05 * (hi - lo + 1e-9), hi + 0.05 * (hi - lo + 1e-9))
    ax.set_title(
        f"optimize-gait {result.template} ({result.objective}"
        f"{', robust' if result.robust else ''}): CMA-ES, {len(xs)} evaluations",
        fontsize=10,
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return Path(path)
