"""Least-time goal seeking: an A* search over the gait library's primitives on a pose lattice.

The planner looks for the sequence of primitives (``controllers.gait.primitives``: crawl
forward or backward by a distance, turn in place, shift sideways, and the fine approach at
the end) that brings the robot to a goal pose in the least time, as a car-like robot's
planner strings forward and reverse arcs (Reeds-Shepp) or a state-lattice planner its motion
primitives. Each primitive's duration is the one the gait block plans for it, built by the
same stage builders from the chain at mid-stroke (``PrimitiveCosts``): the minimum-time law
of the crawl where the timing has it, the quintic and the turn rate of the steps, the pads'
switching. A chooser runs the plan's first primitive, measures where the robot ended, and
plans again: the replanning from the measured state that the gait block does at every
stage.

Search. A node is the goal in the robot's frame (Δx, Δy, Δψ), keyed on a lattice of
``position_step_m`` and ``heading_step_rad``; an edge is one primitive (its displacement in
the robot's frame, the quasi-static kinematics) costing its duration. A node within
``near_bl`` of the goal ends the plan with goto's fine approach, costing its turns of
``approach_turn_deg`` until the heading is within that, then two steps. The heuristic,
max(distance beyond the approach's reach / the fastest crawl, heading error beyond
``approach_turn_deg`` / the fastest turn), never overestimates the time left, so the plan is
the least-time one on the lattice (``weight`` > 1: at most that many times it). Pure numpy.
"""

from __future__ import annotations

import functools
import heapq
import math
from dataclasses import dataclass, field

import numpy as np

from controllers.gait.catalogue import GaitSettings
from controllers.gait.primitives import (
    DEFAULT_STAGE_LAW,
    STAGE_LAWS,
    Primitive,
    PrimitiveGait,
    PrimitiveScales,
    PrimitiveTiming,
)
from controllers.gait.stages import ChainState, Stage
from controllers.validation import check_int, check_scalar


@dataclass(frozen=True)
class LatticeSettings:
    """The lattice and the primitive set of the search.

    Attributes:
        position_step_m, heading_step_rad: The lattice's spacing (two plans that reach the
            same cell are one).
        crawl_shares: The crawls it tries, as shares of ``PrimitiveScales.crawl_max_bl``, each
            forward and backward; the last crawl of a plan may be any length (to the cell).
        turns_deg: The turns in place it tries, each both ways (at most the step's limit).
        shifts_bl: The sideways shifts it tries, each both ways [BL].
        near_bl: Within this of the goal [BL] the approach ends the plan.
        approach_turn_deg: The approach's largest turn before its step onto the goal (goto's
            ``max_turn_rad``).
        max_expansions: The search stops after this many nodes (then the best plan found
            so far towards the goal, by time plus heuristic).
        weight: The heuristic's weight (weighted A*): a plan found costs at most this times
            the least-time plan on the lattice; 1 is plain A*.
    """

    position_step_m: float = 0.02
    heading_step_rad: float = math.radians(7.5)
    crawl_shares: tuple[float, ...] = (0.25, 0.5, 0.75, 1.0)
    turns_deg: tuple[float, ...] = (15.0, 30.0, 45.0)
    shifts_bl: tuple[float, ...] = (0.1, 0.2)
    near_bl: float = 0.1
    approach_turn_deg: float = 45.0
    max_expansions: int = 20_000
    weight: float = 1.0

    def __post_init__(self) -> None:
        check_scalar("position_step_m", self.position_step_m, 1e-4, 0.1)
        check_scalar("heading_step_rad", self.heading_step_rad, 1e-3, 0.5)
        for name, values, hi in (
            ("crawl_shares", self.crawl_shares, 1.0),
            ("turns_deg", self.turns_deg, 90.0),
            ("shifts_bl", self.shifts_bl, 1.0),
        ):
            if not values:
                raise ValueError(f"{name} needs at least one value")
            for i, v in enumerate(values):
                check_scalar(f"{name}[{i}]", v, 0.0, hi, lo_open=True)
        check_scalar("near_bl", self.near_bl, 0.0, 2.0, lo_open=True)
        check_scalar("approach_turn_deg", self.approach_turn_deg, 0.0, 180.0)
        check_int("max_expansions", self.max_expansions, 1, 10_000_000)
        check_scalar("weight", self.weight, 1.0, 10.0)


def _stage_s(stage: Stage, settings: GaitSettings, before: tuple[bool, ...]) -> float:
    return settings.switch_wait_s(before, stage.fixed) + stage.total_s


def _end_state(start: ChainState, stage: Stage) -> ChainState:
    pts = stage.end_points(start)
    return ChainState(pts[0], np.asarray(stage.l_target_m), np.asarray(stage.phi_target_rad))


@dataclass(frozen=True)
class PrimitiveCosts:
    """The duration of each primitive as the gait block plans it, from the straight chain at
    mid-stroke (both stages built by ``PrimitiveGait`` with ``timing``; the pads' switching
    waits of ``settings`` between them and from every pad fixed)."""

    settings: GaitSettings
    scales: PrimitiveScales = field(default_factory=PrimitiveScales)
    timing: PrimitiveTiming = STAGE_LAWS[DEFAULT_STAGE_LAW]

    def duration_s(self, primitive: Primitive) -> float:
        """The primitive's two stages, their settles and switching [s]."""
        return _duration_s(self, primitive)

    @functools.cached_property
    def crawl_speed_m_s(self) -> float:
        """The fastest crawl per second of any the search tries (for the heuristic)."""
        bl = self.settings.body_length
        d = self.scales.crawl_max_bl * bl
        return max(
            abs(share * d) / self.duration_s(Primitive("crawl", distance_m=share * d))
            for share in (0.25, 0.5, 0.75, 1.0)
        )

    @functools.cached_property
    def turn_rate_rad_s(self) -> float:
        """The fastest turn per second of a step (for the heuristic)."""
        big = math.radians(self.scales.turn_max_deg)
        return max(
            share * big / self.duration_s(Primitive("step", dpsi_rad=share * big))
            for share in (0.25, 0.5, 0.75, 1.0)
        )


@functools.lru_cache(maxsize=4096)
def _duration_s(costs: PrimitiveCosts, primitive: Primitive) -> float:
    s = costs.settings
    mid = 0.5 * (np.asarray(s.l_min_m) + np.asarray(s.l_max_m))
    start = ChainState(np.zeros(2), mid, np.zeros(3))
    gait = PrimitiveGait(s, primitive, timing=costs.timing)
    total, state = 0.0, start
    fixed: tuple[bool, ...] = (True,) * 4
    for index in range(2):
        stage = gait.stage(index, state)
        if stage is None:
            break
        total += _stage_s(stage, s, fixed)
        fixed, state = stage.fixed, _end_state(state, stage)
    return total


def _move(
    error: tuple[float, float, float], dx: float, dy: float, dpsi: float
) -> tuple[float, float, float]:
    """The goal in the robot's frame after the robot moved by (dx, dy, dψ) in it."""
    gx, gy, gpsi = error
    c, s = math.cos(dpsi), math.sin(dpsi)
    x, y = gx - dx, gy - dy
    return (c * x + s * y, -s * x + c * y, (gpsi - dpsi + math.pi) % (2.0 * math.pi) - math.pi)


@dataclass(frozen=True)
class Plan:
    """A plan: its primitives, their summed duration [s], and the nodes the search expanded."""

    primitives: tuple[Primitive, ...]
    duration_s: float
    expansions: int
    complete: bool  # False: the search stopped at ``max_expansions``


def plan(
    error: tuple[float, float, float],
    costs: PrimitiveCosts,
    lattice: LatticeSettings = LatticeSettings(),
) -> Plan:
    """The least-time sequence of primitives from the robot to the goal ``error`` (the goal
    in the robot's frame: Δx, Δy [m], Δψ [rad]), ending with the approach.

    Raises:
        ValueError: a non-finite error (naming it).
    """
    for name, v in zip(("dx_m", "dy_m", "dpsi_rad"), error, strict=True):
        if not math.isfinite(v):
            raise ValueError(f"the goal error's {name} must be finite, got {v!r}")
    bl = costs.settings.body_length
    near = lattice.near_bl * bl
    approach_turn = math.radians(lattice.approach_turn_deg)
    step_s = costs.duration_s(Primitive("step", dx_m=0.5 * near))
    turn_s = costs.duration_s(Primitive("step", dpsi_rad=approach_turn))

    def approach_s(e: tuple[float, float, float]) -> float:
        """The approach as goto does it: turns of ``approach_turn`` until the heading is
        within it, then a step onto the goal and one more to correct it."""
        turns = max(0, math.ceil((abs(e[2]) - approach_turn) / approach_turn - 1e-9))
        return turns * turn_s + 2.0 * step_s

    v, w = costs.crawl_speed_m_s, costs.turn_rate_rad_s
    crawl_max = costs.scales.crawl_max_bl * bl
    edges: list[tuple[Primitive, tuple[float, float, float], float]] = []
    for share in lattice.crawl_shares:
        for sign in (1.0, -1.0):
            p = Primitive("crawl", distance_m=sign * share * crawl_max)
            edges.append((p, (p.distance_m, 0.0, 0.0), costs.duration_s(p)))
    for deg in lattice.turns_deg:
        for sign in (1.0, -1.0):
            p = Primitive("step", dpsi_rad=sign * math.radians(min(deg, costs.scales.turn_max_deg)))
            edges.append((p, (0.0, 0.0, p.dpsi_rad), costs.duration_s(p)))
    for share in lattice.shifts_bl:
        for sign in (1.0, -1.0):
            dy = sign * min(share, costs.scales.step_max_bl) * bl
            p = Primitive("step", dy_m=dy)
            edges.append((p, (0.0, dy, 0.0), costs.duration_s(p)))

    def heuristic(e: tuple[float, float, float]) -> float:
        distance = max(0.0, math.hypot(e[0], e[1]) - near)
        turn = max(0.0, abs(e[2]) - approach_turn)
        return max(distance / v, turn / w)

    def key(e: tuple[float, float, float]) -> tuple[int, int, int]:
        return (
            round(e[0] / lattice.position_step_m),
            round(e[1] / lattice.position_step_m),
            round(e[2] / lattice.heading_step_rad),
        )

    def done(e: tuple[float, float, float]) -> bool:
        return math.hypot(e[0], e[1]) <= near

    start = (float(error[0]), float(error[1]), float(error[2]))
    counter = 0
    frontier: list[tuple[float, int, float, tuple[float, float, float], tuple[Primitive, ...]]]
    eps = lattice.weight
    frontier = [(eps * heuristic(start), counter, 0.0, start, ())]
    best_g: dict[tuple[int, int, int], float] = {key(start): 0.0}
    best_partial = frontier[0]
    expansions = 0
    while frontier and expansions < lattice.max_expansions:
        f, _, g, e, path = heapq.heappop(frontier)
        if g > best_g.get(key(e), math.inf) + 1e-12:
            continue
        if done(e):
            return Plan((*path, Primitive("approach")), g + approach_s(e), expansions, True)
        expansions += 1
        if heuristic(e) < heuristic(best_partial[3]):
            best_partial = (f, 0, g, e, path)
        # a crawl that ends the trip: along the heading (or against it) to the goal's
        # distance, when the goal lies on that line within one crawl
        along, across = e[0], e[1]
        if abs(across) <= near and near < abs(along) <= crawl_max + near:
            p = Primitive("crawl", distance_m=along - math.copysign(0.5 * near, along))
            candidates = [*edges, (p, (p.distance_m, 0.0, 0.0), costs.duration_s(p))]
        else:
            candidates = edges
        for p, (dx, dy, dpsi), cost in candidates:
            nxt = _move(e, dx, dy, dpsi)
            k = key(nxt)
            g2 = g + cost
            if g2 < best_g.get(k, math.inf) - 1e-12:
                best_g[k] = g2
                counter += 1
                heapq.heappush(frontier, (g2 + eps * heuristic(nxt), counter, g2, nxt, (*path, p)))
    path = best_partial[4] or (edges[0][0],)
    return Plan(tuple(path), best_partial[2], expansions, False)


__all__ = ["LatticeSettings", "Plan", "PrimitiveCosts", "plan"]
