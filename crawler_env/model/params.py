"""Physical parameters of the robot, validated on construction.

The paper is dimensionless (l_i^0 = 1). This project picks a bench-top scale: 0.2 m links of
0.3 kg, 50 g supports, rubber pads (f_max = 0.6) and PTFE pads (f_min = 0.1), drives sized like
small hobby servos and lead-screw actuators. models/README.md says where each number comes from.
"""

from __future__ import annotations

import dataclasses
import json
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

from controllers.paper.experiment import MAX_SHORTENING_REL, MIN_LENGTH_FRACTION, paper_limits
from controllers.validation import check_choice, check_int, check_scalar, check_vector

__all__ = ["MIN_LENGTH_FRACTION", "SOLVERS", "SWITCHING_PRESETS", "RobotParams"]

SOLVERS = ("PGS", "CG", "Newton")  # MuJoCo's constraint solvers (mjtSolver), by name
GRAVITY_M_S2 = 9.81
"""g of the compiled model (MuJoCo's default, which the MJCF keeps): for what is computed from
the parameters before a model exists; with a model, ``physics.gravity_m_s2(model)``."""
MAX_SWITCH_S = 10.0
"""Longest engagement or release time of a support's pads [s]."""
SWITCHING_PRESETS: dict[str, dict[str, object]] = {
    # eq. (2) as the paper states it: a switch acts on the next physics step.
    "instant": {
        "switch_engage_s": (0.0,) * 4,
        "switch_release_s": (0.0,) * 4,
        "switch_ramp_share": 1.0,
        "switch_residual_friction": None,
    },
    # Electroadhesive pads: Rauf & Follmer (2025, Extreme Mechanics Letters 79, 102382;
    # arXiv:2412.16803) report 15 µs engagement and 0.875 ms release for their fastest clutches,
    # 10x and 17.1x faster than the best of the prior literature: 0.15 ms and 15 ms, the
    # figures taken here. The residual charge decays, so the release is a ramp.
    "electroadhesive": {
        "switch_engage_s": (0.00015,) * 4,
        "switch_release_s": (0.015,) * 4,
        "switch_ramp_share": 1.0,
        "switch_residual_friction": None,
    },
    # A solenoid-lifted pad: a pull-in time (response delay, then the plunger's stroke) and a
    # drop-out time (delay, then the return), as solenoid datasheets give them; 30 ms each,
    # half of it the delay, stands for the "tens of milliseconds" of small DC solenoids (a
    # representative figure, not one datasheet's).
    "solenoid": {
        "switch_engage_s": (0.03,) * 4,
        "switch_release_s": (0.03,) * 4,
        "switch_ramp_share": 0.5,
        "switch_residual_friction": None,
    },
}
"""Switching models of actuator classes (``RobotParams.with_switching``); models/README.md
gives their sources."""


@dataclass(frozen=True)
class RobotParams:
    """Robot geometry, inertia, friction, drives and simulation options (SI units).

    Attributes:
        l0_m: Initial (nominal) link lengths l_i^0.
        dl_max_m: Elongation limits Δl_i,max; l_i,max = l_i^0 + Δl_i,max (eq. 18).
        dl_min_m: Shortening limits Δl_i,min; l_i,min = l_i^0 − Δl_i,min (eq. 18), < l_i^0.
        link_mass_kg: Mass of each link; 2/3 in element 4 (outer tube with the drive),
            1/3 in element 5 (inner rod).
        support_mass_kg: Mass of each support O1..O4 (pads and the pad drive).
        f_max: Friction coefficient of pad 9 (support fixed), eq. (2).
        f_min: Friction coefficient of pad 10 (support free), eq. (2).
        slide_kp_n_per_m, slide_kv_ns_per_m: PD gains k_p, k_d of the linear drives (eq. 41).
        slide_force_limit_n: Force limit of each linear drive.
        slide_armature_kg, slide_damping_ns_per_m: Reflected rotor inertia and viscous
            friction μ of the linear drives (eq. 40).
        hinge_kp_nm_per_rad, hinge_kv_nms_per_rad: PD gains of the rotary drives at O2, O3.
        hinge_torque_limit_nm: Torque limit of each rotary drive.
        hinge_armature_kgm2, hinge_damping_nms_per_rad: J and μ of the rotary drives.
        hinge_range_rad: Symmetric range of the relative angle at O2 and O3.
        pad_stiffness_n_per_m, pad_damping_ns_per_m: Compliance of the pad drive that presses a
            pad onto the floor; equal pads share the weight equally.
        support_radius_m: Radius of the (spherical) support pads.
        timestep_s: Physics time step, in [1e-5, 0.01] s (at 1e-5 s a simulated second is
            100,000 steps, 0.7-2.4 s of wall time; the env bounds an episode's steps too).
        impratio: Ratio of frictional to normal constraint impedance (elliptic cone).
        noslip_iterations: Iterations of MuJoCo's no-slip post-solver (0 = off), in [0, 100].
        solver: MuJoCo's constraint solver, one of ``SOLVERS`` ("PGS" by default;
            ``scripts/solver_choice.py`` measures the three).
        warmstart: Start the solver from the previous step's accelerations.
        switch_engage_s: (4,) time [s] a support takes from its free pad to its fixed pad
            (f_min to f_max) once commanded, in [0, 10]; a number stands for all four.
        switch_release_s: (4,) time [s] from the fixed pad back to the free one, in [0, 10].
        switch_ramp_share: The share of each switch time over which the friction ramps
            linearly; the rest comes first, as a dead time (a solenoid's response delay):
            1 is a pure ramp, 0 a pure delay, in [0, 1].
        switch_residual_friction: The friction a released support keeps (residual
            adhesion), in [f_min, f_max]; None: f_min.

    The switching model is the paper's instant switch of eq. (2) by default (every time 0):
    the friction then changes on the next physics step. With a time above 0 the friction of
    a switching support is f_min + w (f_max − f_min), the engagement w moving from where it is
    to 1 (engage) or to the residual's w (release) after the dead time, linearly, written on
    the model at every physics step (``crawler_env.model.switching``). ``SWITCHING_PRESETS``
    holds actuator classes (``with_switching``).

    These are the robot the controllers model. An env's ``perturbation`` or ``randomize``
    (``crawler_env.model.mismatch``) makes the simulated plant differ from them (masses, friction,
    drives, sensors, delay, external force) while ``env.unwrapped.params`` stays these;
    ``Perturbation.between(model, plant)`` turns a second ``RobotParams``, say the measured
    robot, into such a perturbation.
    """

    l0_m: tuple[float, float, float] = (0.2, 0.2, 0.2)
    dl_max_m: tuple[float, float, float] = (0.05, 0.05, 0.05)
    dl_min_m: tuple[float, float, float] = (0.05, 0.05, 0.05)
    link_mass_kg: tuple[float, float, float] = (0.3, 0.3, 0.3)
    support_mass_kg: tuple[float, float, float, float] = (0.05, 0.05, 0.05, 0.05)
    f_max: float = 0.6
    f_min: float = 0.1
    slide_kp_n_per_m: float = 400.0
    slide_kv_ns_per_m: float = 30.0
    slide_force_limit_n: float = 20.0
    slide_armature_kg: float = 0.02
    slide_damping_ns_per_m: float = 1.0
    hinge_kp_nm_per_rad: float = 10.0
    hinge_kv_nms_per_rad: float = 0.8
    hinge_torque_limit_nm: float = 2.0
    hinge_armature_kgm2: float = 2e-4
    hinge_damping_nms_per_rad: float = 0.005
    hinge_range_rad: float = 3.05
    pad_stiffness_n_per_m: float = 3000.0
    pad_damping_ns_per_m: float = 40.0
    support_radius_m: float = 0.01
    timestep_s: float = 0.002
    impratio: float = 10.0
    noslip_iterations: int = 1
    solver: str = "PGS"
    warmstart: bool = False
    switch_engage_s: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    switch_release_s: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    switch_ramp_share: float = 1.0
    switch_residual_friction: float | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        l0 = check_vector("l0_m", self.l0_m, 3, 0.0, None, lo_open=True)
        set_(self, "l0_m", l0)
        set_(self, "dl_max_m", check_vector("dl_max_m", self.dl_max_m, 3, 0.0, None))
        dl_min = check_vector("dl_min_m", self.dl_min_m, 3, 0.0, None)
        for i, (d, l) in enumerate(zip(dl_min, l0, strict=True)):
            check_scalar(f"dl_min_m[{i}]", d, 0.0, l, hi_open=True)
        set_(self, "dl_min_m", dl_min)
        set_(
            self,
            "link_mass_kg",
            check_vector("link_mass_kg", self.link_mass_kg, 3, 0.0, None, lo_open=True),
        )
        set_(
            self,
            "support_mass_kg",
            check_vector("support_mass_kg", self.support_mass_kg, 4, 0.0, None, lo_open=True),
        )
        f_max = check_scalar("f_max", self.f_max, 0.0, 10.0, lo_open=True)
        check_scalar("f_min", self.f_min, 0.0, f_max)
        positive = (
            "slide_kp_n_per_m",
            "slide_kv_ns_per_m",
            "slide_force_limit_n",
            "hinge_kp_nm_per_rad",
            "hinge_kv_nms_per_rad",
            "hinge_torque_limit_nm",
            "pad_stiffness_n_per_m",
            "pad_damping_ns_per_m",
            "support_radius_m",
            "impratio",
        )
        for name in positive:
            check_scalar(name, getattr(self, name), 0.0, None, lo_open=True)
        for name in (
            "slide_armature_kg",
            "slide_damping_ns_per_m",
            "hinge_armature_kgm2",
            "hinge_damping_nms_per_rad",
        ):
            check_scalar(name, getattr(self, name), 0.0, None)
        check_scalar("hinge_range_rad", self.hinge_range_rad, 0.0, 3.14159, lo_open=True)
        check_scalar("timestep_s", self.timestep_s, 1e-5, 0.01)
        check_int("noslip_iterations", self.noslip_iterations, 0, 100)
        check_choice("solver", self.solver, SOLVERS)
        if not isinstance(self.warmstart, bool):
            raise ValueError(f"warmstart must be True or False, got {self.warmstart!r}")
        for name in ("switch_engage_s", "switch_release_s"):
            value = getattr(self, name)
            if isinstance(value, int | float) and not isinstance(value, bool):
                value = (value,) * 4
            set_(self, name, check_vector(name, value, 4, 0.0, MAX_SWITCH_S))
        set_(
            self,
            "switch_ramp_share",
            check_scalar("switch_ramp_share", self.switch_ramp_share, 0.0, 1.0),
        )
        if self.switch_residual_friction is not None:
            set_(
                self,
                "switch_residual_friction",
                check_scalar(
                    "switch_residual_friction",
                    self.switch_residual_friction,
                    self.f_min,
                    f_max,
                    note="between f_min and f_max",
                ),
            )

    @property
    def body_length_m(self) -> float:
        """BL = Σ l_i^0, the unit of the locomotion tasks' distances and speeds."""
        return float(sum(self.l0_m))

    @property
    def weight_n(self) -> float:
        """m g [N] of the links and supports (the parameters' masses, ``GRAVITY_M_S2``)."""
        return (sum(self.link_mass_kg) + sum(self.support_mass_kg)) * GRAVITY_M_S2

    @property
    def l_max_m(self) -> tuple[float, float, float]:
        """l_i,max = l_i^0 + Δl_i,max, eq. (18)."""
        return cast(
            tuple[float, float, float],
            tuple(l + d for l, d in zip(self.l0_m, self.dl_max_m, strict=True)),
        )

    @property
    def l_min_m(self) -> tuple[float, float, float]:
        """l_i,min = l_i^0 − Δl_i,min, eq. (18)."""
        return cast(
            tuple[float, float, float],
            tuple(l - d for l, d in zip(self.l0_m, self.dl_min_m, strict=True)),
        )

    @property
    def instant_switching(self) -> bool:
        """True for the paper's instant switch (eq. 2): no switch time, no residual friction."""
        return (
            not any(self.switch_engage_s)
            and not any(self.switch_release_s)
            and self.switch_residual_friction in (None, self.f_min)
        )

    @property
    def switch_residual_engagement(self) -> float:
        """The engagement w of a released support, (f_res − f_min) / (f_max − f_min): 0 without
        residual friction."""
        res = self.switch_residual_friction
        span = self.f_max - self.f_min
        return 0.0 if res is None or span <= 0 else (res - self.f_min) / span

    def with_switching(self, preset: str) -> RobotParams:
        """A copy with the switching model of ``SWITCHING_PRESETS[preset]``."""
        if preset not in SWITCHING_PRESETS:
            raise ValueError(
                f"switching preset must be one of {list(SWITCHING_PRESETS)}, got {preset!r}"
            )
        return self.replace(**SWITCHING_PRESETS[preset])

    def replace(self, **changes) -> RobotParams:
        """Return a copy with ``changes`` applied (and validated)."""
        return dataclasses.replace(self, **changes)

    def with_paper_limits(self, dl1m: float, p: float) -> RobotParams:
        """Set the limits of the paper's experiment (section 8), scaled by l^0.

        Symmetric limits Δl_i,max = Δl_i,min = Δl_im with Δl_1m = Δl_3m = ``dl1m`` · l^0 and
        Δl_2m = Δl_1m / p (eq. 47, ``controllers.paper.experiment``). A shortening limit that
        would leave a link shorter than ``MIN_LENGTH_FRACTION`` · l^0 is capped there (the
        paper's sweep allows Δl_2m > l^0).
        """
        dl1m = check_scalar("dl1m", dl1m, 0.0, 1e3)
        p = check_scalar("p", p, 0.0, 1e6, lo_open=True)
        dl = tuple(l * float(f) for l, f in zip(self.l0_m, paper_limits(dl1m, p), strict=True))
        dl_min = tuple(min(d, MAX_SHORTENING_REL * l) for d, l in zip(dl, self.l0_m, strict=True))
        return self.replace(dl_max_m=dl, dl_min_m=dl_min)


DEFAULT_BODY_LENGTH_M: float = round(RobotParams().body_length_m, 9)
"""BL of the default robot (``models/crawler.xml``), 0.6 m: the nominal value, rounded off the
float sum's last bit so that goals drawn in BL keep the values they were published with."""


def params_to_dict(params: RobotParams) -> dict:
    """Every field of ``params`` as JSON values (tuples as lists)."""
    return {
        f.name: list(v) if isinstance(v := getattr(params, f.name), tuple) else v
        for f in dataclasses.fields(params)
    }


def params_from_dict(values: object, where: str = "robot") -> RobotParams:
    """``RobotParams`` from ``values`` (the defaults where a field is absent); an unknown
    field or a bad value is refused in one line naming it."""
    if not isinstance(values, dict):
        raise ValueError(f"{where} must be an object of RobotParams fields")
    names = {f.name for f in dataclasses.fields(RobotParams)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise ValueError(f"{where}: unknown field {unknown[0]!r}; RobotParams has {sorted(names)}")
    kwargs: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
    try:
        return RobotParams(**kwargs)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: {exc}") from None


def load_robot_file(path: str | os.PathLike[str]) -> RobotParams:
    """The robot of a JSON or TOML file of ``RobotParams`` fields (``--robot FILE``): the
    defaults where a field is absent, e.g. ``f_max = 0.4`` or
    ``link_mass_kg = [0.6, 0.6, 0.6]``."""
    p = Path(path)
    try:
        text = p.read_bytes()
    except OSError as exc:
        raise ValueError(f"--robot {p}: cannot read it ({exc.strerror})") from None
    try:
        if p.suffix.lower() == ".toml":
            values = tomllib.loads(text.decode())
        else:
            values = json.loads(text)
    except (ValueError, UnicodeDecodeError) as exc:
        raise ValueError(
            f"--robot {p}: not valid {p.suffix.lstrip('.') or 'JSON'} ({exc})"
        ) from None
    return params_from_dict(values, where=f"--robot {p}")
