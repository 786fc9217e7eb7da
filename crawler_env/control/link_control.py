"""The link control block (paper, section 7) in closed loop: five loops, l1, l2, l3 and the
rotary drives at O2 and O3, with PD plus feed-forward (eq. 41) on the model's position servos.

The law itself is ``controllers.paper.link_control`` (pure numpy: eq. 41, its error dynamics
eq. 43 and Lyapunov function eq. 44-45, the servo setpoint that realises it); this block feeds
it the feed-forward J q*'' + μ q*' − f_ext of the controller's own MuJoCo model of the robot
and, optionally, a disturbance observer's f̂_ext. Both ``AnalyticController`` and the gait
block's ``GaitController`` drive the robot through it; ``tests/test_analytic_controller.py``
checks its errors against eq. 43-45.
"""

from __future__ import annotations

import mujoco
import numpy as np

from controllers.paper.link_control import servo_setpoint
from controllers.validation import check_scalar
from crawler_env import build_model
from crawler_env.model.params import RobotParams
from crawler_env.model.physics import Indices


class LinkControlBlock:
    """Level 3: five loops with PD plus feed-forward (eq. 41) on position servos.

    ``set_references`` takes the references at the control times (row 0 one step before
    t = 0, for the differences); ``action`` returns the normalised servo setpoints for the
    measured state at row ``j``.

    The disturbance observer (``observer=True``; the paper, section 7, suggests one) estimates
    the f_ext of eq. (40) that the model does not know, chiefly the friction of the free
    supports: f̂_ext is the low-passed residual of the drives' dynamics, the model's
    M(q) q'' + c(q, q') + μ q' with the measured accelerations (differences of the measured
    rates) minus the force the servos applied, and eq. (41) subtracts it. At rest this is an
    integral action against the static friction that otherwise leaves a steady-state error.

    Args:
        params: The robot's parameters (the controller's model of the plant).
        control_dt_s: Control period (the env's ``dt``).
        feedforward: Include J q*'' + μ q*' − f_ext of eq. (41); False leaves plain PD.
        observer: Estimate f_ext with the disturbance observer.
        observer_time_s: Time constant of the observer's low-pass filter, in (0, 10].
    """

    def __init__(
        self,
        params: RobotParams,
        control_dt_s: float,
        feedforward: bool = True,
        observer: bool = False,
        observer_time_s: float = 0.2,
    ) -> None:
        self.params = params
        self.dt = check_scalar("control_dt_s", control_dt_s, 0.0, 10.0, lo_open=True)
        self.feedforward = bool(feedforward)
        self.observer = bool(observer)
        tau = check_scalar("observer_time_s", observer_time_s, 0.0, 10.0, lo_open=True)
        self._alpha = self.dt / (tau + self.dt)  # one step of the first-order low-pass
        self.model = build_model(params)
        self.data = mujoco.MjData(self.model)
        self.idx = Indices.of(self.model)
        self.l0 = self.idx.l0_m.copy()
        self._l0_f = self.l0.tolist()
        p = params
        self.kp = np.array([p.slide_kp_n_per_m] * 3 + [p.hinge_kp_nm_per_rad] * 2)
        self.kv = np.array([p.slide_kv_ns_per_m] * 3 + [p.hinge_kv_nms_per_rad] * 2)
        self.damping = self.model.dof_damping[self.idx.driven_dof].copy()
        self.armature = self.model.dof_armature[self.idx.driven_dof].copy()
        self._views = (self.data.qpos, self.data.qvel, self.data.qacc)  # live MjData views
        # Zero once: _feedforward writes only the chain's entries (root x, y, z and the pads
        # stay at 0) and this MjData is the controller's own.
        self.data.qpos[:] = 0.0
        self.data.qvel[:] = 0.0
        self._rne = np.zeros(self.model.nv)  # M(q) q'' + c(q, q') of the driven rows' model
        # The state's addresses, read in the order _feedforward writes them.
        self._q_adr = [
            int(self.idx.root_qpos[3]),
            *self.idx.slide_qpos.tolist(),
            *self.idx.hinge_qpos.tolist(),
        ]
        self._v_adr = [
            int(self.idx.root_dof[3]),
            *self.idx.slide_dof.tolist(),
            *self.idx.hinge_dof.tolist(),
        ]
        self._kp_f, self._kv_f = self.kp.tolist(), self.kv.tolist()
        self._limit = [p.slide_force_limit_n] * 3 + [p.hinge_torque_limit_nm] * 2
        self._rne_meas = np.zeros(self.model.nv)
        self._qacc_meas = np.zeros(self.model.nv)
        self._f_hat = [0.0] * 5  # the observer's estimate f̂_ext (driven joints' units)
        self._driven = self.idx.driven_dof.tolist()
        self._armature_f, self._damping_f = self.armature.tolist(), self.damping.tolist()
        self._previous: tuple[list[float], list[float]] | None = None
        self.rows = 0

    def set_references(
        self,
        l_m: np.ndarray,
        phi_rad: np.ndarray,
        o1_m: np.ndarray | None,
        ctrl_lo: np.ndarray,
        ctrl_hi: np.ndarray,
        moving: bool = True,
    ) -> None:
        """Track l*, φ* (and O1*) sampled every ``dt``; ``ctrl_lo/hi`` are the drives' ranges.

        ``moving=False`` holds the first row with the feed-forward off (a refused plan).
        """
        self.references = (l_m, phi_rad, o1_m)  # what is tracked, for recordings
        self._q_ref = np.concatenate((l_m - self.l0, np.diff(phi_rad, axis=1)), axis=1)
        yaw_ref = phi_rad[:, 0]
        self._dq_ref = np.gradient(self._q_ref, self.dt, axis=0)
        self._q_ref_rows, self._dq_ref_rows = self._q_ref.tolist(), self._dq_ref.tolist()
        # Reference accelerations of every dof (driven joints, link 1's yaw and O1), row j for
        # the j-th control step: what mj_rne multiplies M(q) with in _feedforward.
        n = len(self._q_ref)
        self._qacc_ref = np.zeros((n, self.model.nv))
        self._qacc_ref[:, self.idx.driven_dof] = np.gradient(self._dq_ref, self.dt, axis=0)
        self._qacc_ref[:, self.idx.root_dof[3]] = np.gradient(
            np.gradient(yaw_ref, self.dt), self.dt
        )
        if o1_m is not None:
            for k in range(2):
                self._qacc_ref[:, self.idx.root_dof[k]] = np.gradient(
                    np.gradient(o1_m[:, k], self.dt), self.dt
                )
        # The state-independent part of the feed-forward: μ q*' (joint damping, eq. 41) and the
        # drives' armature (rotor inertia, in M(q) but not in mj_rne's rigid-body pass).
        self._ff_const = (
            self.damping * self._dq_ref + self.armature * self._qacc_ref[:, self.idx.driven_dof]
        )
        self._ctrl_lo_f, self._ctrl_hi_f = list(map(float, ctrl_lo)), list(map(float, ctrl_hi))
        self._span_f = [h - lo for lo, h in zip(self._ctrl_lo_f, self._ctrl_hi_f, strict=True)]
        self._moving = bool(moving)
        self.rows = n
        self._f_hat = [0.0] * 5
        self._previous = None

    @property
    def f_ext_hat(self) -> np.ndarray:
        """The observer's estimate of f_ext, (5,) in the driven joints' units."""
        return np.array(self._f_hat)

    def action(self, state: list[float], j: int) -> np.ndarray:
        """Normalised setpoints for the measured ``state`` (l_rel, φ, dl_rel, dφ: 12 floats)
        at reference row ``j`` (clamped to the last row)."""
        j = min(j, self.rows - 1)
        if self._moving and (self.feedforward or self.observer):
            self._load(state)
        ff = self._feedforward(j).tolist() if self.feedforward and self._moving else [0.0] * 5
        if self.observer:
            f_hat = self._observe(state)
            ff = [f - h for f, h in zip(ff, f_hat, strict=True)]
        # Five loops on Python floats (numpy's per-call cost exceeds the arithmetic here):
        # eq. (41) as a servo setpoint, clipped to the drive's stroke, normalised to [-1, 1].
        q_ref, dq_ref = self._q_ref_rows[j], self._dq_ref_rows[j]
        lo, hi, span = self._ctrl_lo_f, self._ctrl_hi_f, self._span_f
        kp, kv = self._kp_f, self._kv_f
        action = [0.0] * 5
        setpoints = [0.0] * 5
        for i in range(5):
            c = servo_setpoint(q_ref[i], dq_ref[i], ff[i], kp[i], kv[i])
            c = lo[i] if c < lo[i] else hi[i] if c > hi[i] else c
            setpoints[i] = c
            action[i] = 2.0 * (c - lo[i]) / span[i] - 1.0 if span[i] > 0 else 0.0
        if self.observer:
            self._previous = (state, setpoints)
        return np.array(action, dtype=np.float32)

    def _observe(self, state: list[float]) -> list[float]:
        """Update f̂_ext from the motion since the last step (see the class docstring)."""
        if self._previous is None or not self._moving:
            return list(self._f_hat)
        before, u = self._previous
        (e1, e2, e3, phi1, phi2, phi3, v1, v2, v3, w1, w2, w3), (l01, l02, l03) = (
            state,
            self._l0_f,
        )
        rates = [v1 * l01, v2 * l02, v3 * l03, w2 - w1, w3 - w2]
        b = before
        rates_before = [b[6] * l01, b[7] * l02, b[8] * l03, b[10] - b[9], b[11] - b[10]]
        q = [e1 * l01, e2 * l02, e3 * l03, phi2 - phi1, phi3 - phi2]
        acc = self._qacc_meas
        acc_driven = [(r - r0) / self.dt for r, r0 in zip(rates, rates_before, strict=True)]
        acc[self.idx.driven_dof] = acc_driven
        acc[self.idx.root_dof[3]] = (w1 - b[9]) / self.dt
        self._views[2][:] = acc  # the kinematics of this state are _load's
        mujoco.mj_rne(self.model, self.data, 1, self._rne_meas)
        # On Python floats, in numpy's order of operations (the same values to the bit).
        rne = self._rne_meas.tolist()
        f_hat = self._f_hat
        alpha = self._alpha
        for i, (d, arm, mu, k, c, uu, qq, r, lim) in enumerate(
            zip(
                self._driven,
                self._armature_f,
                self._damping_f,
                self._kp_f,
                self._kv_f,
                u,
                q,
                rates,
                self._limit,
                strict=True,
            )
        ):
            model = rne[d] + arm * acc_driven[i] + mu * r
            servo = min(max(k * (uu - qq) - c * r, -lim), lim)
            f_hat[i] = f_hat[i] + alpha * (model - servo - f_hat[i])
        return list(f_hat)

    def _load(self, state: list[float]) -> None:
        """Put the measured state into the controller's model and compute its kinematics."""
        m, d = self.model, self.data
        qpos, qvel, _ = self._views
        (e1, e2, e3, phi1, phi2, phi3, v1, v2, v3, w1, w2, w3), (l01, l02, l03) = (
            state,
            self._l0_f,
        )
        y, s1, s2, s3, h2, h3 = self._q_adr  # yaw, slides, hinges (relative angles)
        qpos[y], qpos[s1], qpos[s2], qpos[s3] = phi1, e1 * l01, e2 * l02, e3 * l03
        qpos[h2], qpos[h3] = phi2 - phi1, phi3 - phi2
        y, s1, s2, s3, h2, h3 = self._v_adr
        qvel[y], qvel[s1], qvel[s2], qvel[s3] = w1, v1 * l01, v2 * l02, v3 * l03
        qvel[h2], qvel[h3] = w2 - w1, w3 - w2
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)

    def _feedforward(self, j: int) -> np.ndarray:
        """J q*'' + μ q*' − f_ext from the controller's model at the measured state (``_load``).

        The driven rows of M(q) q*'' + c(q, q'): one recursive Newton-Euler pass (``mj_rne``
        with the reference accelerations) plus the armature's share of M, and μ q*'.
        """
        self._views[2][:] = self._qacc_ref[j]
        mujoco.mj_rne(self.model, self.data, 1, self._rne)
        return self._rne[self.idx.driven_dof] + self._ff_const[j]
