"""The lumped chain of ``controllers.gait.bound`` read from the MuJoCo model.

Each body's mass goes to the support it translates with when the links telescope: a pad to
its support, a link's outer tube (element 4, the link's body) to the support at its start,
its inner element 5 to the support at its end. The normal forces are the model's at rest,
the straight chain on its pads with every support fixed: with the chain stiff across its
supports they are not each support's own weight.
"""

from __future__ import annotations

import functools

import mujoco

from controllers.gait.bound import LumpedChain
from crawler_env.model import consts, physics
from crawler_env.model.holding import settled
from crawler_env.model.params import RobotParams


@functools.lru_cache(maxsize=16)
def lumped_chain(params: RobotParams) -> LumpedChain:
    """The robot ``params`` lumped onto its supports (masses and normal forces at rest)."""
    model, data = settled(params, ("fixed",) * 4, seconds=1.0)
    mass = [0.0] * 4
    for k, name in enumerate(consts.PAD_BODIES):
        mass[k] += float(model.body_mass[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)])
    for i in range(3):
        base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, consts.LINK_BODIES[i])
        tip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, consts.ELEMENT_5_BODIES[i])
        mass[i] += float(model.body_mass[base])
        mass[i + 1] += float(model.body_mass[tip])
    load = physics.support_normal_forces(model, data)
    return LumpedChain(
        mass_kg=(mass[0], mass[1], mass[2], mass[3]),
        load_n=(float(load[0]), float(load[1]), float(load[2]), float(load[3])),
        f_max=params.f_max,
        f_min=params.f_min,
        l_min_m=params.l_min_m,
        l_max_m=params.l_max_m,
    )
