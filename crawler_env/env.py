"""Gymnasium environment: the paper's configuration change with O1 and O4 fixed."""

from __future__ import annotations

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
OBS_SIZE = 35
ACTION_MODES = ("absolute", "delta")
_BADQACC = int(mujoco.mjtWarning.mjWARN_BADQACC)
_REWARD_KEYS = ("reward_progress", "reward_near", "reward_limit", "reward_slip",
                "reward_effort", "reward_success")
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
    ``Box(-inf, inf, (30,), float64)``:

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
    | robot_params | RobotParams() | lengths, masses, friction, drives, time step |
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
        self.success_tol_phi_rad = np.deg2rad(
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

    def _step_mujoco_simulation(self, ctrl: np.ndarray, n_frames: int) -> None:
        # Unlike MujocoEnv, no mj_rnePostConstraint: nothing here reads cacc/cfrc.
        self.data.ctrl[:] = ctrl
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

        # Per-episode constants, computed once so that step() stays lean.
        self._fixed = np.array([m is SupportMode.FIXED for m in self.support_modes])
        self._fixed_any = bool(self._fixed.any())
        self._fixed_obs = self._fixed.astype(float)
        self._l0_mean = float(self.l0_m.mean())
        self._phi_target = np.asarray(self.task.phi_target_rad)
        self._stroke_lo, self._stroke_hi = -dl_min, dl_max
        self._ctrl_lo, ctrl_hi = self.model.actuator_ctrlrange[idx.actuators].T.copy()
        self._ctrl_span = ctrl_hi - self._ctrl_lo  # action_to_ctrl's ranges for this episode
        self._span_ok = self._ctrl_span > 0
        self._span_safe = np.where(self._span_ok, self._ctrl_span, 1.0)
        self._dt = self.dt
        self._setpoint = self.data.ctrl[idx.actuators].copy()  # the drives' current setpoints
        self._delta_step = self._dt * np.concatenate((
            self.delta_rate_slide_rel_per_s * self.l0_m, [self.delta_rate_hinge_rad_per_s] * 2))
        self._slip_tol_m = self.success_tol_slip_rel * float(self.l0_m.mean())
        self._task_obs = np.concatenate((self._phi_target, self.task.dl_max_rel,
                                         self.task.dl_min_rel))
        self._anchor = physics.support_positions(self.model, self.data)
        self._prev_support = self._anchor.copy()
        self._max_slip_fixed = 0.0
        self._energy = 0.0
        self._time = 0.0
        self._plan = plan(self.corrector_task(), n_samples=1001)
        self._region = self._plan.worst_region
        l, phi, dl, dphi = physics.chain_state(self.model, self.data)
        self._error = self._task_error(phi - self._phi_target, (l - self.l0_m) / self.l0_m)
        self._last_obs = self._get_obs(l, phi, dl, dphi, self._anchor)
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
        return self._anchor.copy()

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
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (self.model.nu,):
            raise ValueError(f"action must have shape ({self.model.nu},), got {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError(f"action must be finite, got {a.tolist()}")
        if self.action_mode == "absolute":
            # action_to_ctrl with the episode's ranges; the shape is checked: no do_simulation
            ctrl = self._ctrl_lo + 0.5 * (a.clip(-1.0, 1.0) + 1.0) * self._ctrl_span
            beyond = 0.0
        else:  # "delta": the action moves the setpoints at a bounded rate
            wanted = self._setpoint + a.clip(-1.0, 1.0) * self._delta_step
            ctrl = wanted.clip(self._ctrl_lo, self._ctrl_lo + self._ctrl_span)
            beyond = float((np.abs(wanted - ctrl) / self._delta_step).sum())
        self._setpoint = ctrl
        self._step_mujoco_simulation(ctrl, self.frame_skip)
        self._time += self._dt

        if self._unstable():
            info = {"sim_unstable": True, "is_success": False, "time_s": self._time}
            return self._last_obs.copy(), 0.0, True, False, info

        m, d, l0 = self.model, self.data, self.l0_m
        l, phi, dl, dphi = physics.chain_state(m, d)
        supports = physics.support_positions(m, d)
        step_slip = _norm_rows(supports - self._prev_support)
        self._prev_support = supports
        slip = _norm_rows(supports - self._anchor)
        if self._fixed_any:
            self._max_slip_fixed = max(self._max_slip_fixed, float(slip[self._fixed].max()))
        energy_step = float(np.abs(d.actuator_force * d.actuator_velocity).sum()) * self._dt
        self._energy += energy_step

        stroke = l - l0
        overtravel = np.maximum(0.0, np.maximum(stroke - self._stroke_hi, self._stroke_lo - stroke))
        phi_err = phi - self._phi_target
        l_err = stroke / l0
        error = self._task_error(phi_err, l_err)
        success = bool((np.abs(phi_err) <= self.success_tol_phi_rad).all()
                       and (np.abs(l_err) <= self.success_tol_l_rel).all()
                       and self._max_slip_fixed <= self._slip_tol_m)
        w = self.weights
        terms = (
            w["w_progress"] * (self._error - error),
            w["w_near"] * float(np.exp(-(error / self.near_scale) ** 2)),
            -w["w_limit"] * float(np.maximum(0.0, np.abs(a) - 1.0).sum() + beyond
                                  + (overtravel / l0).sum()),
            -w["w_slip"] * float(step_slip[self._fixed].sum()) / self._l0_mean,
            -w["w_effort"] * energy_step,
            w["w_success"] * float(success),
        )
        self._error = error
        reward = float(sum(terms))
        terminated = success and self.terminate_on_success
        truncated = self._time >= self.episode_time_s - 1e-9
        k = round(min(self._time / self.maneuver_time_s, 1.0) * (len(self._plan.tau) - 1))
        info = dict(zip(_REWARD_KEYS, terms, strict=True))
        info.update(
            slip_m=slip, max_slip_fixed_m=self._max_slip_fixed,
            phi_error_deg=np.rad2deg(phi_err), l_error_rel=l_err, is_success=success,
            sim_unstable=False, time_s=self._time, energy_j=self._energy,
            task_region=self._region, corrector_stage=int(self._plan.stage[k]))
        self._last_obs = self._get_obs(l, phi, dl, dphi, supports)
        if self.render_mode == "human":
            self.render()
        return self._last_obs.copy(), reward, terminated, truncated, info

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

    @staticmethod
    def _task_error(phi_err: np.ndarray, l_err: np.ndarray) -> float:
        """E = ||φ − φ^0k||₂ + ||(l − l^0)/l^0||₂, the potential of the progress term."""
        return float(np.sqrt(phi_err @ phi_err) + np.sqrt(l_err @ l_err))

    def _unstable(self) -> bool:
        d = self.data
        if d.warning[_BADQACC].number > 0 or not np.isfinite(d.qpos).all():
            return True
        # A NaN or infinite velocity fails this comparison too: qvel is checked to be finite.
        return not np.abs(d.qvel).max() <= self.max_qvel

    def _get_obs(self, l: np.ndarray, phi: np.ndarray, dl: np.ndarray, dphi: np.ndarray,
                 supports: np.ndarray) -> np.ndarray:
        l0 = self.l0_m
        obs = np.empty(OBS_SIZE)  # filled slice by slice: cheaper than concatenating 9 parts
        obs[0:3] = (l - l0) / l0
        obs[3:6] = phi
        obs[6:9] = dl / l0
        obs[9:12] = dphi
        obs[12:21] = self._task_obs
        obs[21] = self._time / self.episode_time_s
        obs[22:26] = self._fixed_obs
        obs[26:28] = (supports[0] - self._anchor[0]) / l0[0]
        obs[28:30] = (supports[3] - self._anchor[3]) / l0[2]
        obs[30:35] = np.where(self._span_ok, 2.0 * (self._setpoint - self._ctrl_lo)
                              / self._span_safe - 1.0, 0.0)
        return obs


def _norm_rows(v: np.ndarray) -> np.ndarray:
    """Euclidean norm of each row of an (n, 2) array (cheaper than np.linalg.norm here)."""
    return np.sqrt(v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1])
