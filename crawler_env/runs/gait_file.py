"""Gait files: an optimised (or hand-written) gait with the robot it was found for.

A gait file is JSON::

    {"format": "crawler-gait", "version": 1, "name": "...",
     "robot": {every RobotParams field},
     "gait": {"kind": "periodic" | "step", ...},   # controllers.gait.templates
     "found": {...}}                                # how it was found and measured (optional)

``crawler crawl --gait-file FILE`` runs it; ``crawler optimize-gait`` writes it. Reading
refuses, in one line naming the field and the allowed range: a missing or unknown field, a
negative or non-finite time, a length beyond the drives' strokes (a share outside [0, 1]),
and a file made for other ``RobotParams`` than the run's.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from controllers.gait.catalogue import STAGE_TIME_S, GaitSettings
from controllers.gait.stages import Gait
from controllers.gait.templates import gait_from_description
from crawler_env.common.io import atomic_open
from crawler_env.model.params import RobotParams, params_from_dict, params_to_dict
from crawler_env.runs.crawl import CrawlResult, gait_settings, run_gait
from crawler_env.runs.rollout import StepHook

FORMAT = "crawler-gait"
VERSION = 1
FIELDS = {"format", "version", "name", "robot", "gait", "found"}


@dataclass(frozen=True)
class GaitFile:
    """A gait file's content."""

    name: str
    robot: RobotParams
    gait: dict[str, Any]
    found: dict[str, Any] = field(default_factory=dict)

    def make(self, settings: GaitSettings, cycles: int) -> Gait:
        """The gait, for ``cycles`` cycles with ``settings`` (the run's robot's)."""
        return gait_from_description(self.gait, settings, cycles, name=self.name)

    def check_robot(self, params: RobotParams) -> None:
        """Refuse a run on a robot other than the file's, naming the first field that
        differs."""
        mine, theirs = params_to_dict(self.robot), params_to_dict(params)
        for key, value in mine.items():
            if theirs[key] != value:
                raise ValueError(
                    f"the gait file was made for {key} = {value!r}, the run's robot has "
                    f"{theirs[key]!r} (optimise the gait for this robot: crawler "
                    "optimize-gait --robot FILE)"
                )

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "version": VERSION,
            "name": self.name,
            "robot": params_to_dict(self.robot),
            "gait": self.gait,
            "found": self.found,
        }


def gait_file_from_dict(d: Any, where: str = "gait file") -> GaitFile:
    """Validate a gait file's object (every check but the run's robot)."""
    if not isinstance(d, dict):
        raise ValueError(f"{where}: must be a JSON object")
    unknown = sorted(set(d) - FIELDS)
    if unknown:
        raise ValueError(f"{where}: unknown field {unknown[0]!r}; allowed: {sorted(FIELDS)}")
    for key in ("format", "version", "name", "robot", "gait"):
        if key not in d:
            raise ValueError(f"{where}: missing field {key!r}")
    if d["format"] != FORMAT:
        raise ValueError(f"{where}: format must be {FORMAT!r}, got {d['format']!r}")
    if d["version"] != VERSION:
        raise ValueError(f"{where}: version {d['version']!r} is not supported (this is {VERSION})")
    if not isinstance(d["name"], str) or not d["name"]:
        raise ValueError(f"{where}: name must be a non-empty string")
    robot = params_from_dict(d["robot"], where=f"{where}: robot")
    out = GaitFile(name=d["name"], robot=robot, gait=d["gait"], found=d.get("found") or {})
    try:  # every phase and time checked now, before any run
        out.make(gait_settings(robot, 1.3, 0.0), cycles=1)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    return out


def read_gait_file(path: str | os.PathLike[str]) -> GaitFile:
    """Read and validate a gait file (``gait_file_from_dict``)."""
    p = Path(path)
    try:
        d = json.loads(p.read_text())
    except OSError as exc:
        raise ValueError(f"gait file {p}: cannot read it ({exc.strerror})") from None
    except ValueError as exc:
        raise ValueError(f"gait file {p}: not valid JSON ({exc})") from None
    return gait_file_from_dict(d, where=f"gait file {p}")


def write_gait_file(gait_file: GaitFile, path: str | os.PathLike[str]) -> Path:
    """Write ``gait_file`` atomically (a reader never sees half a file)."""
    with atomic_open(path) as fh:
        json.dump(gait_file.to_dict(), fh, indent=2)
        fh.write("\n")
    return Path(path)


def run_gait_file(
    gait_file: GaitFile,
    *,
    cycles: int = 3,
    robot: RobotParams | None = None,
    record: str | os.PathLike[str] | None = None,
    on_step: StepHook | None = None,
    env_kwargs: dict | None = None,
) -> CrawlResult:
    """Run a gait file's gait for ``cycles`` cycles on ``robot`` (the file's when None;
    another robot is refused: ``GaitFile.check_robot``). ``env_kwargs``: more arguments of
    the env (a ``perturbation`` of the plant, for instance)."""
    params = gait_file.robot if robot is None else robot
    gait_file.check_robot(params)
    settings = gait_settings(params, STAGE_TIME_S, 0.0)
    probe = gait_file.make(settings, cycles)
    cycle_s = probe.nominal_cycle_s()
    if cycle_s is None:
        raise ValueError(f"the gait file's {gait_file.name} gait has no fixed cycle")
    # room for the slowest cycles and a set-up stage; the run ends when the gait is done
    max_time_s = 1.5 * cycles * cycle_s + 2 * STAGE_TIME_S + 1.0
    return run_gait(
        gait_file.name,
        cycles=cycles,
        gait_factory=lambda s, goal: gait_file.make(s, cycles),
        seeks_goal=False,
        max_time_s=max_time_s,
        env_kwargs={"robot_params": params, **(env_kwargs or {})},
        record=record,
        on_step=on_step,
    )
