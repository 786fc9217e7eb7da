"""The gait block in narrow passages: it reads the walls and plans every stage clear of them.

The paper's gait block "evaluates the state of the surface: the free space, the shape of the
surface, the location, size and configuration of obstacles" before it chooses the next
target configuration. Here the surface is the scene's walls (``controllers.clearance.Walls``,
read from the compiled model) and its map (``controllers.passage_map.PassageMap``: the free
space and the cost-to-go along the passage). At every stage boundary, from the measured
chain, ``PassageGait`` chooses one stage:

* **inchworm** on a straight stretch: the straight chain extends with its tail fixed as far as
  the walls allow, then pulls up with its head fixed (``controllers.gaits.inchworm_stage``);
* **reach** (O1, O2 fixed): links 2 and 3 swing and stretch to put O3 and O4 ahead, around a
  corner if there is one;
* **pull** (O3, O4 fixed): links 1 and 2 swing and shorten to bring O1 and O2 up behind;
* **shift** (O1, O4 fixed, the paper's configuration change with new lengths, eq. 4-5): O2 and
  O3 move on, link 1 lengthens and link 3 shortens, ready for the next reach;
* **middle** (O2, O3 fixed): links 1 and 3 swing, a fallback;
* near the goal, with the chain straight and the way to the goal pose clear, the open-plane
  ``Goto`` gait (crawl, turn, step onto the goal pose), each of its stages checked too.

Reach, pull and shift fold the chain around corners with the rotary drives and shorten the
links where the passage is tight (the telescopic drives): the planner tries every
combination of a few lengths and joint angles for the two moving supports, keeps those whose
links stay ``PassageSettings.required_m`` from every wall, whose supports lie farther along
the passage (lower cost-to-go) and in order along it, and ranks them by progress. The best
ones are then checked over their whole reference trajectory (the corrector's, sampled so that
no support moves more than ``sample_step_m`` between samples); the first that stays clear is
the stage. A stage the corrector declares impossible, or one whose trajectory would touch a
wall (``check_trajectory``, run by the controller on the control-step references), goes back
through ``instead_of``, which offers the next candidate: the paper's message-module path.
Pure numpy.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from controllers.clearance import Walls, chain_clearance, link_clearances, worst
from controllers.corrector import references
from controllers.gait import ChainState, Stage, SupportMode, body_pose, limits_from
from controllers.gaits import ENDS, MIDDLE, GaitSettings, Goto, fit_lengths, inchworm_stage
from controllers.gaits import points_stage as _points_stage
from controllers.passage_map import PassageMap
from controllers.validation import check_int, check_scalar

F, X = SupportMode.FREE, SupportMode.FIXED
REACH = (X, X, F, F)
PULL = (F, F, X, X)
SHIFT = ENDS
CYCLE = {"reach": "pull", "pull": "shift", "shift": "reach", "middle": "reach",
         "inchworm": "reach", "straighten": "pull"}
FAMILIES = ("reach", "pull", "shift", "middle")
_NONE = (np.zeros((0, 4, 2)), np.zeros(0))
END_M = 0.1
"""The head is at the end of the passage when its cost-to-go is below this."""
GOTO_HOLDING_USE = 0.6
"""Holding bound of the open-plane ``Goto``'s own stages: its turns swing both ends about the
middle pair, estimated 0.52 from mid-stroke lengths, where they keep every fixed support
within 0.5 % of l^0 (tests/test_gaits.py, 20 seeded goals)."""


@dataclass(frozen=True)
class PassageSettings:
    """How the passage planner searches (SI units, radians).

    Attributes:
        radius_m: The links' collision radius (their capsules' and the supports' radius).
        clearance_m: Room kept between every link's capsule and every wall, at every sample
            of every stage's reference trajectory.
        sample_step_m: Largest move of any support between two checked samples of a stage
            (between samples a link comes at most this much nearer a wall).
        max_joint_rad: Largest joint angle |θ2|, |θ3| of a planned configuration.
        sweep_rad, angle_step_rad: Candidate joint angles in ±sweep, at this step.
        n_lengths: Candidate lengths per link, from l_min to l_max.
        max_checks: Trajectory checks per stage before the planner gives up.
        max_queue: Candidates kept per family, best first.
        min_progress_m: A stage must bring its moving supports this much nearer the goal.
        swing_cost_m_per_rad: Ranking: progress worth one radian of the largest swing.
        max_swing_rad: Largest turn of a link in one stage: with O1 and O4 fixed the five
            drives over-determine the closed chain, and their tracking errors then load the
            fixed supports the more the farther the links turn (a 108° swing in 6 s slid
            O1 by 1.6 mm).
        bend_cost_m_per_rad: Ranking: progress worth one radian of |θ2| + |θ3| at the target
            (a folded chain brings its tail nearer without moving on).
        straight_rad: The chain is straight when |θ2|, |θ3| are within this.
        stall_stages, stall_m: Give up when ``stall_stages`` stages brought the ends less
            than ``stall_m`` nearer the goal.
        drag_ratio: f_min / f_max: the drag of a sliding free support in units of what a
            fixed one holds.
        max_holding_use: Largest friction use of a fixed support that a stage with two or
            more fixed supports may need (``holding_use``; measured in physics it runs
            0.05-0.3 above this quasi-static estimate).
    """

    radius_m: float
    clearance_m: float = 0.005
    sample_step_m: float = 0.002
    max_joint_rad: float = math.radians(120.0)
    sweep_rad: float = math.radians(90.0)
    angle_step_rad: float = math.radians(10.0)
    n_lengths: int = 5
    max_checks: int = 40
    min_progress_m: float = 0.003
    swing_cost_m_per_rad: float = 0.01
    max_swing_rad: float = math.radians(60.0)
    bend_cost_m_per_rad: float = 0.04
    straight_rad: float = math.radians(2.0)
    stall_stages: int = 12
    stall_m: float = 0.01
    drag_ratio: float = 0.1 / 0.6
    max_holding_use: float = 0.5
    max_queue: int = 60

    def __post_init__(self) -> None:
        check_scalar("radius_m", self.radius_m, 0.0, 1.0)
        check_scalar("clearance_m", self.clearance_m, 0.0, 1.0)
        check_scalar("sample_step_m", self.sample_step_m, 1e-4, 0.1)
        check_scalar("max_joint_rad", self.max_joint_rad, 0.0, math.pi, lo_open=True)
        check_scalar("sweep_rad", self.sweep_rad, 0.0, math.pi, lo_open=True)
        check_scalar("angle_step_rad", self.angle_step_rad, math.radians(0.5), math.pi)
        check_int("n_lengths", self.n_lengths, 2, 50)
        check_int("max_checks", self.max_checks, 1, 10_000)

    @property
    def required_m(self) -> float:
        """Distance every link's axis keeps from every wall: radius + clearance."""
        return self.radius_m + self.clearance_m


@dataclass
class Candidate:
    """A stage the planner may choose: its family, modes, world targets and rank."""

    family: str
    modes: tuple[SupportMode, ...]
    points_m: np.ndarray  # (4, 2) targets in the world
    progress_m: float
    score: float


def _u(a: np.ndarray) -> np.ndarray:
    return np.stack([np.cos(a), np.sin(a)], -1)


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


class PassageGait:
    """The gait block for a scene with walls (see the module docstring).

    Args:
        settings: The robot's limits and the stage timing (``GaitSettings``).
        walls: The scene's walls (world frame).
        world_goal: The goal pose (x [m], y [m], heading [rad]) in the world.
        passage_map: The scene's map, its cost-to-go measured to the head's place at the
            goal pose (``head_target``).
        passage: The planner's settings.
        max_stages: Stages before the gait gives up.

    The controller works in the frame of the measured chain with O1 at the origin and sets
    ``goal`` (the goal in that frame) before every stage; the difference to ``world_goal``
    places the chain in the world (the frames differ by a translation only).
    """

    name = "passage"

    def __init__(self, settings: GaitSettings, walls: Walls,
                 world_goal: tuple[float, float, float], passage_map: PassageMap,
                 passage: PassageSettings, max_stages: int = 400) -> None:
        self.settings = settings
        self.walls = walls
        self.world_goal = tuple(float(v) for v in world_goal)
        self.map = passage_map
        self.passage = passage
        self.max_stages = check_int("max_stages", max_stages, 1, 100_000)
        self.goal: tuple[float, float, float] = self.world_goal
        self.replans = 0
        self.failure = ""
        self.planning_s: list[float] = []
        self.families: list[str] = []
        self._goto = Goto(settings, goal=self.world_goal)
        self._final = False
        self._pending_pull: np.ndarray | None = None
        self._last = "inchworm"
        self._queue: list[Candidate] = []
        self._ends: list[float] = []
        lo, hi = np.asarray(settings.l_min_m), np.asarray(settings.l_max_m)
        m = max(settings.margin_m, 0.001)
        self._lo, self._hi = lo + m, hi - m
        self._grids = [  # the search's lengths (n, 3) and joint angles, coarse then fine
            (np.linspace(self._lo, self._hi, n), np.arange(-passage.sweep_rad,
                                                           passage.sweep_rad + 1e-9, step),
             order)
            for n, step, order in ((passage.n_lengths, passage.angle_step_rad, 0.5),
                                   (2 * passage.n_lengths - 1, 0.5 * passage.angle_step_rad,
                                    0.25))]
        self._lengths, self._offsets, self._order = self._grids[0]

    # --- frames ----------------------------------------------------------------------------------

    @property
    def offset_m(self) -> np.ndarray:
        """World position of the controller frame's origin."""
        return np.asarray(self.world_goal[:2]) - np.asarray(self.goal[:2])

    def world_points(self, start: ChainState) -> np.ndarray:
        """O1..O4 of ``start`` (controller frame) in the world."""
        return start.points() + self.offset_m

    def reached(self, start: ChainState) -> bool:
        """The pose is within the ``Goto`` tolerances of the goal."""
        self._goto.goal = self.goal
        return self._goto.reached(start)

    # --- the message module's path ---------------------------------------------------------------

    def check_trajectory(self, points_m: np.ndarray) -> str | None:
        """None when every sampled chain (N, 4, 2, controller frame) keeps ``required_m``
        from the walls (less the planner's sampling step; a link already nearer keeps its
        distance), else why not (the controller then asks ``instead_of``)."""
        pts = np.asarray(points_m, dtype=float) + self.offset_m
        near = self.walls.near(pts[0, 0], float(np.sum(self.settings.l_max_m)) + 0.1)
        needed = self._needed(pts[0], near) - self.passage.sample_step_m
        short = link_clearances(pts, near, self.passage.radius_m).min(axis=0) < needed
        if short.any():
            w = worst(pts, near, self.passage.radius_m)
            return (f"would collide: link {w.link} comes {1e3 * w.value_m:.1f} mm from "
                    f"{w.wall} (clearance {1e3 * self.passage.clearance_m:.1f} mm required)")
        return None

    def instead_of(self, stage: Stage, start: ChainState, message: str) -> Stage | None:
        """The next candidate for a stage that is impossible or would collide."""
        if self._final:
            self._final = False
            self._goto._pending = None
        self._pending_pull = None
        with np.errstate(invalid="ignore"):
            return self._next_checked(start)

    # --- the gait block --------------------------------------------------------------------------

    def stage(self, index: int, start: ChainState) -> Stage | None:
        begin = time.perf_counter()
        try:
            with np.errstate(invalid="ignore"):  # inf - inf where a point is off the map
                return self._stage(index, start)
        finally:
            self.planning_s.append(time.perf_counter() - begin)

    def _stage(self, index: int, start: ChainState) -> Stage | None:
        if index >= self.max_stages:
            self.failure = f"no plan found: {self.max_stages} stages did not reach the goal"
            return None
        if self.reached(start):
            return None
        self.replans += 1
        pts = self.world_points(start)
        if self._pending_pull is not None:  # the inchworm's second half
            lengths, self._pending_pull = self._pending_pull, None
            return self._take("inchworm", inchworm_stage(start, self.settings, reach=False,
                                                         forward=True, lengths=lengths))
        at_end = float(self.map.cost_to_go(pts[3])) <= END_M
        if self._final or self._final_ready(start, pts, at_end):
            self._goto.goal = self.goal
            stage = self._goto.stage(index, start)
            if stage is None:
                return None
            mid = 0.5 * (np.asarray(self.settings.l_min_m) + np.asarray(self.settings.l_max_m))
            if stage.modes == MIDDLE and np.abs(start.l_m - mid).max() > 0.005:
                # a swing of both ends is held by the middle pair alone: at mid-stroke the
                # pair is as long as the swinging arms, not shorter
                self._goto._pending = None
                stage = self._goto._recenter(start, forward=True)
            elif not self._stage_clear(stage, start, GOTO_HOLDING_USE) and stage.modes == MIDDLE:
                stage = self._goto.instead_of(stage, start, "")  # a quarter of the step
            if stage is not None and self._stage_clear(stage, start, GOTO_HOLDING_USE):
                self._final = True
                return self._take("goto", stage)
            self._final = False
            self._goto._pending = None
        if self._stalled(pts):
            self.failure = (f"no plan found: stalled (the last {self.passage.stall_stages} "
                            f"stages brought the chain less than "
                            f"{1e3 * self.passage.stall_m:.0f} mm nearer the goal)")
            return None
        inch = self._inchworm(start, pts)
        if inch is not None:
            return inch
        if at_end and self._last != "straighten":
            stage = self._straighten(start, pts)
            if stage is not None:
                return stage
        first = CYCLE[self._last]
        try:
            for grid in self._grids:  # the fine grid only where the coarse one finds nothing
                self._lengths, self._offsets, self._order = grid
                for family in (first, *(f for f in FAMILIES if f != first)):
                    self._queue = self._candidates(family, start, pts)
                    stage = self._next_checked(start)
                    if stage is not None:
                        return stage
        finally:
            self._lengths, self._offsets, self._order = self._grids[0]
        stage = self._straighten(start, pts)
        if stage is not None:
            return stage
        self.failure = ("no plan found: no stage brings the chain on without a link coming "
                        f"within {1e3 * self.passage.clearance_m:.1f} mm of a wall")
        return None

    def _take(self, family: str, stage: Stage) -> Stage:
        self.families.append(family)
        if family != "goto":
            self._last = family
        return stage

    def _stalled(self, pts: np.ndarray) -> bool:
        u = self.map.cost_to_go(pts[[0, 3]]).sum()
        self._ends.append(float(u))
        n = self.passage.stall_stages
        return len(self._ends) > n and self._ends[-n - 1] - u < self.passage.stall_m

    def _final_ready(self, start: ChainState, pts: np.ndarray, at_end: bool) -> bool:
        """The chain is straight, heads within 30° of the goal's heading (or its head is at
        the end of the passage), and the straight chain slid and turned from here to the
        goal pose stays clear of the walls."""
        theta = np.diff(start.phi_rad)
        if np.any(np.abs(_wrap(theta)) > 1.5 * self.passage.straight_rad):
            return False
        x, y, h = body_pose(pts)
        gx, gy, gh = self.world_goal
        if abs(_wrap(np.array(gh - h))) > math.radians(30.0) and not at_end:
            return False
        k = np.linspace(0.0, 1.0, 25)[:, None]
        half = 0.5 * float(np.sum(start.l_m))
        mid = np.array([x, y]) + k * (np.array([gx, gy]) - [x, y])
        heading = h + k[:, 0] * _wrap(np.array(gh - h))
        ends = [mid - half * _u(heading), mid + half * _u(heading)]
        chains = np.stack([ends[0], *(ends[0] + (ends[1] - ends[0]) * f
                                      for f in (1 / 3, 2 / 3)), ends[1]], axis=1)
        return bool(chain_clearance(chains, self.walls, self.passage.radius_m).min()
                    >= self.passage.clearance_m + 0.01)

    # --- the inchworm on a straight stretch ------------------------------------------------------

    def _inchworm(self, start: ChainState, pts: np.ndarray) -> Stage | None:
        if np.any(np.abs(_wrap(np.diff(start.phi_rad))) > self.passage.straight_rad):
            return None
        _, _, h = body_pose(pts)
        u = np.array([math.cos(h), math.sin(h)])
        room = float(np.sum(self._hi - start.l_m))
        u_head = float(self.map.cost_to_go(pts[3]))
        for frac in (1.0, 0.75, 0.5, 0.25):
            ext = frac * room
            if ext < 0.02:
                break
            lengths = fit_lengths(start.l_m, float(start.l_m.sum()) + ext, self._lo, self._hi)
            new = pts[0] + np.concatenate(([0.0], np.cumsum(lengths)))[:, None] * u
            if chain_clearance(new, self.walls, self.passage.radius_m) < \
                    self.passage.clearance_m + 0.002:
                continue
            moved = float(np.hypot(*(new[3] - pts[3])))
            gain = u_head - float(self.map.cost_to_go(new[3]))
            if not (np.isfinite(gain) and gain >= 0.6 * moved):
                return None  # the passage turns (or leaves the band about the route)
            self._pending_pull = self._lo.copy()
            return self._take("inchworm", inchworm_stage(start, self.settings, reach=True,
                                                         forward=True, lengths=lengths))
        return None

    def _straighten(self, start: ChainState, pts: np.ndarray) -> Stage | None:
        """O1 and O4 fixed, O2 and O3 onto the line between them (the paper's configuration
        change with new lengths): the straight chain that ``Goto`` starts from."""
        span = float(np.hypot(*(pts[3] - pts[0])))
        if not self._lo.sum() <= span <= self._hi.sum() or np.all(
                np.abs(_wrap(np.diff(start.phi_rad))) <= self.passage.straight_rad):
            return None
        lengths = fit_lengths(start.l_m, span, self._lo, self._hi)
        u = (pts[3] - pts[0]) / span
        target = pts[0] + np.concatenate(([0.0], np.cumsum(lengths)))[:, None] * u
        stage = self._stage_of(Candidate("straighten", SHIFT, target, 0.0, 0.0), start)
        if stage is None or not self._stage_clear(stage, start):
            return None
        return self._take("straighten", stage)

    # --- candidates ------------------------------------------------------------------------------

    def _candidates(self, family: str, start: ChainState, pts: np.ndarray) -> list[Candidate]:
        """The family's candidate targets that keep clear, in order, ranked (best first)."""
        phi = np.asarray(start.phi_rad, dtype=float)
        near = self.walls.near(pts[0], float(np.sum(self.settings.l_max_m)) + 0.05)
        cost = self.map.cost_to_go
        u_now = cost(pts)
        if family == "reach":  # O3 from O2, then O4 from O3
            b, c, s1, s2 = self._arm(pts[1], phi[0], 1, 2, near, +1)
            moving = (2, 3)
        elif family == "pull":  # O2 from O3 backwards, then O1 from O2
            b, c, s1, s2 = self._arm(pts[2], phi[2], 1, 0, near, -1)
            moving = (1, 0)
        elif family == "middle":
            return self._ranked(family, *self._middle(pts, phi, near, u_now), pts, phi)
        else:
            return self._ranked(family, *self._shift(pts, phi, near, u_now), pts, phi)
        if len(b) == 0:
            return []
        ub, uc = cost(b), cost(c)
        far, mid = moving[1], moving[0]
        anchor_u = u_now[1] if family == "reach" else u_now[2]
        sign = 1.0 if family == "reach" else -1.0
        # in order along the passage: each support at least half its link nearer the goal
        # (reach) or farther from it (pull) than the one it hangs from
        ok = (sign * (anchor_u - ub) >= self._order * s1) & (sign * (ub - uc) >= self._order * s2)
        progress = (u_now[far] - uc) + 0.5 * (u_now[mid] - ub)
        ok &= np.isfinite(progress) & (progress >= self.passage.min_progress_m)
        targets = np.repeat(pts[None], int(ok.sum()), axis=0)
        targets[:, mid], targets[:, far] = b[ok], c[ok]
        return self._ranked(family, targets, progress[ok], pts, phi)

    def _arm(self, base: np.ndarray, phi_base: float, first: int, second: int, near: Walls,
             direction: int) -> tuple[np.ndarray, ...]:
        """Two links hanging from ``base``: the first (link index ``first``) at every joint
        angle to the link before it and every length, the second likewise; those that keep
        clear. ``direction`` -1 builds backwards (towards the tail)."""
        req = self.passage.required_m
        a1 = phi_base + self._offsets  # joint angle to the fixed neighbour link
        l1 = self._lengths[:, first]
        d = direction
        b = base + d * (l1[:, None, None] * _u(a1)[None])  # (nl, na, 2)
        a1g = np.broadcast_to(a1, b.shape[:2]).reshape(-1)
        l1g = np.broadcast_to(l1[:, None], b.shape[:2]).reshape(-1)
        b = b.reshape(-1, 2)
        keep = near.segment_distance(np.broadcast_to(base, b.shape), b).min(
            axis=-1, initial=np.inf) >= req
        b, a1g, l1g = b[keep], a1g[keep], l1g[keep]
        if len(b) == 0:
            return (np.zeros((0, 2)),) * 2 + (np.zeros(0),) * 2
        a2 = a1g[:, None] + self._offsets[None]  # (m, na)
        l2 = self._lengths[:, second]
        c = b[:, None, None] + d * (l2[None, :, None, None] * _u(a2)[:, None])  # (m, nl, na, 2)
        bi = np.broadcast_to(np.arange(len(b))[:, None, None], c.shape[:3]).reshape(-1)
        l2g = np.broadcast_to(l2[None, :, None], c.shape[:3]).reshape(-1)
        c = c.reshape(-1, 2)
        # the map's free cells first (a cheap sift), then the exact distance of the link
        free = self.map.distance_to_walls(c) >= req - self.map.cell_m
        bi, l2g, c = bi[free], l2g[free], c[free]
        clear = near.segment_distance(b[bi], c).min(axis=-1, initial=np.inf) >= req
        return b[bi[clear]], c[clear], l1g[bi[clear]], l2g[clear]

    def _shift(self, pts: np.ndarray, phi: np.ndarray, near: Walls, u_now: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
        """O1 and O4 fixed: O2 from O1 and O3 from O4 at every angle and length, link 2 closing
        the chain within its limits."""
        req = self.passage.required_m
        a1 = phi[0] + self._offsets
        a3 = phi[2] + self._offsets
        o2 = (pts[0] + self._lengths[:, 0, None, None] * _u(a1)[None]).reshape(-1, 2)
        o3 = (pts[3] - self._lengths[:, 2, None, None] * _u(a3)[None]).reshape(-1, 2)
        k2 = near.segment_distance(np.broadcast_to(pts[0], o2.shape), o2).min(
            axis=-1, initial=np.inf) >= req
        k3 = near.segment_distance(o3, np.broadcast_to(pts[3], o3.shape)).min(
            axis=-1, initial=np.inf) >= req
        o2, o3 = o2[k2], o3[k3]
        if len(o2) == 0 or len(o3) == 0:
            return _NONE
        cost = self.map.cost_to_go
        u2, u3 = cost(o2), cost(o3)
        d = o3[None] - o2[:, None]  # (n2, n3, 2)
        l2 = np.hypot(d[..., 0], d[..., 1])
        a2 = np.arctan2(d[..., 1], d[..., 0])
        th2 = _wrap(a2 - np.arctan2(*(o2 - pts[0]).T[::-1])[:, None])
        th3 = _wrap(np.arctan2(*(pts[3] - o3).T[::-1])[None] - a2)
        ok = (l2 >= self._lo[1]) & (l2 <= self._hi[1])
        joint = self.passage.max_joint_rad
        ok &= (np.abs(th2) <= joint) & (np.abs(th3) <= joint)
        l1 = np.hypot(*(o2 - pts[0]).T)
        l3 = np.hypot(*(pts[3] - o3).T)
        k = self._order
        ok &= (u_now[0] - u2[:, None] >= k * l1[:, None])
        ok &= (u2[:, None] - u3[None] >= k * l2)
        ok &= (u3[None] - u_now[3] >= k * l3[None])
        progress = (u_now[1] - u2)[:, None] + (u_now[2] - u3)[None]
        ok &= np.isfinite(progress) & (progress >= self.passage.min_progress_m)
        i2, i3 = np.nonzero(ok)
        if len(i2) == 0:
            return _NONE
        seg = near.segment_distance(o2[i2], o3[i3]).min(axis=-1, initial=np.inf) >= req
        i2, i3 = i2[seg], i3[seg]
        targets = np.repeat(pts[None], len(i2), axis=0)
        targets[:, 1], targets[:, 2] = o2[i2], o3[i3]
        return targets, progress[i2, i3]

    def _middle(self, pts: np.ndarray, phi: np.ndarray, near: Walls, u_now: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        """O2 and O3 fixed: O1 swings behind O2 and O4 ahead of O3."""
        req = self.passage.required_m
        a1 = phi[1] - self._offsets
        a3 = phi[1] + self._offsets
        o1 = (pts[1] - self._lengths[:, 0, None, None] * _u(a1)[None]).reshape(-1, 2)
        o4 = (pts[2] + self._lengths[:, 2, None, None] * _u(a3)[None]).reshape(-1, 2)
        k1 = near.segment_distance(o1, np.broadcast_to(pts[1], o1.shape)).min(
            axis=-1, initial=np.inf) >= req
        k4 = near.segment_distance(np.broadcast_to(pts[2], o4.shape), o4).min(
            axis=-1, initial=np.inf) >= req
        o1, o4 = o1[k1], o4[k4]
        cost = self.map.cost_to_go
        g1 = u_now[0] - cost(o1)
        g4 = u_now[3] - cost(o4)
        k = self._order
        ok1 = (cost(o1) - u_now[1] >= k * np.hypot(*(pts[1] - o1).T)) & (g1 >= 0)
        ok4 = (u_now[2] - cost(o4) >= k * np.hypot(*(o4 - pts[2]).T)) & (g4 >= 0)
        j1, j4 = np.flatnonzero(ok1), np.flatnonzero(ok4)
        if not len(j1) or not len(j4):
            return _NONE
        i1, i4 = (a.ravel() for a in np.meshgrid(j1, j4, indexing="ij"))
        progress = g1[i1] + g4[i4]
        keep = progress >= self.passage.min_progress_m
        targets = np.repeat(pts[None], int(keep.sum()), axis=0)
        targets[:, 0], targets[:, 3] = o1[i1[keep]], o4[i4[keep]]
        return targets, progress[keep]

    def _ranked(self, family: str, targets: np.ndarray, progress: np.ndarray, pts: np.ndarray,
                phi: np.ndarray) -> list[Candidate]:
        """The candidates whose fixed supports can hold the move (``holding_use`` of the
        straight-line move, a first sift), best score first, at most ``max_queue``."""
        if not len(targets):
            return []
        modes = {"reach": REACH, "pull": PULL, "shift": SHIFT, "middle": MIDDLE}[family]
        fixed = tuple(m is X for m in modes)
        path = pts[None, None] + np.array([0.0, 0.5, 1.0])[None, :, None, None] * (
            targets - pts[None])[:, None]
        use = holding_use(path, fixed, self.passage.drag_ratio).max(axis=-1)
        keep = use <= self.passage.max_holding_use
        targets, progress = targets[keep], progress[keep]
        d = np.diff(targets, axis=1)
        angles = np.arctan2(d[..., 1], d[..., 0])
        swing = np.abs(_wrap(angles - phi)).max(axis=-1)
        keep = swing <= self.passage.max_swing_rad
        targets, progress, swing, angles = targets[keep], progress[keep], swing[keep], angles[keep]
        bend = np.abs(_wrap(np.diff(angles, axis=-1))).sum(axis=-1)
        score = (progress - self.passage.swing_cost_m_per_rad * swing
                 - self.passage.bend_cost_m_per_rad * bend)
        order = np.argsort(-score)[:self.passage.max_queue]
        return [Candidate(family, modes, targets[k], float(progress[k]), float(score[k]))
                for k in order]

    # --- checks ----------------------------------------------------------------------------------

    def _next_checked(self, start: ChainState) -> Stage | None:
        """The best remaining candidate whose trajectory keeps clear (None when none does
        within ``max_checks``)."""
        checks = 0
        while self._queue and checks < self.passage.max_checks:
            cand = self._queue.pop(0)
            checks += 1
            stage = self._stage_of(cand, start)
            if stage is not None and self._stage_clear(stage, start):
                return self._take(cand.family, stage)
        self._queue = []
        return None

    def _stage_of(self, cand: Candidate, start: ChainState) -> Stage | None:
        frame = cand.points_m - self.offset_m
        try:
            first = _points_stage(start, cand.modes, frame, self.settings, cand.family)
        except ValueError:
            return None
        swing = float(np.max(np.abs(np.subtract(first.phi_target_rad, start.phi_rad))))
        duration = max(self.settings.stage_time_s, swing / self.settings.turn_rate_rad_per_s)
        return _points_stage(start, cand.modes, frame, self.settings,
                             f"{cand.family} (passage)", duration)

    def _stage_clear(self, stage: Stage, start: ChainState, max_use: float | None = None
                     ) -> bool:
        """The stage's reference path (the corrector's, sampled every ``sample_step_m`` of
        support motion) is possible, keeps ``required_m`` from every wall, and its fixed
        supports hold (``holding_use`` at most ``max_use``, the settings' by default)."""
        try:
            task = stage.corrector_task(start, *limits_from(start, self.settings.l_min_m,
                                                            self.settings.l_max_m))
        except ValueError:
            return False
        l_t = np.asarray(stage.l_target_m if stage.l_target_m is not None else start.l_m)
        dphi = np.abs(np.subtract(stage.phi_target_rad, start.phi_rad))
        travel = float(np.sum(np.maximum(l_t, start.l_m)) * dphi.max()
                       + np.abs(l_t - start.l_m).sum())
        n = int(min(400, max(8, math.ceil(travel / self.passage.sample_step_m) + 1)))
        s = np.linspace(0.0, 1.0, n)
        traj = references(task, s, s, s)
        if not traj.feasible:
            return False
        if np.abs(np.diff(traj.phi, axis=1)).max() > self.passage.max_joint_rad + 0.3:
            return False
        pts = traj.points() + self.offset_m
        if sum(stage.fixed) >= 2:  # the fixed pair must hold the free supports' drag (eq. 3)
            use = float(holding_use(pts, stage.fixed, self.passage.drag_ratio).max())
            if use > (self.passage.max_holding_use if max_use is None else max_use):
                return False
            self.last_holding_use = use
        near = self.walls.near(pts[0, 0], float(np.sum(self.settings.l_max_m)) + 0.05)
        return bool(np.all(link_clearances(pts, near, self.passage.radius_m).min(axis=0)
                           >= self._needed(pts[0], near)))

    def _needed(self, now: np.ndarray, near: Walls) -> np.ndarray:
        """(3,) the clearance each link must keep in a stage: ``clearance_m``, or, for a link
        the tracking errors have already brought nearer a wall, no nearer than it is now
        (less a hair): a stage may leave such a link where it is, or move it away."""
        current = link_clearances(now, near, self.passage.radius_m)
        return np.minimum(self.passage.clearance_m, current - 1e-4)


def holding_use(points_m: np.ndarray, fixed: tuple[bool, ...], drag_ratio: float) -> np.ndarray:
    """(..., N - 1) the friction use the fixed supports need along paths of the chain
    (..., N, 4, 2), quasi-static: each moving free support drags with f_min N against its
    motion (``drag_ratio`` = f_min / f_max, in units of the f_max N a fixed support holds;
    equal normal loads), and the first and last fixed supports hold the resultant and its
    moment about their midpoint, each taking half the resultant and the moment as a couple.
    1 means a fixed support at the edge of its friction cone (eq. 3 fails); with one fixed
    support a moment cannot be held (inf)."""
    p = np.asarray(points_m, dtype=float)
    v = np.diff(p, axis=-3)  # (..., N - 1, 4, 2) the motion between samples
    mid = 0.5 * (p[..., 1:, :, :] + p[..., :-1, :, :])
    speed = np.hypot(v[..., 0], v[..., 1])
    moving = (speed > 1e-7) & ~np.asarray(fixed)
    drag = -drag_ratio * np.where(moving[..., None], v / np.maximum(speed, 1e-12)[..., None],
                                  0.0)  # the floor's force on the free supports
    k = np.flatnonzero(fixed)
    if len(k) == 0:
        return np.full(v.shape[:-2], np.inf)
    resultant = -drag.sum(axis=-2)  # what the fixed supports must supply
    if len(k) == 1:
        arm = mid - mid[..., k[0]:k[0] + 1, :]
        moment = (arm[..., 0] * drag[..., 1] - arm[..., 1] * drag[..., 0]).sum(axis=-1)
        return np.where(np.abs(moment) > 1e-9, np.inf,
                        np.hypot(resultant[..., 0], resultant[..., 1]))
    a, b = mid[..., k[0], :], mid[..., k[-1], :]
    arm = mid - 0.5 * (a + b)[..., None, :]
    moment = -(arm[..., 0] * drag[..., 1] - arm[..., 1] * drag[..., 0]).sum(axis=-1)
    e = b - a
    d = np.maximum(np.hypot(e[..., 0], e[..., 1]), 1e-9)
    q = (moment / d / d)[..., None] * np.stack([-e[..., 1], e[..., 0]], -1)
    f1, f2 = 0.5 * resultant - q, 0.5 * resultant + q
    return np.maximum(np.hypot(f1[..., 0], f1[..., 1]), np.hypot(f2[..., 0], f2[..., 1]))


@dataclass
class PassagePlan:
    """What the planner decided before the motion: the map, the route and any refusal."""

    map: PassageMap
    route_m: np.ndarray
    head_target_m: np.ndarray
    map_time_s: float
    refusal: str = ""
    notes: list[str] = field(default_factory=list)


def head_target(goal: tuple[float, float, float], body_length_m: float, walls: Walls,
                free_distance_m: float) -> np.ndarray:
    """Where O4 is when the straight chain stands at the goal pose (heading in radians); the
    goal point itself if that is not free."""
    gx, gy, gh = goal
    head = np.array([gx, gy]) + 0.5 * body_length_m * np.array([math.cos(gh), math.sin(gh)])
    if len(walls) and walls.point_distance(head).min() < free_distance_m:
        return np.array([gx, gy])
    return head
