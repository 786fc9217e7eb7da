"""Pure helpers of ``(model, data)``: kinematics (eq. 6-11) and per-support friction (eq. 2-3).

Used alike by the environment, the controllers' adapters, the recorder and the tests.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from controllers.gait.stages import PAPER_MODES, SupportMode, parse_modes
from controllers.paper.kinematics import chain_points, unit
from crawler_env.model import consts

__all__ = [
    "PAPER_MODES",
    "Indices",
    "SupportMode",
    "chain_history",
    "chain_points",
    "chain_state",
    "friction_use",
    "link_angle_rates",
    "link_angles",
    "link_length_rates",
    "link_lengths",
    "parse_modes",
    "set_support_modes",
    "support_modes",
    "support_normal_forces",
    "support_positions",
    "supports_in_contact",
    "unit",
]


@dataclass(frozen=True)
class Indices:
    """Addresses of the named elements of one compiled model, looked up once."""

    root_qpos: np.ndarray  # x, y, z, yaw
    root_dof: np.ndarray
    slide_qpos: np.ndarray
    slide_dof: np.ndarray
    hinge_qpos: np.ndarray
    hinge_dof: np.ndarray
    driven_qpos: np.ndarray  # l1, l2, l3, hinge_2, hinge_3
    driven_dof: np.ndarray
    chain_qpos: np.ndarray  # yaw, hinge_2, hinge_3, slide_1, slide_2, slide_3
    chain_dof: np.ndarray
    support_geoms: np.ndarray
    support_visual_geoms: np.ndarray
    support_sites: np.ndarray
    actuators: np.ndarray
    f_max: float
    f_min: float
    l0_m: np.ndarray
    support_of_geom: dict[int, int]  # support k (0-3) of each support geom's id

    @classmethod
    def of(cls, model: mujoco.MjModel) -> Indices:
        """Look up every element by name (cached on the model object)."""
        cached = _CACHE.get(id(model))
        if cached is not None and cached[0] is model:
            return cached[1]

        def joints(names: Sequence[str], field: str) -> np.ndarray:
            return np.array([getattr(model.joint(n), field)[0] for n in names], dtype=np.intp)

        def ids(obj: mujoco.mjtObj, names: Sequence[str]) -> np.ndarray:
            out = np.array([mujoco.mj_name2id(model, obj, n) for n in names], dtype=np.intp)
            if np.any(out < 0):
                missing = [n for n, i in zip(names, out, strict=True) if i < 0]
                raise ValueError(f"model has no element named {missing}")
            return out

        support_geoms = ids(mujoco.mjtObj.mjOBJ_GEOM, consts.SUPPORT_GEOMS)
        idx = cls(
            root_qpos=joints(consts.ROOT_JOINTS, "qposadr"),
            root_dof=joints(consts.ROOT_JOINTS, "dofadr"),
            slide_qpos=joints(consts.SLIDE_JOINTS, "qposadr"),
            slide_dof=joints(consts.SLIDE_JOINTS, "dofadr"),
            hinge_qpos=joints(consts.HINGE_JOINTS, "qposadr"),
            hinge_dof=joints(consts.HINGE_JOINTS, "dofadr"),
            driven_qpos=joints(consts.DRIVEN_JOINTS, "qposadr"),
            driven_dof=joints(consts.DRIVEN_JOINTS, "dofadr"),
            chain_qpos=joints(("root_yaw", *consts.HINGE_JOINTS, *consts.SLIDE_JOINTS), "qposadr"),
            chain_dof=joints(("root_yaw", *consts.HINGE_JOINTS, *consts.SLIDE_JOINTS), "dofadr"),
            support_geoms=support_geoms,
            support_of_geom={int(g): k for k, g in enumerate(support_geoms)},
            support_visual_geoms=ids(mujoco.mjtObj.mjOBJ_GEOM, consts.SUPPORT_VISUAL_GEOMS),
            support_sites=ids(mujoco.mjtObj.mjOBJ_SITE, consts.SUPPORT_SITES),
            actuators=ids(mujoco.mjtObj.mjOBJ_ACTUATOR, consts.ACTUATORS),
            f_max=float(model.numeric(consts.NUMERIC_F_MAX).data[0]),
            f_min=float(model.numeric(consts.NUMERIC_F_MIN).data[0]),
            l0_m=np.array(model.numeric(consts.NUMERIC_L0).data, dtype=float),
        )
        _CACHE[id(model)] = (model, idx)
        return idx


_CACHE: dict[int, tuple[mujoco.MjModel, Indices]] = {}


# --- kinematics --------------------------------------------------------------------------------


def tracking_camera_config(model: mujoco.MjModel) -> dict[str, Any]:
    """``consts.TRACKING_CAMERA`` as a camera configuration (Gymnasium's
    ``default_camera_config``, or the fields of an ``MjvCamera``) for ``model``."""
    return {
        "type": int(mujoco.mjtCamera.mjCAMERA_TRACKING),
        "trackbodyid": mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, consts.ROOT_BODY),
        **consts.TRACKING_CAMERA,
    }


def camera_from_config(config: dict[str, Any]) -> mujoco.MjvCamera:
    """An ``MjvCamera`` with the fields of ``config`` (as Gymnasium's renderer sets them)."""
    cam = mujoco.MjvCamera()
    for key, value in config.items():
        if isinstance(value, np.ndarray):
            getattr(cam, key)[:] = value
        else:
            setattr(cam, key, value)
    return cam


def gravity_m_s2(model: mujoco.MjModel) -> float:
    """The model's gravity g [m/s²] (``model.opt.gravity``, along −z)."""
    return -float(model.opt.gravity[2])


def weight_n(model: mujoco.MjModel) -> float:
    """The robot's weight m g [N]: every body's mass under the model's gravity."""
    return float(model.body_mass.sum()) * gravity_m_s2(model)


def cost_of_transport(
    energy_j: float, mass_kg: float, gravity: float, distance_m: float
) -> float | None:
    """The dimensionless cost of transport E / (m g d); None when nothing moved (d <= 0)."""
    return energy_j / (mass_kg * gravity * distance_m) if distance_m > 0 else None


def link_lengths(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """Link lengths l_i = l_i^0 + slide_i [m], shape (3,)."""
    idx = Indices.of(model)
    return idx.l0_m + data.qpos[idx.slide_qpos]


def link_angles(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """Absolute link angles φ_i from +x, counter-clockwise [rad], shape (3,)."""
    idx = Indices.of(model)
    yaw = data.qpos[idx.root_qpos[3]]
    return yaw + np.concatenate(([0.0], np.cumsum(data.qpos[idx.hinge_qpos])))


def chain_state(
    model: mujoco.MjModel, data: mujoco.MjData
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(l_i [m], φ_i [rad], dl_i/dt [m/s], dφ_i/dt [rad/s]) in one read of qpos and qvel.

    The same values as ``link_lengths``, ``link_angles`` and their rates.
    """
    idx = Indices.of(model)
    q = data.qpos[idx.chain_qpos]  # yaw, hinge_2, hinge_3, slide_1..3
    v = data.qvel[idx.chain_dof]
    return idx.l0_m + q[3:], _absolute_angles(q[:3]), v[3:], _absolute_angles(v[:3])


def chain_history(model: mujoco.MjModel, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(l_i [m], φ_i [rad]), shape (n, 3) each, of n recorded ``qpos`` rows (n, nq).

    ``chain_state``'s lengths and angles row by row, in one numpy pass: a recorder keeps
    ``qpos`` copies in its loop and converts them at the end.
    """
    idx = Indices.of(model)
    q = np.asarray(qpos, dtype=float)[:, idx.chain_qpos]
    return idx.l0_m + q[:, 3:], _absolute_angles(q[:, :3])


def _absolute_angles(rel: np.ndarray) -> np.ndarray:
    """(yaw, hinge_2, hinge_3) → (φ1, φ2, φ3) along the last axis (angles or their rates)."""
    out = np.empty(rel.shape)
    out[..., 0] = rel[..., 0]
    out[..., 1] = rel[..., 0] + rel[..., 1]
    out[..., 2] = rel[..., 0] + (rel[..., 1] + rel[..., 2])
    return out


def link_length_rates(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """dl_i/dt [m/s], shape (3,)."""
    return data.qvel[Indices.of(model).slide_dof].copy()


def link_angle_rates(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """dφ_i/dt [rad/s], shape (3,)."""
    idx = Indices.of(model)
    yaw_rate = data.qvel[idx.root_dof[3]]
    return yaw_rate + np.concatenate(([0.0], np.cumsum(data.qvel[idx.hinge_dof])))


def support_positions(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """Horizontal positions of O1..O4 [m], shape (4, 2) (from the kinematic tree)."""
    return data.site_xpos[Indices.of(model).support_sites, :2].copy()


def _support_contacts(
    model: mujoco.MjModel, data: mujoco.MjData
) -> Iterator[tuple[int, Any, np.ndarray]]:
    """(support k, contact, its force in the contact frame: normal, then tangential) for each
    contact of a support's pad."""
    lookup = Indices.of(model).support_of_geom
    geoms = data.contact.geom[: data.ncon]
    for i in range(data.ncon):
        g1, g2 = int(geoms[i, 0]), int(geoms[i, 1])
        k = lookup.get(g1, lookup.get(g2))
        if k is not None:
            wrench = np.zeros(6)
            mujoco.mj_contactForce(model, data, i, wrench)
            yield k, data.contact[i], wrench


def support_normal_forces(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """Normal force on each support from the floor [N], shape (4,) (0 when not in contact)."""
    out = np.zeros(4)
    for k, _, wrench in _support_contacts(model, data):
        out[k] += wrench[0]
    return out


def friction_use(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """(4,) |tangential force| / (μ · normal force) of each support's contact: 1 where the
    friction cone is saturated (the support slides or is about to), 0 without contact."""
    out = [0.0] * 4
    ncon = data.ncon
    if ncon == 0:
        return np.zeros(4)
    # The contact arrays read once, as Python lists (per-contact struct views cost more
    # than the arithmetic: this runs at every step of a logged crawl).
    lookup = Indices.of(model).support_of_geom
    contact = data.contact
    geoms = contact.geom[:ncon].tolist()
    mus = contact.friction[:ncon, 0].tolist()
    wrench = np.zeros(6)
    for i in range(ncon):
        g1, g2 = geoms[i]
        k = lookup.get(g1, lookup.get(g2))
        mu = mus[i]
        if k is None or mu <= 0:
            continue
        mujoco.mj_contactForce(model, data, i, wrench)
        normal, t1, t2 = wrench[:3].tolist()
        if normal > 1e-9:
            use = float(np.hypot(t1, t2) / (mu * normal))
            if use > out[k]:
                out[k] = use
    return np.array(out)


def supports_in_contact(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """(4,) True for each support whose pad touches anything (the floor, in our scenes)."""
    touching = set(data.contact.geom[: data.ncon].ravel().tolist())
    return np.array([g in touching for g in Indices.of(model).support_of_geom], dtype=bool)


# --- friction switching, eq. (2)-(3) -----------------------------------------------------------


def set_support_modes(model: mujoco.MjModel, modes: Sequence[SupportMode | str]) -> None:
    """Switch each support's friction to f_max ("fixed") or f_min ("free").

    The contact friction is taken from the support geoms (they have higher priority than the
    floor), and MuJoCo reads ``geom_friction`` at every collision pass, so the change takes
    effect on the next physics step. The visual pad is recoloured to show the mode.
    """
    idx = Indices.of(model)
    parsed = parse_modes(modes)
    fixed = np.array([m is SupportMode.FIXED for m in parsed])
    model.geom_friction[idx.support_geoms, 0] = np.where(fixed, idx.f_max, idx.f_min)
    model.geom_rgba[idx.support_visual_geoms] = np.where(
        fixed[:, None], consts.RGBA_FIXED, consts.RGBA_FREE
    )


def support_modes(model: mujoco.MjModel) -> tuple[SupportMode, ...]:
    """The current mode of each support, read back from the model's friction."""
    idx = Indices.of(model)
    mu = model.geom_friction[idx.support_geoms, 0]
    return tuple(
        SupportMode.FIXED if np.isclose(m, idx.f_max) and m > idx.f_min else SupportMode.FREE
        for m in mu
    )
