"""``goto-planned``: the goal-seeking gait block with the least-time planner.

At every primitive's end, from the measured chain, the gait plans the least-time sequence of
the gait library's primitives to the goal (``controllers.gait.lattice.plan``: crawls forward
and backward of any length, turns and shifts of any size, the fine approach) and runs the
first one's stages (``PrimitiveGait``, the crawl at its minimum time). It is ``Goto`` with the
search in place of the rules (turn towards the goal, crawl, turn, step): the replanning from
the measured state after every primitive is the same, and so are the tolerances and the
message module's smaller step in place of a refused swing. Registering the module adds
``goto-planned`` to ``GAITS``. Pure numpy.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from controllers.gait.catalogue import GAITS, GaitEntry, GaitFactory, GaitSettings, Goto
from controllers.gait.lattice import LatticeSettings, PrimitiveCosts, plan
from controllers.gait.primitives import Primitive, PrimitiveGait, PrimitiveTiming, crawl_timing
from controllers.gait.stages import ChainState, GaitBase, Stage

GOTO_FRICTION_USE = 0.8
"""The share of the fixed support's cone goto-planned's crawl plans with ..."""
GOTO_SETTLE_S = 0.05
"""... and the settle after each of its two stages, before the pads switch: the chain at rest
before the other end is fixed. Measured with ``scripts/goto_planned_timing.py`` on the 40
held-out goals and the 20 of ``crawler goto-random`` (every one reached; mean time of the
40 and of the 20, the largest slip of a fixed support in any stage [% of l^0]):

| crawl | 40 goals | 20 goals | max slip |
|---|---|---|---|
| 0.70, inchworm-fast's settle (0-0.01 s: the stage envs') | 21.8 s | 20.3 s | 1.06 |
| 0.60, the same settle | 24.7 s | 23.2 s | 0.91 |
| 0.70, 0.05 s | 21.9 s | 20.6 s | 0.78 |
| **0.80, 0.05 s** | **20.5 s** | **18.8 s** | **0.80** |
| 0.80, 0.10 s | 21.1 s | 19.7 s | 0.82 |
| 0.85, 0.05 s | 20.1 s | 18.8 s | 1.08 (33 of 60 above 1 %) |

Without a settle, a reach that starts while the chain still moves from the pull loads its one
fixed support beyond the cone the law planned for."""
GOTO_TIMING = crawl_timing(GOTO_FRICTION_USE, GOTO_SETTLE_S)
"""goto-planned's primitives: the crawl at its minimum time as above, the steps the quintic."""


@dataclass
class PlannedGoto(GaitBase):
    """Reach the pose ``goal`` (x, y, heading) on an open plane in the least time the
    primitives allow.

    Args:
        settings: The gait block's settings (its ``chain`` for the crawl's minimum time).
        goal: The goal pose in the current stage's frame (the gait controller sets it at
            every stage).
        tol_bl, tol_rad: Done within these of the goal (``Goto``'s).
        max_stages: Done after this many stages.
        timing: How the primitives' stages are timed (``GOTO_TIMING``).
        lattice: The search's lattice and primitives.
    """

    settings: GaitSettings
    goal: tuple[float, float, float]
    tol_bl: float = Goto.tol_bl
    tol_rad: float = Goto.tol_rad
    max_stages: int = Goto.max_stages
    timing: PrimitiveTiming = GOTO_TIMING
    lattice: LatticeSettings = field(default_factory=LatticeSettings)
    name: str = "goto-planned"
    seeks_goal: ClassVar[bool] = True
    replans: int = 0
    primitives: list[Primitive] = field(default_factory=list)  # those run, in order
    _current: PrimitiveGait | None = field(default=None, repr=False)
    _costs: PrimitiveCosts | None = field(default=None, repr=False)

    @staticmethod
    def least_time_s(settings: GaitSettings, distance_m: float, turn_rad: float) -> float:
        """A lower bound of the time the primitives need to the goal (the planner's
        heuristic): the distance at the fastest crawl or the turn at the fastest turn,
        whichever takes longer."""
        costs = PrimitiveCosts(settings, timing=GOTO_TIMING)
        return max(distance_m / costs.crawl_speed_m_s, abs(turn_rad) / costs.turn_rate_rad_s)

    def _rules(self) -> Goto:
        """``Goto`` with this gait's goal and tolerances: its error and its test of done."""
        return Goto(self.settings, goal=self.goal, tol_bl=self.tol_bl, tol_rad=self.tol_rad)

    def reached(self, start: ChainState) -> bool:
        return self._rules().reached(start)

    def stage(self, index: int, start: ChainState) -> Stage | None:
        if self._current is not None:  # the primitive's second stage, from the state
            self._current.goal = self.goal
            second = self._current.stage(1, start)
            self._current = None
            if second is not None:
                return second
        if index >= self.max_stages or self.reached(start):
            return None
        self.replans += 1
        return self._start(self._next_primitive(start), start)

    def _next_primitive(self, start: ChainState) -> Primitive:
        """The first primitive of the least-time plan from ``start``."""
        if self._costs is None:
            self._costs = PrimitiveCosts(self.settings, timing=self.timing)
        return plan(self._rules().error(start), self._costs, self.lattice).primitives[0]

    def _start(self, primitive: Primitive, start: ChainState) -> Stage | None:
        self.primitives.append(primitive)
        gait = PrimitiveGait(self.settings, primitive, goal=self.goal, timing=self.timing)
        first = gait.stage(0, start)
        self._current = gait
        return first

    def instead_of(self, stage: Stage, start: ChainState, message: str) -> Stage | None:
        """A step of a quarter of the remaining error in place of a refused stage (the
        paper's message module: the gait block chooses a new target); None for a refused
        crawl, a refused second stage or a smaller step refused too, which ends the gait."""
        if self._current is None or self._current.primitive.kind == "crawl":
            return None
        dx, dy, dpsi = self._rules().error(start)
        smaller = Primitive("step", dx_m=0.25 * dx, dy_m=0.25 * dy, dpsi_rad=0.25 * dpsi)
        if self.primitives and self.primitives[-1] == smaller:
            return None  # the smaller step refused too
        return self._start(smaller, start)


def _planned_goto() -> GaitFactory:
    def make(
        settings: GaitSettings, goal: tuple[float, float, float] | None, cycles: int
    ) -> PlannedGoto:
        if goal is None:
            raise ValueError("the goto-planned gait needs a goal (the env's task='goal')")
        return PlannedGoto(settings, goal=goal)

    return make


GAITS["goto-planned"] = GaitEntry(PlannedGoto, _planned_goto())

__all__ = ["GOTO_FRICTION_USE", "GOTO_SETTLE_S", "GOTO_TIMING", "PlannedGoto"]
