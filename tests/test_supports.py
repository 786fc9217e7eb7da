"""Switchable-friction supports, eq. (2)-(3): a fixed support holds, a free one slides."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from crawler_env import RobotParams, build_model, consts, physics
from crawler_env.physics import SupportMode

FIXED_ONLY_O1 = ("fixed", "free", "free", "free")


def _settled(params: RobotParams, modes) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = build_model(params)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    physics.set_support_modes(model, modes)
    data.ctrl[:] = 0.0
    mujoco.mj_step(model, data, nstep=250)  # 0.5 s to settle on the pads
    return model, data


def _push_o1(model, data, force_n: float, seconds: float, watch: int = 0) -> float:
    """Push O1 horizontally (along the chain) for ``seconds``; return how far support
    ``watch`` moved [m]. (O1 itself also moves when link 1's servo yields under the load, so
    whole-robot sliding is read at O4.)"""
    start = physics.support_positions(model, data)[watch]
    for _ in range(round(seconds / model.opt.timestep)):
        _apply_at_o1(model, data, force_n)
        mujoco.mj_step(model, data)
    return float(np.linalg.norm(physics.support_positions(model, data)[watch] - start))


def _apply_at_o1(model, data, force_n: float) -> None:
    site = physics.Indices.of(model).support_sites[0]
    data.qfrc_applied[:] = 0.0
    mujoco.mj_applyFT(model, data, np.array([force_n, 0.0, 0.0]), np.zeros(3),
                      data.site_xpos[site], int(model.site_bodyid[site]), data.qfrc_applied)


def test_contact_uses_the_configured_coefficient():
    model, data = _settled(RobotParams(f_max=0.7, f_min=0.05), ("fixed", "free", "fixed", "free"))
    mujoco.mj_forward(model, data)
    floor = model.geom(consts.FLOOR_GEOM).id
    by_geom = {}
    for i in range(data.ncon):
        c = data.contact[i]
        by_geom[int(c.geom2) if c.geom1 == floor else int(c.geom1)] = c.friction[0]
    got = [by_geom[model.geom(n).id] for n in consts.SUPPORT_GEOMS]
    np.testing.assert_allclose(got, [0.7, 0.05, 0.7, 0.05])
    assert physics.support_modes(model) == (SupportMode.FIXED, SupportMode.FREE,
                                            SupportMode.FIXED, SupportMode.FREE)


def test_normal_loads_are_shared_equally():
    params = RobotParams()
    model, data = _settled(params, ("fixed",) * 4)
    mujoco.mj_forward(model, data)
    n = physics.support_normal_forces(model, data)
    weight = mujoco.mj_getTotalmass(model) * 9.81
    np.testing.assert_allclose(n.sum(), weight, rtol=1e-3)
    np.testing.assert_allclose(n, weight / 4, rtol=0.01)


@pytest.mark.parametrize("f_max", [0.3, 0.6, 1.0])
def test_fixed_support_holds_half_its_static_friction_for_2s(f_max):
    # Free supports at f_min = 0 so that O1 alone resists the load.
    params = RobotParams(f_max=f_max, f_min=0.0)
    model, data = _settled(params, FIXED_ONLY_O1)
    mujoco.mj_forward(model, data)
    normal = physics.support_normal_forces(model, data)[0]
    creep = _push_o1(model, data, 0.5 * f_max * normal, seconds=2.0)
    assert creep < 1e-3 * params.l0_m[0]  # < 0.1 % of l^0


def test_free_support_slides_above_f_min_load():
    params = RobotParams(f_min=0.1)
    model, data = _settled(params, ("free",) * 4)
    mujoco.mj_forward(model, data)
    total_normal = physics.support_normal_forces(model, data).sum()
    moved = _push_o1(model, data, 1.5 * params.f_min * total_normal, seconds=0.5, watch=3)
    # a = (F − f_min N) / m = 0.5 f_min g: x = a t² / 2 = 61 mm in 0.5 s.
    assert moved == pytest.approx(0.5 * 0.5 * params.f_min * 9.81 * 0.5**2, rel=0.1)
    model, data = _settled(params, ("free",) * 4)
    held = _push_o1(model, data, 0.5 * params.f_min * total_normal, seconds=0.5, watch=3)
    assert held < 1e-5


def test_switching_takes_effect_on_the_next_step():
    params = RobotParams(f_min=0.0)
    model, data = _settled(params, ("fixed",) * 4)
    mass = mujoco.mj_getTotalmass(model)
    force = 0.1 * params.f_max * mass * 9.81  # below O1's own share, 0.25 f_max W
    free_dv = force / mass * model.opt.timestep  # one step of unresisted acceleration

    def com_speed_after_one_step() -> float:
        _apply_at_o1(model, data, force)
        mujoco.mj_step(model, data)
        mujoco.mj_forward(model, data)
        mujoco.mj_subtreeVel(model, data)
        return float(np.linalg.norm(data.subtree_linvel[0, :2]))

    assert com_speed_after_one_step() < 0.05 * free_dv  # fixed: friction holds
    physics.set_support_modes(model, ("free",) * 4)
    assert com_speed_after_one_step() == pytest.approx(free_dv, rel=0.05)  # next step: free
    mujoco.mj_forward(model, data)
    # MuJoCo floors friction at mjMINMU = 1e-5
    assert all(data.contact[i].friction[0] <= 1e-5 for i in range(data.ncon))


def test_bad_modes_raise():
    model = build_model()
    with pytest.raises(ValueError, match="4 values"):
        physics.set_support_modes(model, ("fixed", "free"))
    with pytest.raises(ValueError, match="'fixed' or 'free'"):
        physics.set_support_modes(model, ("fixed", "free", "stuck", "free"))
