"""Gymnasium environment: the paper's configuration change with O1 and O4 fixed."""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces, utils
from gymnasium.envs.mujoco.mujoco_env import MujocoEnv

from controllers.corrector import CorrectorTask, plan
from crawler_env import builder, consts, physics
from crawler_env.params import RobotParams
from crawler_env.physics import PAPER_MODES, Indices, SupportMode
from crawler_env.tasks import ReconfigurationTask
from crawler_env.validation import check_scalar

DEFAULT_CAMERA_CONFIG: dict[str, Any] = {
    "distance": 0.75, "elevation": -65.0, "azimuth": 90.0, "lookat": np.array([0.05, -0.05, 0.0]),
}
OBS_SIZE = 38
ACTION_MODES = ("absolute", "delta")
_BADQACC = int(mujoco.mjtWarning.mjWARN_BADQACC)
_REWARD_KEYS = ("reward_progress", "reward_near", "reward_limit", "reward_slip",
                "reward_effort", "reward_success")
_DEG_PER_RAD = 180.0 / math.pi
_RESET_OPTION_KEYS = frozenset({"task", "phi_star_deg", "dl1m", "p"})


class CrawlerReconfigureEnv(MujocoEnv, utils.EzPickle):
    r"""Change the configuration of the three-link crawler with both end supports fixed.

    The robot of Vorochaeva & Savin (2020) starts at φ^0n with every link at l^0, O1 and O4 on
    f_max pads ("fixed"), O2 and O3 on f_min pads ("free"), eq. (5). It must reach φ^0k with
    O1 and O4 where they were and every link back at l^0, within the task's length limits.
    By default each reset draws a task of the paper's family (φ* in [10°, 170°], Δl_1m in
    [0.05, 0.9], p in [0.2, 2]; see ``ReconfigurationTask.from_paper`` for the caps); pass
    ``task=`` or ``reset(options={"phi_star_deg": .., "dl1m": .., "p": ..})`` (or
    ``options={"task": ReconfigurationTask(...)}``) to fix it. The task's limits are the
    drives' stroke for the episode (joint ranges), so no controller can exceed them.

    ## Action space
    ``Box(-1, 1, (5,), float32)``: with ``action_mode="absolute"`` (default) the setpoints of
    the five position drives, normalised to their range as in the table; with
    ``action_mode="delta"`` the rate at which each setpoint moves, ±1 being
    ``delta_rate_slide_rel_per_s`` · l^0 per second for the slides and
    ``delta_rate_hinge_rad_per_s`` for the hinges (smooth setpoints for learning agents; the
    reference controller needs "absolute"). Values beyond ±1 are clipped (and cost ``limit``);
    non-finite values raise ``ValueError`` and never reach the simulation.

    | idx | drive (actuator) | joint   | -1 maps to        | +1 maps to        | unit |
    |-----|------------------|---------|-------------------|-------------------|------|
    | 0   | drive_l1         | slide_1 | l_1,min           | l_1,max           | m    |
    | 1   | drive_l2         | slide_2 | l_2,min           | l_2,max           | m    |
    | 2   | drive_l3         | slide_3 | l_3,min           | l_3,max           | m    |
    | 3   | drive_O2         | hinge_2 | −hinge_range      | +hinge_range      | rad  |
    | 4   | drive_O3         | hinge_3 | −hinge_range      | +hinge_range      | rad  |

    The hinge angles are relative: hinge_2 = φ2 − φ1, hinge_3 = φ3 − φ2.

    ## Observation space
    ``Box(-inf, inf, (38,), float64)``:

    | idx   | observation                                  | unit  |
    |-------|----------------------------------------------|-------|
    | 0-2   | (l_i − l_i^0) / l_i^0                        | –     |
    | 3-5   | φ_i, absolute link angles                    | rad   |
    | 6-8   | (dl_i/dt) / l_i^0                            | 1/s   |
    | 9-11  | dφ_i/dt                                      | rad/s |
    | 12-14 | φ_i^0k, target angles                        | rad   |
    | 15-17 | Δl_i,max / l_i^0                             | –     |
    | 18-20 | Δl_i,min / l_i^0                             | –     |
    | 21    | t / episode_time_s                           | –     |
    | 22-25 | support mode of O1..O4 (1 fixed, 0 free)     | –     |
    | 26-27 | (O1 − O1 at reset) / l_1^0, x and y (slip)   | –     |
    | 28-29 | (O4 − O4 at reset) / l_3^0, x and y (slip)   | –     |
    | 30-34 | current drive setpoints, normalised as the absolute action | – |
    | 35-37 | φ_i − φ_i^0k, the angle errors (redundant with 3-5 and 12-14; a goal-relative
    feature a learner needs at the 0.5° precision of success) | rad |

    ## Rewards
    ``reward = progress + near + limit + slip + effort + success``, each term in
    ``info["reward_<term>"]``:

    - progress: ``w_progress · (E_prev − E)``, with E = ||φ − φ^0k||₂ [rad] + ||(l − l^0)/l^0||₂;
    - limit: ``−w_limit · (Σ max(0, |a_i| − 1) + Σ overtravel_i / l_i^0)``, asking a drive past
      its stroke, and the soft joint-limit penetration;
    - slip: ``−w_slip · Σ_fixed |ΔO_k| / l^0``, the distance the fixed supports moved this step;
    - effort: ``−w_effort · Σ |F_k · v_k| · dt`` [J], sampled at the control rate;
    - near: ``w_near · exp(−(E / near_scale)²)``, a dm_control-style tolerance term that pays
      for staying close to the target (0 by default; the RL baseline trains with it);
    - success: ``w_success`` on the step that succeeds.

    ## Episode end
    Success: every |φ_i − φ_i^0k| <= ``success_tol_phi_deg``, every |l_i − l_i^0| <=
    ``success_tol_l_rel`` · l_i^0, and the fixed supports have not slipped more than
    ``success_tol_slip_rel`` · l^0 (the maneuver is defined with O1 and O4 in place); it
    terminates the episode when ``terminate_on_success``.
    Truncation at ``episode_time_s = maneuver_time_s + settle_time_s``. A diverging
    simulation (non-finite state, |qvel| > ``max_qvel``, or a MuJoCo bad-qacc warning)
    terminates with ``info["sim_unstable"] = True``; the next ``reset`` restores a sound state.

    ## Info
    Besides the reward terms: ``slip_m`` (4, distance of each support from its reset position),
    ``max_slip_fixed_m`` (running max over the fixed supports), ``phi_error_deg``,
    ``l_error_rel``, ``is_success``, ``sim_unstable``, ``time_s``, ``energy_j`` (cumulative),
    ``task_region`` (the corrector's worst region for the task: 2, 1, 3 or 4) and
    ``corrector_stage`` (the corrector's stage at t / maneuver_time_s).

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | task | None | a fixed ``ReconfigurationTask``; None draws from the family |
    | robot_params | RobotParams() | lengths, masses, friction, drives, time step, solver |
    | frame_skip | 10 | physics steps per env step (dt = 0.02 s) |
    | maneuver_time_s | 8 | T, the corrector's maneuver time |
    | settle_time_s | 2 | time after T; the episode lasts T + this |
    | support_modes | fixed, free, free, fixed | friction mode of O1..O4 (eq. 5) |
    | success_tol_phi_deg | 0.5 | angle tolerance of success |
    | success_tol_l_rel | 0.005 | length tolerance of success, × l^0 |
    | success_tol_slip_rel | 0.01 | fixed-support slip allowed, × l^0 |
    | terminate_on_success | True | end the episode on success |
    | action_mode | "absolute" | "absolute" setpoints or "delta" rates |
    | w_progress, w_near, w_limit | 10, 0, 1 | reward weights |
    | w_slip, w_effort, w_success | 300, 1, 10 | reward weights |
    | max_qvel | 1000 | |qvel| above which the simulation has diverged |
    | render_mode, width, height | None, 480, 480 | as in Gymnasium's MuJoCo envs |

    ## Version history
    - v0: initial release.
    """

    metadata = {"render_modes": ["human", "rgb_array", "depth_array"]}  # noqa: RUF012

    def __init__(
        self,
        task: ReconfigurationTask | None = None,
        robot_params: RobotParams | None = None,
        frame_skip: int = 10,
        maneuver_time_s: float = 8.0,
        settle_time_s: float = 2.0,
        support_modes: tuple[str, ...] = PAPER_MODES,
        success_tol_phi_deg: float = 0.5,
        success_tol_l_rel: float = 0.005,
        success_tol_slip_rel: float = 0.01,
        terminate_on_success: bool = True,
        action_mode: str = "absolute",
        delta_rate_slide_rel_per_s: float = 0.5,
        delta_rate_hinge_rad_per_s: float = 1.0,
        w_progress: float = 10.0,
        w_limit: float = 1.0,
        w_slip: float = 300.0,
        w_effort: float = 1.0,
        w_success: float = 10.0,
        w_near: float = 0.0,
        near_scale: float = 0.1,
        max_qvel: float = 1e3,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        default_camera_config: dict[str, Any] | None = None,
        camera_id: int | None = None,
        camera_name: str | None = None,
    ) -> None:
        utils.EzPickle.__init__(
            self, task, robot_params, frame_skip, maneuver_time_s, settle_time_s, support_modes,
            success_tol_phi_deg, success_tol_l_rel, success_tol_slip_rel, terminate_on_success,
            action_mode, delta_rate_slide_rel_per_s, delta_rate_hinge_rad_per_s, w_progress,
            w_limit, w_slip, w_effort, w_success, w_near, near_scale, max_qvel, render_mode,
            width, height,
            default_camera_config, camera_id, camera_name)
        if task is not None and not isinstance(task, ReconfigurationTask):
            raise ValueError(f"task must be a ReconfigurationTask or None, got {task!r}")
        if robot_params is not None and not isinstance(robot_params, RobotParams):
            raise ValueError(f"robot_params must be a RobotParams or None, got {robot_params!r}")
        if isinstance(frame_skip, bool) or not isinstance(frame_skip, int) or frame_skip < 1:
            raise ValueError(f"frame_skip must be an integer >= 1, got {frame_skip!r}")
        self.params = RobotParams() if robot_params is None else robot_params
        self.fixed_task = task
        self.maneuver_time_s = check_scalar("maneuver_time_s", maneuver_time_s, 0.0, 3600.0,
                                            lo_open=True)
        self.settle_time_s = check_scalar("settle_time_s", settle_time_s, 0.0, 3600.0)
        self.episode_time_s = self.maneuver_time_s + self.settle_time_s
        self.support_modes = physics.parse_modes(support_modes)
        self.success_tol_phi_rad = math.radians(
            check_scalar("success_tol_phi_deg", success_tol_phi_deg, 0.0, 180.0, lo_open=True))
        self.success_tol_l_rel = check_scalar("success_tol_l_rel", success_tol_l_rel, 0.0, 1.0,
                                              lo_open=True)
        self.success_tol_slip_rel = check_scalar("success_tol_slip_rel", success_tol_slip_rel,
                                                 0.0, None, lo_open=True)
        self.terminate_on_success = bool(terminate_on_success)
        if action_mode not in ACTION_MODES:
            raise ValueError(f"action_mode must be one of {ACTION_MODES}, got {action_mode!r}")
        self.action_mode = action_mode
        self.delta_rate_slide_rel_per_s = check_scalar(
            "delta_rate_slide_rel_per_s", delta_rate_slide_rel_per_s, 0.0, None, lo_open=True)
        self.delta_rate_hinge_rad_per_s = check_scalar(
            "delta_rate_hinge_rad_per_s", delta_rate_hinge_rad_per_s, 0.0, None, lo_open=True)
        self.weights = {name: check_scalar(name, w, 0.0, None) for name, w in (
            ("w_progress", w_progress), ("w_limit", w_limit), ("w_slip", w_slip),
            ("w_effort", w_effort), ("w_success", w_success), ("w_near", w_near))}
        self._w = tuple(self.weights[f"w_{k[len('reward_'):]}"] for k in _REWARD_KEYS)
        self.near_scale = check_scalar("near_scale", near_scale, 0.0, None, lo_open=True)
        self.max_qvel = check_scalar("max_qvel", max_qvel, 0.0, None, lo_open=True)

        MujocoEnv.__init__(
            self, str(consts.SCENE_XML), frame_skip, observation_space=None,
            render_mode=render_mode, width=width, height=height,
            default_camera_config=DEFAULT_CAMERA_CONFIG if default_camera_config is None
            else default_camera_config,
            camera_id=camera_id, camera_name=camera_name)
        self.metadata = {"render_modes": ["human", "rgb_array", "depth_array"],
                         "render_fps": round(1.0 / self.dt)}
        self.observation_space = spaces.Box(-np.inf, np.inf, (OBS_SIZE,), np.float64)
        self.idx = Indices.of(self.model)
        self.l0_m = self.idx.l0_m.copy()
        self._rest_qpos = self._settled_qpos()
        # Live views of MjData read by every step (an attribute access builds a new view;
        # MujocoEnv keeps one MjData for the env's life and resets it in place).
        d = self.data
        self._views = (d.qpos, d.qvel, d.site_xpos, d.actuator_force, d.actuator_velocity)
        self._badqacc = d.warning[_BADQACC]
        self._ctrl_view = d.ctrl
        self.task: ReconfigurationTask | None = None
        self._reset_options: dict[str, Any] = {}

    # --- simulation set-up -------------------------------------------------------------------

    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        model = builder.build_model(self.params)
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        return model, mujoco.MjData(model)

    def _set_action_space(self) -> spaces.Box:
        self.action_space = spaces.Box(-1.0, 1.0, (self.model.nu,), np.float32)
        return self.action_space

    def _settled_qpos(self) -> np.ndarray:
        """qpos of the straight robot resting on its pads (pads and root height settled)."""
        data = mujoco.MjData(self.model)
        mujoco.mj_resetDataKeyframe(self.model, data, 0)
        mujoco.mj_step(self.model, data, nstep=max(1, round(1.0 / self.model.opt.timestep)))
        return data.qpos.copy()

    def _step_mujoco_simulation(self, ctrl: np.ndarray | list[float], n_frames: int) -> None:
        # Unlike MujocoEnv, no mj_rnePostConstraint: nothing here reads cacc/cfrc.
        self._ctrl_view[:] = ctrl
        mujoco.mj_step(self.model, self.data, nstep=n_frames)

    # --- action mapping ----------------------------------------------------------------------

    def action_to_ctrl(self, action: np.ndarray) -> np.ndarray:
        """Map a normalised action in [-1, 1] to drive setpoints (slide offset [m], hinge [rad])."""
        lo, hi = self.model.actuator_ctrlrange[self.idx.actuators].T
        return lo + 0.5 * (np.clip(action, -1.0, 1.0) + 1.0) * (hi - lo)

    def ctrl_to_action(self, ctrl: np.ndarray) -> np.ndarray:
        """Inverse of ``action_to_ctrl`` (a zero-width range maps to 0)."""
        lo, hi = self.model.actuator_ctrlrange[self.idx.actuators].T
        span = hi - lo
        safe = np.where(span > 0, span, 1.0)
        return np.where(span > 0, 2.0 * (np.asarray(ctrl) - lo) / safe - 1.0, 0.0)

    # --- Gymnasium API -----------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        options = {} if options is None else dict(options)
        unknown = set(options) - _RESET_OPTION_KEYS
        if unknown:
            raise ValueError(f"unknown reset option(s) {sorted(unknown)}; allowed: "
                             f"{sorted(_RESET_OPTION_KEYS)}")
        self._reset_options = options
        return super().reset(seed=seed, options=options)

    def reset_model(self) -> np.ndarray:
        self.task = self._choose_task(self._reset_options)
        self.task.check_closure(self.l0_m)
        dl_max, dl_min = self.task.limits_m(self.l0_m)
        idx = self.idx
        for i in range(3):
            jid = self.model.actuator_trnid[idx.actuators[i], 0]
            self.model.jnt_range[jid] = (-dl_min[i], dl_max[i])
            self.model.actuator_ctrlrange[idx.actuators[i]] = (-dl_min[i], dl_max[i])
        builder.fit_elements(self.model, self.l0_m + dl_max)

        phi0 = np.asarray(self.task.phi_initial_rad)
        qpos = self._rest_qpos.copy()
        qpos[idx.root_qpos[:2]] = 0.0
        qpos[idx.root_qpos[3]] = phi0[0]
        qpos[idx.slide_qpos] = 0.0
        qpos[idx.hinge_qpos] = np.diff(phi0)
        self.data.qpos[:] = qpos
        self.data.qvel[:] = 0.0
        self.data.ctrl[idx.actuators] = qpos[idx.driven_qpos]
        physics.set_support_modes(self.model, self.support_modes)
        mujoco.mj_forward(self.model, self.data)

        # Per-episode constants, computed once so that step() stays lean. The hot path of step()
        # works on Python floats: for 3-5 element vectors one numpy call costs more than the
        # whole scalar arithmetic (see the benchmark's "Python overhead" row).
        fixed = [m is SupportMode.FIXED for m in self.support_modes]
        self._fixed_k = [k for k in range(4) if fixed[k]]
        self._fixed_obs = [float(f) for f in fixed]
        self._l0 = self.l0_m.tolist()
        self._l0_mean = float(self.l0_m.mean())
        phi_target = np.asarray(self.task.phi_target_rad)
        self._target = phi_target.tolist()
        self._stroke_lo, self._stroke_hi = (-dl_min).tolist(), dl_max.tolist()
        ctrl_lo, ctrl_hi = self.model.actuator_ctrlrange[idx.actuators].T.copy()
        self._ctrl_lo = ctrl_lo.tolist()  # action_to_ctrl's ranges for this episode
        self._ctrl_span = (ctrl_hi - ctrl_lo).tolist()
        self._ctrl_hi = [lo + sp for lo, sp in zip(self._ctrl_lo, self._ctrl_span, strict=True)]
        # _get_obs: a zero-width range maps to 0 (mask 0), any other exactly (mask 1)
        self._span_safe = [sp if sp > 0 else 1.0 for sp in self._ctrl_span]
        self._span_mask = [1.0 if sp > 0 else 0.0 for sp in self._ctrl_span]
        self._dt = self.dt
        self._setpoint = self.data.ctrl[idx.actuators].tolist()  # the drives' current setpoints
        self._delta_step = (self._dt * np.concatenate((
            self.delta_rate_slide_rel_per_s * self.l0_m,
            [self.delta_rate_hinge_rad_per_s] * 2))).tolist()
        self._slip_tol_m = self.success_tol_slip_rel * self._l0_mean
        self._task_obs = np.concatenate((phi_target, self.task.dl_max_rel,
                                         self.task.dl_min_rel)).tolist()
        # Addresses read by step(): chain joints (yaw, hinge_2, hinge_3, slide_1..3), sites.
        self._chain_q = idx.chain_qpos.tolist()
        self._chain_v = idx.chain_dof.tolist()
        self._sites = idx.support_sites.tolist()
        self._anchor_xyz = self.data.site_xpos[idx.support_sites].tolist()  # rows x, y, z
        self._prev_support = self._anchor_xyz
        self._max_slip_fixed = 0.0
        self._energy = 0.0
        self._time = 0.0
        self._plan = plan(self.corrector_task(), n_samples=1001)
        self._region = self._plan.worst_region
        self._plan_stage = self._plan.stage.tolist()
        self._plan_last = len(self._plan.tau) - 1
        l, phi, dl, dphi = self._chain(self.data.qpos.tolist(), self.data.qvel.tolist())
        l_err = [(li - l0) / l0 for li, l0 in zip(l, self._l0, strict=True)]
        phi_err = [p - t for p, t in zip(phi, self._target, strict=True)]
        self._error = _task_error(phi_err, l_err)
        self._last_obs = self._get_obs(l_err, phi, dl, dphi, self._anchor_xyz, phi_err)
        return self._last_obs

    @property
    def corrector_plan(self):
        """The corrector's references for the current task (``ReferenceTrajectory``, 1001
        samples over τ = t / maneuver_time_s), planned at reset; what ``corrector_stage`` reads."""
        if self.task is None:
            raise RuntimeError("call reset() first")
        return self._plan

    @property
    def support_anchors_m(self) -> np.ndarray:
        """Positions of O1..O4 at reset [m], shape (4, 2): slip is measured from here."""
        return np.array(self._anchor_xyz)[:, :2]

    def corrector_task(self) -> CorrectorTask:
        """The current task in the corrector's terms (metres, O1 at its reset position)."""
        if self.task is None:
            raise RuntimeError("call reset() first")
        dl_max, dl_min = self.task.limits_m(self.l0_m)
        return CorrectorTask(
            phi_initial_rad=np.asarray(self.task.phi_initial_rad),
            phi_target_rad=np.asarray(self.task.phi_target_rad),
            l0=self.l0_m.copy(), dl_max=dl_max, dl_min=dl_min, o1=np.zeros(2))

    def step(self, action: np.ndarray):
        # The hot path works on Python floats with the 3 links, 4 supports and 5 drives
        # unrolled: for vectors this small, one numpy call or one list comprehension costs
        # more than the arithmetic (benchmark row 2e, "Python overhead per step").
        if type(action) is np.ndarray and action.shape == (5,) and action.dtype.kind == "f":
            act = action.tolist()  # the common case, without a float64 copy
        else:
            a = np.asarray(action, dtype=np.float64)
            if a.shape != (self.model.nu,):
                raise ValueError(f"action must have shape ({self.model.nu},), got {a.shape}")
            act = a.tolist()
        if not all(map(math.isfinite, act)):
            raise ValueError(f"action must be finite, got {act}")
        ctrl, beyond = self._setpoints(act)
        self._setpoint = ctrl
        self._step_mujoco_simulation(ctrl, self.frame_skip)
        self._time += self._dt

        qpos_v, qvel_v, xpos_v, force_v, vel_v = self._views
        qpos, qvel = qpos_v.tolist(), qvel_v.tolist()
        # Diverged: a MuJoCo bad-qacc warning, a non-finite state (a sum is finite only if
        # every term is; no sound state has |q| near 1e308) or |qvel| beyond max_qvel.
        if (self._badqacc.number > 0 or not math.isfinite(sum(qpos) + sum(qvel))
                or max(map(abs, qvel)) > self.max_qvel):
            info = {"sim_unstable": True, "is_success": False, "time_s": self._time}
            return self._last_obs.copy(), 0.0, True, False, info
        l, phi, dl, dphi = self._chain(qpos, qvel)

        # Support slip: distance of O1..O4 from their reset positions, and over this step.
        xpos = xpos_v.tolist()
        i1, i2, i3, i4 = self._sites
        s1, s2, s3, s4 = supports = (xpos[i1], xpos[i2], xpos[i3], xpos[i4])  # rows x, y, z
        (a1x, a1y, _), (a2x, a2y, _), (a3x, a3y, _), (a4x, a4y, _) = self._anchor_xyz
        slip = [math.hypot(s1[0] - a1x, s1[1] - a1y), math.hypot(s2[0] - a2x, s2[1] - a2y),
                math.hypot(s3[0] - a3x, s3[1] - a3y), math.hypot(s4[0] - a4x, s4[1] - a4y)]
        prev = self._prev_support
        self._prev_support = supports
        fixed_step_slip = 0.0  # how far the fixed supports moved this step
        for k in self._fixed_k:
            now, before = supports[k], prev[k]
            fixed_step_slip += math.hypot(now[0] - before[0], now[1] - before[1])
            if slip[k] > self._max_slip_fixed:
                self._max_slip_fixed = slip[k]

        # Energy of the drives this step, sum |F v| dt, sampled at the control rate.
        f1, f2, f3, f4, f5 = force_v.tolist()
        v1, v2, v3, v4, v5 = vel_v.tolist()
        energy_step = (abs(f1 * v1) + abs(f2 * v2) + abs(f3 * v3) + abs(f4 * v4)
                       + abs(f5 * v5)) * self._dt
        self._energy += energy_step

        # Task errors and the soft stroke limits.
        (l01, l02, l03), (t1, t2, t3) = self._l0, self._target
        (lo1, lo2, lo3), (hi1, hi2, hi3) = self._stroke_lo, self._stroke_hi
        d1, d2, d3 = l[0] - l01, l[1] - l02, l[2] - l03  # strokes [m]
        overtravel = (max(0.0, d1 - hi1, lo1 - d1) / l01 + max(0.0, d2 - hi2, lo2 - d2) / l02
                      + max(0.0, d3 - hi3, lo3 - d3) / l03)
        phi_err = [phi[0] - t1, phi[1] - t2, phi[2] - t3]
        l_err = [d1 / l01, d2 / l02, d3 / l03]
        error = _task_error(phi_err, l_err)
        tol_phi, tol_l = self.success_tol_phi_rad, self.success_tol_l_rel
        success = (max(map(abs, phi_err)) <= tol_phi and max(map(abs, l_err)) <= tol_l
                   and self._max_slip_fixed <= self._slip_tol_m)

        w_progress, w_near, w_limit, w_slip, w_effort, w_success = self._w
        excess = 0.0  # how far the action asked beyond ±1
        for x in act:
            if x > 1.0 or x < -1.0:
                excess += abs(x) - 1.0
        terms = (
            w_progress * (self._error - error),
            w_near * math.exp(-(error / self.near_scale) ** 2),
            -w_limit * (excess + beyond + overtravel),
            -w_slip * fixed_step_slip / self._l0_mean,
            -w_effort * energy_step,
            w_success * float(success),
        )
        self._error = error
        reward = float(sum(terms))
        terminated = success and self.terminate_on_success
        truncated = self._time >= self.episode_time_s - 1e-9
        k = round(min(self._time / self.maneuver_time_s, 1.0) * self._plan_last)
        p1, p2, p3 = phi_err
        info = {  # one literal: the cheapest way to build it
            "reward_progress": terms[0], "reward_near": terms[1], "reward_limit": terms[2],
            "reward_slip": terms[3], "reward_effort": terms[4], "reward_success": terms[5],
            "slip_m": np.array(slip), "max_slip_fixed_m": self._max_slip_fixed,
            "phi_error_deg": np.array([p1 * _DEG_PER_RAD, p2 * _DEG_PER_RAD, p3 * _DEG_PER_RAD]),
            "l_error_rel": np.array(l_err), "is_success": success, "sim_unstable": False,
            "time_s": self._time, "energy_j": self._energy, "task_region": self._region,
            "corrector_stage": self._plan_stage[k]}
        self._last_obs = self._get_obs(l_err, phi, dl, dphi, supports, phi_err)
        if self.render_mode == "human":
            self.render()
        return self._last_obs.copy(), reward, terminated, truncated, info

    def _setpoints(self, act: list[float]) -> tuple[list[float], float]:
        """Drive setpoints for a finite action, and how far (in steps) delta mode was clipped."""
        lo, span = self._ctrl_lo, self._ctrl_span
        ctrl = [0.0] * 5
        beyond = 0.0
        if self.action_mode == "absolute":  # action_to_ctrl with the episode's ranges
            for i in range(5):
                x = act[i]
                c = -1.0 if x < -1.0 else 1.0 if x > 1.0 else x
                ctrl[i] = lo[i] + 0.5 * (c + 1.0) * span[i]
        else:  # "delta": the action moves the setpoints at a bounded rate
            sp, ds, hi = self._setpoint, self._delta_step, self._ctrl_hi
            for i in range(5):
                x = act[i]
                c = -1.0 if x < -1.0 else 1.0 if x > 1.0 else x
                wanted = sp[i] + c * ds[i]
                ctrl[i] = lo[i] if wanted < lo[i] else hi[i] if wanted > hi[i] else wanted
                beyond += abs(wanted - ctrl[i]) / ds[i]
        return ctrl, beyond

    def _get_reset_info(self) -> dict[str, Any]:
        return {"task_region": self._region, "is_success": False,
                "sim_unstable": False, "time_s": 0.0, "max_slip_fixed_m": 0.0}

    # --- helpers -----------------------------------------------------------------------------

    def _choose_task(self, options: dict[str, Any]) -> ReconfigurationTask:
        if "task" in options:
            if len(options) > 1:
                raise ValueError("reset option 'task' excludes phi_star_deg, dl1m and p")
            task = options["task"]
            if not isinstance(task, ReconfigurationTask):
                raise ValueError(f"reset option 'task' must be a ReconfigurationTask, got {task!r}")
            return task
        if options:
            missing = {"phi_star_deg", "dl1m", "p"} - set(options)
            if missing:
                raise ValueError(f"reset options need phi_star_deg, dl1m and p together; "
                                 f"missing {sorted(missing)}")
            return ReconfigurationTask.from_paper(options["phi_star_deg"], options["dl1m"],
                                                  options["p"])
        if self.fixed_task is not None:
            return self.fixed_task
        return ReconfigurationTask.sample(self.np_random)

    def _chain(self, qpos: list[float], qvel: list[float]
               ) -> tuple[list[float], list[float], list[float], list[float]]:
        """``physics.chain_state`` on Python floats: l_i [m], φ_i [rad] and their rates."""
        iq, iv, l0 = self._chain_q, self._chain_v, self._l0
        yaw, h2, h3 = qpos[iq[0]], qpos[iq[1]], qpos[iq[2]]
        wy, w2, w3 = qvel[iv[0]], qvel[iv[1]], qvel[iv[2]]
        return ([l0[0] + qpos[iq[3]], l0[1] + qpos[iq[4]], l0[2] + qpos[iq[5]]],
                [yaw, yaw + h2, yaw + (h2 + h3)],
                [qvel[iv[3]], qvel[iv[4]], qvel[iv[5]]],
                [wy, wy + w2, wy + (w2 + w3)])

    def _get_obs(self, l_err: list[float], phi: list[float], dl: list[float],
                 dphi: list[float], supports: tuple[list[float], ...],
                 phi_err: list[float]) -> np.ndarray:
        """The observation of the table in the class docstring (l_err = (l − l^0) / l^0)."""
        l01, l02, l03 = self._l0
        (a1x, a1y, _), (a4x, a4y, _) = self._anchor_xyz[0], self._anchor_xyz[3]
        o1, o4 = supports[0], supports[3]
        s1, s2, s3, s4, s5 = self._setpoint
        c1, c2, c3, c4, c5 = self._ctrl_lo
        w1, w2, w3, w4, w5 = self._span_safe
        m1, m2, m3, m4, m5 = self._span_mask
        return np.array([
            *l_err,  # 0-2
            phi[0], phi[1], phi[2],  # 3-5
            dl[0] / l01, dl[1] / l02, dl[2] / l03,  # 6-8
            dphi[0], dphi[1], dphi[2],  # 9-11
            *self._task_obs,  # 12-20
            self._time / self.episode_time_s,  # 21
            *self._fixed_obs,  # 22-25
            (o1[0] - a1x) / l01, (o1[1] - a1y) / l01, (o4[0] - a4x) / l03, (o4[1] - a4y) / l03,
            # 30-34: the setpoints normalised as the absolute action (0 for a zero-width range)
            (2.0 * (s1 - c1) / w1 - 1.0) * m1, (2.0 * (s2 - c2) / w2 - 1.0) * m2,
            (2.0 * (s3 - c3) / w3 - 1.0) * m3, (2.0 * (s4 - c4) / w4 - 1.0) * m4,
            (2.0 * (s5 - c5) / w5 - 1.0) * m5,
            *phi_err,  # 35-37
        ], dtype=np.float64)


def _task_error(phi_err: list[float], l_err: list[float]) -> float:
    """E = ||φ − φ^0k||₂ + ||(l − l^0)/l^0||₂, the potential of the progress term."""
    (p1, p2, p3), (e1, e2, e3) = phi_err, l_err
    return math.sqrt(p1 * p1 + p2 * p2 + p3 * p3) + math.sqrt(e1 * e1 + e2 * e2 + e3 * e3)
