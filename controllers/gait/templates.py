"""Parameterised gaits: what ``crawler optimize-gait`` searches, and the gait a file describes.

A template maps a few numbers (each within its range) to a gait description, the ``gait``
object of a gait file: ``{"kind": "periodic", "direction": ..., "phases": [...]}`` (a
``controllers.gait.periodic.PeriodicGait``) or ``{"kind": "step", ...}`` (a turn or shift
cycle, a ``controllers.gait.catalogue.Stepper``). ``gait_from_description`` makes the gait
from a description and refuses a missing or unknown field in one line. A new template is one
function and one line in ``TEMPLATES``. Pure numpy.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from controllers.gait.bound import LumpedChain, min_time_stage
from controllers.gait.catalogue import (
    GAITS,
    SETTLE_RANGE_S,
    STAGE_TIME_RANGE_S,
    GaitEntry,
    GaitFactory,
    GaitSettings,
    Stepper,
    largest_step,
    step_stages,
)
from controllers.gait.periodic import PHASE_LAWS, PeriodicGait, Phase
from controllers.gait.stages import ChainState, Gait
from controllers.validation import check_choice, check_scalar

X, F = True, False


@dataclass(frozen=True)
class Param:
    """One number of a template: its name, range and default (where the optimiser starts)."""

    name: str
    lo: float
    hi: float
    default: float


@dataclass(frozen=True)
class Template:
    """A family of gaits: ``describe(values)`` gives the gait file's ``gait`` object."""

    description: str
    params: tuple[Param, ...]
    describe: Callable[[dict[str, float]], dict[str, Any]]
    objectives: tuple[str, ...] = ("speed", "cost-of-transport")

    def values(self, x01: np.ndarray) -> dict[str, float]:
        """The parameters from a point of the unit box (clipped into it)."""
        x = np.clip(np.asarray(x01, dtype=float), 0.0, 1.0)
        return {
            p.name: p.lo + float(v) * (p.hi - p.lo) for p, v in zip(self.params, x, strict=True)
        }

    def unit(self, values: dict[str, float]) -> np.ndarray:
        """The point of the unit box of ``values`` (missing ones at their defaults)."""
        return np.array(
            [(values.get(p.name, p.default) - p.lo) / (p.hi - p.lo) for p in self.params]
        )

    @property
    def defaults(self) -> dict[str, float]:
        return {p.name: p.default for p in self.params}


def _phase(
    fixed: tuple[bool, ...],
    lengths: tuple[float, ...],
    v: dict[str, float],
    tag: str,
    law: str = "min-time",
) -> dict[str, Any]:
    out: dict[str, Any] = {"fixed": list(fixed), "lengths": [round(x, 6) for x in lengths]}
    out["law"] = law
    if law == "min-time":
        out["friction_use"] = v[f"friction_use_{tag}"]
        out["smooth"] = v.get(f"smooth_{tag}", 0.0)
    else:
        out["duration_s"] = v[f"duration_s_{tag}"]
    for key in ("settle_s", "coast_s", "lead_s"):
        out[key] = v.get(f"{key}_{tag}", 0.0)
    return out


def _timing(tag: str, law: str) -> tuple[Param, ...]:
    first = (
        Param(f"friction_use_{tag}", 0.5, 1.0, 0.7)
        if law == "min-time"
        else Param(f"duration_s_{tag}", 0.3, 2.0, 1.3)
    )
    smooth = (Param(f"smooth_{tag}", 0.0, 1.0, 0.0),) if law == "min-time" else ()
    return (
        first,
        *smooth,
        Param(f"settle_s_{tag}", 0.0, 0.3, 0.2 if law != "min-time" else 0.0),
        Param(f"coast_s_{tag}", 0.0, 0.3, 0.0),
        Param(f"lead_s_{tag}", 0.0, 0.2, 0.0),
    )


def _forward(phases: list[dict[str, Any]]) -> dict[str, Any]:
    return {"kind": "periodic", "direction": "forward", "phases": phases}


def _strokes(v: dict[str, float]) -> tuple[float, float]:
    """(short, long): the shares of the stroke around mid-stroke that ``stroke`` spans."""
    return 0.5 - v["stroke"] / 2, 0.5 + v["stroke"] / 2


def _inchworm(law: str) -> Callable[[dict[str, float]], dict[str, Any]]:
    def describe(v: dict[str, float]) -> dict[str, Any]:
        a, b = _strokes(v)
        return _forward(
            [
                _phase((X, F, F, F), (b, b, b), v, "reach", law),
                _phase((F, F, F, X), (a, a, a), v, "pull", law),
            ]
        )

    return describe


def _two_anchor(v: dict[str, float]) -> dict[str, Any]:
    a, b = _strokes(v)
    return _forward(
        [_phase((X, F, X, F), (b, a, b), v, "odd"), _phase((F, X, F, X), (a, b, a), v, "even")]
    )


def _wave(v: dict[str, float]) -> dict[str, Any]:
    a, b = _strokes(v)
    return _forward(
        [
            _phase((X, X, X, F), (a, a, b), v, "end"),
            _phase((X, X, F, X), (a, b, a), v, "mid"),
            _phase((X, F, X, X), (b, a, a), v, "mid"),
            _phase((F, X, X, X), (a, a, a), v, "end"),
        ]
    )


def _pairs(v: dict[str, float]) -> dict[str, Any]:
    a, b = _strokes(v)
    return _forward(
        [
            _phase((X, X, F, F), (b, b, b), v, "reach"),  # O1+O2 hold: O3, O4 advance
            _phase((F, F, X, X), (a, a, b), v, "pull"),  # O3+O4 hold: O1, O2 advance
            _phase((X, F, F, X), (b, a, a), v, "middle"),  # O1+O4 hold: O2, O3 advance
        ]
    )


def _caterpillar(v: dict[str, float]) -> dict[str, Any]:
    a, b = _strokes(v)
    return _forward(
        [
            _phase((X, X, F, F), (0.5, b, 0.5), v, "head"),  # O1+O2 hold: link 2 pushes O3, O4
            _phase((F, F, X, X), (0.5, a, 0.5), v, "tail"),  # O3+O4 hold: link 2 pulls O1, O2
        ]
    )


def _turn(law: str) -> Callable[[dict[str, float]], dict[str, Any]]:
    def describe(v: dict[str, float]) -> dict[str, Any]:
        return {
            "kind": "step",
            "dx_bl": 0.0,
            "dy_bl": 0.0,
            "dpsi_deg": v["dpsi_deg"],
            "swing_s": v["swing_s"],
            "bring_s": v["bring_share"] * v["swing_s"],
            "settle_s": v["settle_s"],
            "law": law,
        }

    return describe


_TURN = (
    Param("dpsi_deg", 10.0, 90.0, 45.0),
    Param("swing_s", 0.3, 6.0, 2.6),
    Param("bring_share", 0.2, 1.0, 0.5),
    Param("settle_s", 0.0, 0.3, 0.2),
)


_STROKE = Param("stroke", 0.3, 1.0, 1.0)
TEMPLATES: dict[str, Template] = {
    "inchworm": Template(
        "reach with the tail fixed, pull with the head fixed; minimum-time stages",
        (_STROKE, *_timing("reach", "min-time"), *_timing("pull", "min-time")),
        _inchworm("min-time"),
    ),
    "inchworm-quintic": Template(
        "the hand-written inchworm's pattern and rest-to-rest quintic law, its times free",
        (_STROKE, *_timing("reach", "quintic"), *_timing("pull", "quintic")),
        _inchworm("quintic"),
    ),
    "two-anchor": Template(
        "O1+O3 fixed (O2, O4 advance), then O2+O4 fixed (O1, O3 advance); minimum-time",
        (_STROKE, *_timing("odd", "min-time"), *_timing("even", "min-time")),
        _two_anchor,
    ),
    "pairs": Template(
        "two supports fixed in every phase: O1+O2 (the head reaches), O3+O4 (the tail "
        "follows), O1+O4 (the middle advances); minimum-time",
        (
            _STROKE,
            *_timing("reach", "min-time"),
            *_timing("pull", "min-time"),
            *_timing("middle", "min-time"),
        ),
        _pairs,
    ),
    "caterpillar": Template(
        "two neighbouring supports fixed in every phase, the link between them held: O1+O2 "
        "(link 2 extends, O3 and O4 advance), then O3+O4 (link 2 retracts, O1 and O2 follow); "
        "minimum-time",
        (_STROKE, *_timing("head", "min-time"), *_timing("tail", "min-time")),
        _caterpillar,
    ),
    "wave": Template(
        "three supports fixed, one advancing, head to tail; minimum-time",
        (_STROKE, *_timing("end", "min-time"), *_timing("mid", "min-time")),
        _wave,
    ),
    "turn": Template(
        "turn in place: O2+O3 fixed swing the ends, O1+O4 fixed bring the middle (quintic)",
        _TURN,
        _turn("quintic"),
        objectives=("turn-rate",),
    ),
    "turn-bang-bang": Template(
        "the turn with the bang-bang law (half the time accelerating, half braking)",
        _TURN,
        _turn("bang-bang"),
        objectives=("turn-rate",),
    ),
}
"""Gait families by name: ``crawler optimize-gait --gait NAME``."""


# --- a description to a gait ---------------------------------------------------------------------

PHASE_FIELDS = {f.name for f in dataclasses.fields(Phase)}
STEP_FIELDS = {"dx_bl", "dy_bl", "dpsi_deg", "swing_s", "bring_s", "settle_s", "law"}
KINDS = ("periodic", "step")


def _check_fields(where: str, obj: Any, allowed: set[str], required: set[str]) -> None:
    if not isinstance(obj, dict):
        raise ValueError(f"{where} must be an object, got {type(obj).__name__}")
    unknown = sorted(set(obj) - allowed)
    if unknown:
        raise ValueError(f"{where}: unknown field {unknown[0]!r}; allowed: {sorted(allowed)}")
    missing = sorted(required - set(obj))
    if missing:
        raise ValueError(f"{where}: missing field {missing[0]!r}")


def phase_from_description(j: int, d: Any) -> Phase:
    """``Phase`` of a phase object; the error names the phase and the field."""
    _check_fields(f"phase {j}", d, PHASE_FIELDS, {"fixed", "lengths", "law"})
    try:
        return Phase(
            fixed=tuple(d["fixed"]),
            lengths=tuple(d["lengths"]),
            **{k: v for k, v in d.items() if k not in ("fixed", "lengths")},
        )
    except (TypeError, ValueError) as exc:
        raise ValueError(f"phase {j}: {exc}") from None


def gait_from_description(
    description: Any, settings: GaitSettings, cycles: int, name: str = "gait file"
) -> Gait:
    """The gait a file's ``gait`` object describes, for ``cycles`` cycles (the minimum-time
    law plans with ``settings.chain``)."""
    if not isinstance(description, dict):
        raise ValueError(f"gait must be an object, got {type(description).__name__}")
    kind = check_choice("gait.kind", description.get("kind"), KINDS)
    if kind == "periodic":
        _check_fields("gait", description, {"kind", "direction", "phases"}, {"phases"})
        direction = check_choice(
            "gait.direction", description.get("direction", "forward"), ("forward", "backward")
        )
        phases = description["phases"]
        if not isinstance(phases, list) or not phases:
            raise ValueError("gait.phases must be a non-empty list of phases")
        return PeriodicGait(
            settings,
            tuple(phase_from_description(j, p) for j, p in enumerate(phases)),
            cycles=cycles,
            forward=direction == "forward",
            chain=settings.chain,
            name=name,
        )
    _check_fields("gait", description, STEP_FIELDS | {"kind"}, STEP_FIELDS)
    swing = check_scalar("gait.swing_s", description["swing_s"], *STAGE_TIME_RANGE_S)
    bring = check_scalar("gait.bring_s", description["bring_s"], STAGE_TIME_RANGE_S[0], swing)
    settle = check_scalar("gait.settle_s", description["settle_s"], *SETTLE_RANGE_S)
    law = check_choice("gait.law", description["law"], ("quintic", "linear", "bang-bang"))
    dpsi = math.radians(check_scalar("gait.dpsi_deg", description["dpsi_deg"], -90.0, 90.0))
    dx = check_scalar("gait.dx_bl", description["dx_bl"], -0.5, 0.5) * settings.body_length
    dy = check_scalar("gait.dy_bl", description["dy_bl"], -0.5, 0.5) * settings.body_length
    rate = abs(dpsi) / swing if dpsi else settings.turn_rate_rad_per_s
    stepping = replace(
        settings, stage_time_s=bring, settle_s=settle, law=law, turn_rate_rad_per_s=rate
    )
    return Stepper(stepping, dx_m=dx, dy_m=dy, dpsi_rad=dpsi, cycles=cycles, name=name)


# --- the turn's estimate -------------------------------------------------------------------------


def turn_rate_estimate(chain: LumpedChain, settings: GaitSettings) -> dict[str, float]:
    """An estimate (not a bound) of the fastest turn in place of the step pattern: the swing
    (O2, O3 fixed) and the bring (O1, O4 fixed) at their minimum times (``min_time_stage``
    along each support's straight path, every fixed support at its full friction cone,
    the centripetal forces left out), for every turn per cycle up to the largest that fits
    the strokes; the best Δψ / (T_swing + T_bring) and where it is reached."""
    mid = 0.5 * (np.asarray(settings.l_min_m) + np.asarray(settings.l_max_m))
    start = ChainState(np.zeros(2), mid, np.zeros(3))
    largest = largest_step(start, settings, 0.0, 0.0, math.radians(90.0)) * math.radians(90.0)
    best = {"turn_rate_deg_s": 0.0, "dpsi_deg": 0.0, "swing_s": 0.0, "bring_s": 0.0}
    for dpsi in np.linspace(largest / 40, largest, 40):
        swing, bring = step_stages(start, settings, 0.0, 0.0, float(dpsi), "estimate")
        p0 = start.points()
        mid_state = ChainState(
            swing.end_points(start)[0],
            np.asarray(swing.l_target_m),
            np.asarray(swing.phi_target_rad),
        )
        p1 = mid_state.points()
        p2 = ChainState(
            p1[0], np.asarray(bring.l_target_m), np.asarray(bring.phi_target_rad)
        ).points()
        t1, _ = min_time_stage(chain, swing.fixed, np.hypot(*(p1 - p0).T), 1.0)
        t2, _ = min_time_stage(chain, bring.fixed, np.hypot(*(p2 - p1).T), 1.0)
        rate = math.degrees(float(dpsi)) / (t1 + t2)
        if rate > best["turn_rate_deg_s"]:
            best = {
                "turn_rate_deg_s": rate,
                "dpsi_deg": math.degrees(float(dpsi)),
                "swing_s": t1,
                "bring_s": t2,
            }
    return best


# --- the shipped gaits -------------------------------------------------------------------------

SHIPPED_DIR = Path(__file__).with_name("shipped")
SHIPPED: dict[str, tuple[str, bool]] = {
    "inchworm-fast": ("inchworm-fast.json", False),
    "caterpillar-robust": ("caterpillar-robust.json", False),
    "turn-left-fast": ("turn-left-fast.json", False),
    "turn-right-fast": ("turn-left-fast.json", True),
}
"""The optimised gaits ``GAITS`` offers by name: the gait file each is read from, and whether
it is mirrored (the step the other way: a right turn from a left one)."""


def shipped_description(name: str) -> dict[str, Any]:
    """The ``gait`` object of a shipped gait (``SHIPPED[name]``)."""
    file, mirror = SHIPPED[name]
    d = dict(json.loads((SHIPPED_DIR / file).read_text())["gait"])
    if mirror:
        d["dpsi_deg"] = -d["dpsi_deg"]
        d["dy_bl"] = -d["dy_bl"]
    return d


def _shipped_factory(name: str) -> GaitFactory:
    def make(settings: GaitSettings, goal: tuple[float, float, float] | None, cycles: int) -> Gait:
        return gait_from_description(shipped_description(name), settings, cycles, name=name)

    return make


for _name, (_file, _mirror) in SHIPPED.items():
    _kind = json.loads((SHIPPED_DIR / _file).read_text())["gait"]["kind"]
    GAITS[_name] = GaitEntry(
        PeriodicGait if _kind == "periodic" else Stepper, _shipped_factory(_name)
    )


__all__ = [
    "KINDS",
    "PHASE_LAWS",
    "TEMPLATES",
    "Param",
    "Template",
    "gait_from_description",
    "phase_from_description",
]
