"""Switchable-friction supports, eq. (2)-(3): a fixed support holds, a free one slides."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from crawler_env import RobotParams, build_model, consts, physics
from crawler_env.holding import apply_at_o1, free_slide_m, hold_creep_m, push_o1, settled
from crawler_env.physics import SupportMode


def test_contact_uses_the_configured_coefficient():
    model, data = settled(RobotParams(f_max=0.7, f_min=0.05), ("fixed", "free", "fixed", "free"))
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
    model, data = settled(params, ("fixed",) * 4)
    n = physics.support_normal_forces(model, data)
    weight = mujoco.mj_getTotalmass(model) * 9.81
    np.testing.assert_allclose(n.sum(), weight, rtol=1e-3)
    np.testing.assert_allclose(n, weight / 4, rtol=0.01)


@pytest.mark.parametrize("f_max", [0.3, 0.6, 1.0])
def test_fixed_support_holds_half_its_static_friction_for_2s(f_max):
    # O1 alone is fixed and the free supports are at f_min = 0, so O1 alone resists the load.
    params = RobotParams(f_max=f_max)
    assert hold_creep_m(params, share=0.5, seconds=2.0) < 1e-3 * params.l0_m[0]  # < 0.1 % l^0


def test_free_support_slides_above_f_min_load():
    params = RobotParams(f_min=0.1)
    moved, newton = free_slide_m(params, load=1.5, seconds=0.5)
    # a = (F − f_min N) / m = 0.5 f_min g: x = a t² / 2 = 61 mm in 0.5 s.
    assert newton == pytest.approx(0.5 * 0.5 * params.f_min * 9.81 * 0.5**2)
    assert moved == pytest.approx(newton, rel=0.1)
    model, data = settled(params, ("free",) * 4)
    total_normal = physics.support_normal_forces(model, data).sum()
    held = push_o1(model, data, 0.5 * params.f_min * total_normal, seconds=0.5, watch=3)
    assert held < 1e-5


def test_switching_takes_effect_on_the_next_step():
    params = RobotParams(f_min=0.0)
    model, data = settled(params, ("fixed",) * 4)
    mass = mujoco.mj_getTotalmass(model)
    force = 0.1 * params.f_max * mass * 9.81  # below O1's own share, 0.25 f_max W
    free_dv = force / mass * model.opt.timestep  # one step of unresisted acceleration

    def com_speed_after_one_step() -> float:
        apply_at_o1(model, data, force)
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


def test_every_solver_setting_holds_slides_and_runs_the_demo_alike():
    """scripts/solver_choice.py: the solver changes the speed, not the physics we rely on."""
    root = Path(__file__).resolve().parents[1]
    proc = subprocess.run([sys.executable, str(root / "scripts" / "solver_choice.py"),
                           "--rounds", "1", "--json"], capture_output=True, text=True,
                          timeout=300, check=True)
    rows = json.loads(proc.stdout)
    shipped = rows["PGS (shipped)"]
    l0 = RobotParams().l0_m[0]
    for label, r in rows.items():
        assert abs(r["free_slide_rel_error"]) < 0.05, label  # Newton's law, within 5 %
        assert r["demo_success"] == 1.0, label
        assert r["time_ratio_to_shipped"] > 0, label
        if label != "PGS, no no-slip pass":
            assert r["hold_creep_m"] < 1e-6 * l0, label  # the no-slip pass holds: < 0.2 µm
            assert r["demo_final_phi_error_deg"] == pytest.approx(
                shipped["demo_final_phi_error_deg"], abs=0.01), label
            assert r["demo_slip_fixed_rel"] == pytest.approx(
                shipped["demo_slip_fixed_rel"], rel=0.01), label
    # without the no-slip pass MuJoCo's soft friction creeps (models/README.md)
    assert rows["PGS, no no-slip pass"]["hold_creep_m"] > 1e4 * max(shipped["hold_creep_m"], 1e-12)
