"""Test vectors for the C library, from the Python blocks (``controllers/c/test``).

One text file, one record a line, numbers in ``%.17g``; ``controllers/c/test/run_vectors.c``
reads it on the host and on the emulated board and checks every record:

* ``I robot_id``: the robot the controller records are for (the runner checks its build);
* ``T code phi_n[3] phi_k[3] l0[3] dl_max[3] dl_min[3] o1[2] has_lt lt[3] eps a b law[3]``:
  a corrector task and the status ``ctl_task_init`` must return (0, or the error code);
* ``E tau stage tie_double tie_float l[3] phi[3] o1[2]``: the block's output for the last
  task (``controllers.paper.corrector.evaluate``); ``tie_*`` marks a sample within 1e-9
  (1e-5 for float) × l0 of a comparator's threshold, whose stage code may go either way
  (the references are continuous there);
* ``R q[8] qd[8] qdd[8] f[8]``: MuJoCo's ``mj_rne`` of the chain's planar rows;
* ``S law maneuver_s episode_s dt_s`` then ``A meas[12] target[3] dl_max[3] dl_min[3]``: a
  closed-loop episode of ``AnalyticController`` in ``CrawlerReconfigure``, its start;
* ``K meas[12] setpoint[5] stage impossible``: one control step of that episode, with the
  Python controller's setpoints in double (before its float32 action).

Measurements are SI: lengths, angles, length rates, angular rates.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, cast

import mujoco
import numpy as np

from controllers.paper.corrector import CorrectorTask, evaluate, paper_task
from controllers.paper.kinematics import unit
from controllers.paper.link_control import servo_setpoint
from crawler_env import ENV_ID, build_model, make
from crawler_env.control.analytic import AnalyticController
from crawler_env.control.embedded import robot_id
from crawler_env.model.params import RobotParams
from crawler_env.model.physics import Indices

if TYPE_CHECKING:
    from controllers.gait.stages import Gait
    from crawler_env.envs.locomotion import CrawlerLocomotionEnv
    from crawler_env.envs.reconfigure import CrawlerReconfigureEnv

TIE_DOUBLE, TIE_FLOAT = 1e-9, 1e-5
"""Half-widths (× l0) of the band about a comparator threshold where a stage code may flip."""
LAW_CODES = {"linear": 0, "quintic": 1}
CODES = {"closure": 6, "branch": 7, "anchors": 5, "param": 3, "nonfinite": 2, "law": 9}


def _f(values) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.ravel(values))


def _task_line(code: int, t: dict) -> str:
    lt = t.get("l_target")
    return (
        f"T {code} {_f(t['phi_initial_rad'])} {_f(t['phi_target_rad'])} {_f(t['l0'])} "
        f"{_f(t['dl_max'])} {_f(t['dl_min'])} {_f(t.get('o1', (0.0, 0.0)))} "
        f"{0 if lt is None else 1} {_f(t['l0'] if lt is None else lt)} "
        f"{float(t.get('eps_l', 1e-9)):.17g} {t.get('anchors', (1, 4))[0]} "
        f"{t.get('anchors', (1, 4))[1]} {' '.join(str(LAW_CODES[x]) for x in t['laws'])}"
    )


def _fields(task: CorrectorTask, laws: tuple[str, str, str]) -> dict:
    lt = None if task.l_target is task.l0 else task.l_target
    return {
        "phi_initial_rad": task.phi_initial_rad,
        "phi_target_rad": task.phi_target_rad,
        "l0": task.l0,
        "dl_max": task.l_max - task.l0,
        "dl_min": task.l0 - task.l_min,
        "o1": task.o1,
        "l_target": lt,
        "eps_l": task.eps_l,
        "anchors": task.anchors,
        "laws": laws,
    }


def _widened(task: CorrectorTask, delta: float) -> CorrectorTask:
    d = delta * float(task.l0.min())
    return CorrectorTask(
        phi_initial_rad=task.phi_initial_rad,
        phi_target_rad=task.phi_target_rad,
        l0=task.l0,
        dl_max=np.maximum(task.l_max - task.l0 + d, 0.0),
        dl_min=np.maximum(task.dl_min + d, 0.0),
        o1=task.o1,
        l_target=task.l_target,
        anchors=task.anchors,
        eps_l=task.eps_l,
    )


def _ties(task: CorrectorTask, tau: np.ndarray, law, stage: np.ndarray, delta: float):
    """Samples whose stage changes when the limits move by ±delta × l0."""
    tie = np.zeros(len(tau), dtype=bool)
    for sign in (1.0, -1.0):
        try:
            other = evaluate(_widened(task, sign * delta), tau, law).stage
        except ValueError:  # narrowed past a target length: every sample is near a limit
            return np.ones(len(tau), dtype=bool)
        tie |= other != stage
    return tie


def _evaluations(task: CorrectorTask, laws: tuple[str, str, str], n: int) -> Iterator[str]:
    tau = np.linspace(0.0, 1.0, n)
    law = laws if len(set(laws)) > 1 else laws[0]
    traj = evaluate(task, tau, law)
    tie_d = _ties(task, tau, law, traj.stage, TIE_DOUBLE)
    tie_f = _ties(task, tau, law, traj.stage, TIE_FLOAT)
    for k in range(n):
        yield (
            f"E {tau[k]:.17g} {int(traj.stage[k])} {int(tie_d[k])} {int(tie_f[k])} "
            f"{_f(traj.l[k])} {_f(traj.phi[k])} {_f(traj.o1[k])}"
        )


def corrector_records(quick: bool = False) -> Iterator[str]:
    """Tasks of the paper's family (regions 2, 1, 3 and 4), other anchors, and bad tasks."""
    n = 21 if quick else 41
    phis = (10.0, 30.0, 60.0, 100.0, 170.0) if quick else tuple(range(10, 171, 20))
    laws: tuple[str, str, str]
    for phi_star in phis:
        for dl1m in (0.05, 0.16, 0.25, 0.6, 0.9):
            for p in (0.5, 1.0, 2.0):
                task = paper_task(phi_star, dl1m, p)
                for laws in (("linear",) * 3, ("quintic",) * 3):
                    if laws[0] == "quintic" and (p != 1.0 or dl1m not in (0.16, 0.25)):
                        continue
                    yield _task_line(0, _fields(task, laws))
                    yield from _evaluations(task, laws, n)
    rng = np.random.default_rng(26)
    for anchors in ((1, 3), (2, 4), (1, 1), (2, 2), (4, 4), (2, 3)):
        for _ in range(2 if quick else 4):
            task = _other_anchor_task(rng, anchors)
            laws = ("linear", "quintic", "linear") if rng.random() < 0.5 else ("linear",) * 3
            yield _task_line(0, _fields(task, laws))
            yield from _evaluations(task, laws, n)
    yield from _bad_tasks()


def _other_anchor_task(rng: np.random.Generator, anchors: tuple[int, int]) -> CorrectorTask:
    """A task fixed at ``anchors`` whose target keeps the two anchors in place."""
    l0 = rng.uniform(0.15, 0.25, 3)
    phi_n = np.array([rng.uniform(-1, 1), rng.uniform(-1.5, 1.5), rng.uniform(-1, 1)])
    phi_n[1] += phi_n[0]
    phi_n[2] += phi_n[1]
    phi_k = phi_n + rng.uniform(-0.6, 0.6, 3)
    a, b = anchors
    lt = l0.copy()
    if b - a == 2:  # the middle link closes the two-link chain: its target length follows
        u = unit
        pts = np.cumsum([[0.0, 0.0], *[l0[i] * u(phi_n[i]) for i in range(3)]], axis=0)
        if a == 1:
            d = pts[2] - l0[0] * u(phi_k[0])
        else:
            d = pts[3] - l0[2] * u(phi_k[2]) - pts[1]
        lt[1] = float(np.hypot(*d))
        phi_k[1] = phi_n[1] + math.remainder(math.atan2(d[1], d[0]) - phi_n[1], 2 * math.pi)
    if b == a + 1:
        phi_k[a - 1] = phi_n[a - 1]
    dl = np.full(3, 0.3) * l0
    dl[1] = max(dl[1], abs(lt[1] - l0[1]) * 1.2)
    return CorrectorTask(
        phi_initial_rad=phi_n,
        phi_target_rad=phi_k,
        l0=l0,
        dl_max=dl,
        dl_min=np.minimum(dl, 0.9 * l0),
        l_target=None if np.array_equal(lt, l0) else lt,
        anchors=anchors,
    )


def _bad_tasks() -> Iterator[str]:
    """Tasks ``ctl_task_init`` must refuse, each with its code."""
    good = _fields(paper_task(60.0, 0.3, 1.0), ("linear",) * 3)
    nan = float("nan")

    def bad(code: str, **change) -> str:
        return _task_line(CODES[code], {**good, **change})

    phi_k = np.array(good["phi_target_rad"])
    yield bad("closure", phi_target_rad=phi_k + np.array([0.0, 0.0, 0.3]))
    yield bad("branch", phi_target_rad=phi_k + np.array([0.0, 2 * math.pi, 0.0]))
    phi_n = np.array(good["phi_initial_rad"])  # link 1, between O1 and O2, turns a full turn:
    yield bad("branch", anchors=(1, 2), phi_target_rad=phi_n + np.array([2, 2, 0]) * math.pi)
    yield bad("anchors", anchors=(3, 2))
    yield bad("anchors", anchors=(0, 4))
    yield bad("param", l0=np.array([1.0, -1.0, 1.0]))
    yield bad("param", dl_max=np.array([0.3, -0.1, 0.3]))
    yield bad("param", eps_l=0.5)
    yield bad("param", l_target=np.array([1.0, 2.0, 1.0]))
    yield bad("nonfinite", phi_initial_rad=np.array([nan, 0.0, 0.0]))
    yield bad("nonfinite", dl_min=np.array([0.3, float("inf"), 0.3]))
    yield bad("law", laws=("linear", "quintic", "linear")).replace(" 0 1 0", " 0 7 0")


def rne_records(n: int = 40, params: RobotParams | None = None) -> Iterator[str]:
    """MuJoCo's inverse dynamics of the chain's planar rows at random states."""
    model = build_model(RobotParams() if params is None else params)
    data = mujoco.MjData(model)
    idx = Indices.of(model)
    qa = [*idx.root_qpos[[0, 1, 3]], *idx.slide_qpos, *idx.hinge_qpos]
    va = [*idx.root_dof[[0, 1, 3]], *idx.slide_dof, *idx.hinge_dof]
    rng = np.random.default_rng(41)
    out = np.zeros(model.nv)
    for _ in range(n):
        q = rng.uniform(-3.0, 3.0, 8)
        q[3:6] = rng.uniform(-0.15, 0.3, 3)
        qd, qdd = rng.normal(size=8), rng.normal(scale=5.0, size=8)
        data.qpos[:], data.qvel[:], data.qacc[:] = 0.0, 0.0, 0.0
        data.qpos[qa], data.qvel[va], data.qacc[va] = q, qd, qdd
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_comVel(model, data)
        mujoco.mj_rne(model, data, 1, out)
        yield f"R {_f(q)} {_f(qd)} {_f(qdd)} {_f(out[va])}"


def _measurement(obs: np.ndarray, o: dict, l0: np.ndarray) -> np.ndarray:
    return np.concatenate(
        ((1.0 + obs[o["l_rel"]]) * l0, obs[o["phi"]], obs[o["dl_rel"]] * l0, obs[o["dphi"]])
    )


def episode_records(tasks: list[dict], law: str = "linear") -> Iterator[str]:
    """Closed-loop episodes of ``AnalyticController``: its observations and setpoints."""
    env = make(ENV_ID, action_mode="absolute")
    try:
        u = cast("CrawlerReconfigureEnv", env.unwrapped)
        o = u.observation_structure
        for options in tasks:
            obs, _ = env.reset(seed=0, options=options)
            ctl = AnalyticController.for_env(env, law=law)
            l0 = ctl.l0
            yield f"S {LAW_CODES[law]} {u.maneuver_time_s!r} {u.episode_time_s!r} {u.dt!r}"
            yield (
                f"A {_f(_measurement(obs, o, l0))} {_f(obs[o['phi_target']])} "
                f"{_f(obs[o['dl_max_rel']] * l0)} {_f(obs[o['dl_min_rel']] * l0)}"
            )
            done = False
            while not done:
                action, _ = ctl.predict(obs)
                setpoints = _setpoints(ctl, obs)
                st = ctl.status
                assert st is not None  # predict has just taken a step
                yield (
                    f"K {_f(_measurement(obs, o, l0))} {_f(setpoints)} {st.stage} "
                    f"{int(st.motion_impossible)}"
                )
                obs, _, term, trunc, _ = env.step(action)
                done = term or trunc
    finally:
        env.close()


def _setpoints(ctl: AnalyticController, obs: np.ndarray) -> list[float]:
    """The double setpoints of the step ``predict`` just took (its action is float32)."""
    links = ctl.links
    k = round(float(obs[ctl._time_index]) * ctl.episode_time_s / ctl.dt)
    j = min(k + 1, links.rows - 1)
    ff = links._feedforward(j).tolist() if links._moving else [0.0] * 5  # state still loaded
    out = []
    for i in range(5):
        c = servo_setpoint(
            links._q_ref_rows[j][i], links._dq_ref_rows[j][i], ff[i], links._kp_f[i], links._kv_f[i]
        )
        out.append(min(max(c, links._ctrl_lo_f[i]), links._ctrl_hi_f[i]))
    return out


EPISODES = (
    {"phi_star_deg": 30.0, "dl1m": 0.25, "p": 1.0},  # the demo: stages 2, 1, 2
    {"phi_star_deg": 30.0, "dl1m": 0.16, "p": 1.0},  # stages 2, 1, 3, 1, 2
    {"phi_star_deg": 120.0, "dl1m": 0.6, "p": 2.0},  # region 2 only
    {"phi_star_deg": 100.0, "dl1m": 0.05, "p": 0.5},  # singular: motion impossible, held
    {"phi_star_deg": 15.0, "dl1m": 0.6, "p": 1.0},  # beyond a rotary drive's range: held
)


def write_vectors(path: str | Path, quick: bool = False) -> dict[str, int]:
    """Write the vector file; return the number of records of each kind."""
    lines = [f"I {robot_id(RobotParams())}"]
    lines += corrector_records(quick)
    lines += rne_records(20 if quick else 40)
    lines += episode_records(list(EPISODES[:3] if quick else EPISODES))
    lines += episode_records([EPISODES[0]], law="quintic")
    lines += gait_records(quick)
    lines += gait_episode_records(list(GAIT_EPISODES[::2] if quick else GAIT_EPISODES))
    Path(path).write_text("\n".join(lines) + "\n")
    counts: dict[str, int] = {}
    for line in lines:
        counts[line[0]] = counts.get(line[0], 0) + 1
    return counts


__all__ = ["write_vectors"]


# --- the gait block ---------------------------------------------------------------------------
#
# * ``G type forward cycles stroke dx dy dpsi settings[12] goto[6]``: a gait (``ctl_gait_init_*``;
#   settings: l_min[3] l_max[3] stage_time settle margin turn_rate BL law; goto: tol_bl tol_rad
#   approach aim max_turn max_stages);
# * ``N index goal[3] chain[8] done stage[16]``: ``ctl_gait_next`` from the measured chain
#   (o1[2] l[3] phi[3]), the goal set first (goto); stage: fixed[4] phi[3] l[3] duration
#   settle kind purpose smaller fraction;
# * ``O chain[8] none stage[16]``: ``ctl_gait_instead_of`` for the last stage;
# * ``P chain[8] dx dy dpsi k``: ``largest_step`` with the gait's settings;
# * ``F lengths[3] total lo[3] hi[3] out[3]``: ``fit_lengths``;
# * ``W type forward cycles stroke dx dy dpsi settings[12] goto[6] dt episode``, then
#   ``X meas[12] goal[3] setpoint[5] fixed[4] new_stage stage_index done``: a closed-loop
#   episode of ``GaitController`` (observer on) in ``CrawlerLocomotion`` / ``CrawlerGoal``.

GAIT_KINDS = {"reach ahead": 0, "pull ahead": 1, "reach back": 2, "pull back": 3}
GAIT_PURPOSES = {
    "turn towards the goal": 1,
    "turn to the goal's heading": 2,
    "step onto the goal": 3,
}


def _gait_settings(params: RobotParams):
    """The gait block's default settings for a robot (as ``crawler crawl``'s)."""
    from controllers.gait.catalogue import SETTLE_S, STAGE_TIME_S, GaitSettings

    return GaitSettings(
        l_min_m=params.l_min_m,
        l_max_m=params.l_max_m,
        stage_time_s=STAGE_TIME_S,
        settle_s=SETTLE_S,
        body_length_m=params.body_length_m,
    )


def gait_line(tag: str, gait) -> str:
    """The ``G``/``W`` head of a gait: its type and parameters."""
    from crawler_env.control.embedded_gait import GAIT_GOTO, GAIT_INCHWORM, c_gait_type

    kind = c_gait_type(gait)
    s = gait.settings
    settings = [
        *s.l_min_m,
        *s.l_max_m,
        s.stage_time_s,
        s.settle_s,
        s.margin_m,
        s.turn_rate_rad_per_s,
        s.body_length,
        LAW_CODES[s.law],
    ]
    if kind == GAIT_INCHWORM:
        head = [0, int(gait.forward), gait.cycles, gait.stroke, 0.0, 0.0, 0.0]
    elif kind == GAIT_GOTO:
        head = [2, 1, 1, 1.0, 0.0, 0.0, 0.0]
    else:
        head = [1, 1, gait.cycles, 1.0, gait.dx_m, gait.dy_m, gait.dpsi_rad]
    go = [0.01, math.radians(1.0), 0.08, math.radians(8.0), math.radians(45.0), 400, 1, 0.5]
    if kind == GAIT_GOTO:
        go = [gait.tol_bl, gait.tol_rad, gait.approach_m, gait.aim_rad, gait.max_turn_rad]
        go += [gait.max_stages, int(gait.reverse), gait.recenter_below]
    return f"{tag} {_f(head)} {_f(settings)} {_f(go)}"


def stage_fields(stage, fraction: float = 1.0) -> list[float]:
    """A Python ``Stage`` as the C stage's 16 numbers (its kind and purpose from its name)."""
    name = stage.name
    smaller = name.count(" (smaller)")
    base, _, what = name.replace(" (smaller)", "").partition(": ")
    kind = GAIT_KINDS.get(name, 4 if what == "swing the ends" else 5)
    purpose = GAIT_PURPOSES.get(base, 0)
    return [
        *(float(f) for f in stage.fixed),
        *stage.phi_target_rad,
        *stage.l_target_m,
        stage.duration_s,
        stage.settle_s,
        kind,
        purpose,
        smaller,
        fraction,
    ]


def _chain_fields(c) -> list[float]:
    return [*c.o1_m, *c.l_m, *c.phi_rad]


def _next_chain(stage, start, rng: np.random.Generator, noise: float):
    """Where the chain is after ``stage``: its target with the anchored support where it was,
    lengths and angles off by up to ``noise`` (slip, tracking)."""
    from controllers.gait.stages import ChainState
    from controllers.paper.kinematics import chain_points

    l = np.asarray(stage.l_target_m) * (1.0 + rng.uniform(-noise, noise, 3))
    phi = np.asarray(stage.phi_target_rad) + rng.uniform(-noise, noise, 3)
    pts = chain_points(np.zeros(2), np.asarray(stage.l_target_m), np.asarray(stage.phi_target_rad))
    a = stage.anchors[0] - 1
    o1 = start.points()[a] - pts[a] + rng.uniform(-noise, noise, 2) * 0.01
    return ChainState(o1_m=o1, l_m=l, phi_rad=phi)


def _sequence(gait, start, rng, *, stages: int, noise: float, goal=None, refuse_every: int = 0):
    """``N`` (and ``O``, ``P``) records of ``stages`` stages of ``gait`` from ``start``."""
    from controllers.gait.catalogue import largest_step
    from crawler_env.control.embedded_gait import GAIT_STEPPER, c_gait_type

    yield gait_line("G", gait)
    chain = start
    swings = 0
    for index in range(stages):
        if goal is not None:
            gait.goal = goal
        fraction = 1.0
        if c_gait_type(gait) == GAIT_STEPPER:
            if index % 2 == 0:
                fraction = largest_step(chain, gait.settings, gait.dx_m, gait.dy_m, gait.dpsi_rad)
                yield (
                    f"P {_f(_chain_fields(chain))} {_f([gait.dx_m, gait.dy_m, gait.dpsi_rad])} "
                    f"{fraction!r}"
                )
                step_fraction = fraction
            else:
                fraction = step_fraction
        stage = gait.stage(index, chain)
        g = (0.0, 0.0, 0.0) if goal is None else goal
        if stage is None:
            yield f"N {index} {_f(g)} {_f(_chain_fields(chain))} 1 {_f([0.0] * 16)}"
            return
        yield f"N {index} {_f(g)} {_f(_chain_fields(chain))} 0 {_f(stage_fields(stage, fraction))}"
        if refuse_every and stage.name.endswith("swing the ends"):
            swings += 1
            if swings % refuse_every == 0:  # the message module refuses it: a quarter instead
                other = gait.instead_of(stage, chain, "motion impossible")
                yield (
                    f"O {_f(_chain_fields(chain))} {int(other is None)} "
                    f"{_f([0.0] * 16 if other is None else stage_fields(other))}"
                )
                stage = other if other is not None else stage
        elif index == 1:  # a gait without another stage to offer
            other = gait.instead_of(stage, chain, "motion impossible")
            yield f"O {_f(_chain_fields(chain))} {int(other is None)} {_f([0.0] * 16)}"
        chain = _next_chain(stage, chain, rng, noise)


def gait_records(quick: bool = False) -> Iterator[str]:
    """Stage sequences of every cyclic gait and goto's decisions, from measured chains."""
    from controllers.gait.catalogue import GAITS, Goto, Inchworm, Stepper, fit_lengths
    from controllers.gait.stages import ChainState

    params = RobotParams()
    settings = _gait_settings(params)
    l0 = np.asarray(params.l0_m)
    rng = np.random.default_rng(2020)
    straight = ChainState(np.zeros(2), l0, np.zeros(3))
    bent = ChainState(np.array([0.1, -0.05]), l0 * [1.1, 0.9, 1.05], np.array([0.3, 0.1, -0.2]))
    n = 6 if quick else 10
    for name in ("inchworm", "inchworm-back", "turn-left", "turn-right", "shift-left"):
        for start in (straight, bent):
            yield from _sequence(GAITS[name](settings, None, 4), start, rng, stages=n, noise=2e-3)
    yield from _sequence(Inchworm(settings, stroke=0.5, cycles=2), bent, rng, stages=5, noise=1e-3)
    yield from _sequence(GAITS["shift-right"](settings, None, 2), straight, rng, stages=5, noise=0)
    # steps past the links' limits: scaled to the largest fraction that fits
    for step in ({"dpsi_rad": 1.4}, {"dy_m": 0.2}, {"dx_m": 0.08, "dpsi_rad": -0.9}):
        gait = Stepper(settings, cycles=3, name="big step", **step)
        yield from _sequence(gait, bent, rng, stages=6, noise=1e-3)
    # goto: goals ahead, behind, beside, near with another heading; a swing refused now and then
    bl = settings.body_length
    goals = [
        (1.5 * bl, 0.1, 0.0),
        (-1.2 * bl, 0.2, math.pi),
        (0.3, 0.9 * bl, 2.0),
        (0.35, 0.04, -2.5),
        (0.32, -0.05, 0.3),
        (-0.5 * bl, -1.5 * bl, -1.0),
    ]
    for k, goal in enumerate(goals[: 3 if quick else None]):
        goto = Goto(settings, goal=goal)
        yield from _sequence(
            goto, straight if k % 2 else bent, rng, stages=30, noise=2e-3, goal=goal,
            refuse_every=3,
        )  # fmt: skip
    lo = np.asarray(settings.l_min_m) + settings.margin_m
    hi = np.asarray(settings.l_max_m) - settings.margin_m
    for _ in range(10 if quick else 40):
        lengths = rng.uniform(0.12, 0.28, 3)
        total = rng.uniform(0.4, 0.8)
        out = fit_lengths(lengths, total, lo, hi)
        yield f"F {_f(lengths)} {total!r} {_f(lo)} {_f(hi)} {_f(out)}"


def gait_episode_records(runs: list[dict]) -> Iterator[str]:
    """Closed-loop episodes of ``GaitController`` (observer on): observations and setpoints."""
    from controllers.gait.catalogue import GAITS
    from crawler_env import GOAL_ENV_ID, LOCOMOTION_ENV_ID
    from crawler_env.control.gait_controller import GaitController

    for run in runs:
        name, goal = run["gait"], run.get("goal")
        env = make(
            GOAL_ENV_ID if goal else LOCOMOTION_ENV_ID,
            action_mode="absolute",
            episode_time_s=run["time_s"],
        )
        try:
            u = cast("CrawlerLocomotionEnv", env.unwrapped)
            o = u.observation_structure
            settings = _gait_settings(u.params)
            made: dict[str, Gait] = {}

            def make_gait(goal_in_frame, name=name, settings=settings, made=made, run=run):
                made["gait"] = GAITS[name](settings, goal_in_frame, run.get("cycles", 1))
                return made["gait"]

            ctl = GaitController.for_env(env, make_gait)
            obs, _ = env.reset(seed=0, options=None if goal is None else {"goal": goal})
            l0, bl = ctl.l0, float(ctl.l0.sum())
            first = True
            done = False
            while not done:
                before = (ctl.stage_index, ctl.done)
                action, _ = ctl.predict(obs)
                if first:
                    yield f"{gait_line('W', made['gait'])} {u.dt!r} {u.episode_time_s!r}"
                    first = False
                gx, gy, c, s = obs[o["goal"]]
                previous = ctl.links._previous
                assert previous is not None  # the observer (on) keeps each step's setpoints
                setpoints = previous[1]  # the double setpoints of this step
                new = int(before != (ctl.stage_index, ctl.done))  # a stage began or the gait ended
                yield (
                    f"X {_f(_measurement(obs, o, l0))} "
                    f"{_f([bl * gx, bl * gy, math.atan2(s, c)])} {_f(setpoints)} "
                    f"{_f(action[5:] > 0)} {new} {ctl.stage_index} {int(ctl.done)}"
                )
                obs, _, term, trunc, _ = env.step(action)
                done = term or trunc or ctl.done
        finally:
            env.close()


GAIT_EPISODES = (
    {"gait": "inchworm", "time_s": 3.2},
    {"gait": "inchworm-back", "time_s": 3.2},
    {"gait": "turn-left", "time_s": 4.5},
    {"gait": "shift-right", "time_s": 3.2},
    {"gait": "goto", "goal": (-0.25, 0.3, 120.0), "time_s": 14.0},
)
