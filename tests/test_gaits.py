"""The gait block in closed-loop physics: crawling, turning, shifting, going to a goal pose.

Each run is a ``CrawlerLocomotion`` episode driven by the gait controller; the measures are
those of ``crawler crawl`` (``crawler_env.runs.crawl``).
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

from controllers.gait.catalogue import GAITS, TURN_PER_CYCLE_RAD, Inchworm
from controllers.gait.stages import PAPER_MODES, ChainState, Stage, SupportMode, limits_from
from controllers.paper.corrector import evaluate
from crawler_env import LOCOMOTION_ENV_ID, make
from crawler_env.control.gait_controller import GaitController
from crawler_env.envs.reconfigure import ReconfigurationTask
from crawler_env.model.params import RobotParams
from crawler_env.runs.crawl import (
    GOTO_TOL_BL,
    GOTO_TOL_DEG,
    gait_settings,
    goto_item,
    random_goals,
    run_gait,
)

SLIP_BOUND_REL = 0.005  # every fixed support within 0.5 % of l^0 in every stage
BL_M = float(sum(RobotParams().l0_m))


def _check_slip(summary: dict) -> None:
    assert summary["max_slip_fixed_rel"] <= SLIP_BOUND_REL
    for stage in summary["stages"]:
        assert stage["max_slip_fixed_rel"] <= SLIP_BOUND_REL, stage
        assert not stage["impossible"], stage


@pytest.mark.slow
@pytest.mark.parametrize("gait, sign", [("inchworm", 1.0), ("inchworm-back", -1.0)])
def test_slow_crawl_moves_the_predicted_distance_in_the_commanded_direction(gait, sign):
    result = run_gait(gait, cycles=3, stage_time_s=3.0, settle_s=0.3)
    s = result.summary()
    dx, dy = result.pose[-1, :2] - result.pose[0, :2]
    assert sign * dx > 0.3 * BL_M * 3  # along the heading, in the commanded direction
    assert abs(dy) < 0.002 * BL_M and abs(s["heading_change_deg_per_cycle"]) < 0.1
    # physics within 2 % of the quasi-static prediction at the slow setting
    assert s["body_lengths_per_cycle"] == pytest.approx(
        s["predicted_body_lengths_per_cycle"], rel=0.02
    )
    _check_slip(s)
    assert len(s["stages"]) == 6
    assert [st["fixed"] for st in s["stages"][:2]] == (
        [[True, False, False, False], [False, False, False, True]]
        if sign > 0
        else [[False, False, False, True], [True, False, False, False]]
    )


def test_default_crawl_meets_the_speed_and_stride_targets():
    s = run_gait("inchworm", cycles=4, stage_time_s=1.3, settle_s=0.2).summary()
    assert s["body_lengths_per_cycle"] >= 1 / 3
    assert s["speed_body_lengths_per_s"] >= 0.15
    _check_slip(s)
    assert s["energy_j"] > 0 and 0 < s["cost_of_transport"] < 1


def test_predicted_displacement_is_the_strokes_sum():
    settings = gait_settings(RobotParams(), 1.3, 0.2)
    worm = Inchworm(settings, cycles=2)
    reach, pull = worm.lengths()
    assert worm.predicted_cycle_m() == pytest.approx(float(np.sum(reach - pull)))
    # from the pulled lengths every cycle moves both ends by the whole stroke
    assert worm.predicted_displacement_m(pull) == pytest.approx(2 * worm.predicted_cycle_m())
    back = Inchworm(settings, forward=False, cycles=2)
    assert back.predicted_displacement_m(pull) == pytest.approx(-2 * worm.predicted_cycle_m())


@pytest.mark.slow
@pytest.mark.parametrize("gait, sign", [("turn-left", 1.0), ("turn-right", -1.0)])
def test_turn_in_place_changes_the_heading_by_the_planned_angle(gait, sign):
    s = run_gait(gait, cycles=2, stage_time_s=1.3, settle_s=0.2).summary()
    planned = sign * math.degrees(TURN_PER_CYCLE_RAD)
    assert s["predicted_heading_change_deg_per_cycle"] == pytest.approx(planned)
    assert s["heading_change_deg_per_cycle"] == pytest.approx(planned, abs=1.5)
    assert abs(s["heading_change_deg_per_cycle"]) >= 30.0
    assert s["displacement_m"] < 0.01 * BL_M  # in place
    _check_slip(s)


def test_shift_moves_sideways_by_the_planned_step():
    result = run_gait("shift-left", cycles=2, stage_time_s=1.3, settle_s=0.2)
    s = result.summary()
    dx, dy = result.pose[-1, :2] - result.pose[0, :2]
    assert dy == pytest.approx(2 * 0.2 * BL_M, rel=0.02) and abs(dx) < 0.01 * BL_M
    assert s["body_lengths_per_cycle"] == pytest.approx(
        s["predicted_body_lengths_per_cycle"], rel=0.02
    )
    assert abs(s["heading_change_deg_per_cycle"]) < 0.5
    _check_slip(s)


def test_a_stage_switch_changes_the_friction_of_exactly_the_named_supports():
    env = make(LOCOMOTION_ENV_ID, action_mode="absolute")
    try:
        u = env.unwrapped
        settings = gait_settings(u.params, 1.0, 0.1)
        controller = GaitController.for_env(env, lambda goal: GAITS["turn-left"](settings, goal, 2))
        obs, _ = env.reset(seed=0)
        f_max, f_min = u.params.f_max, u.params.f_min
        frictions, stages = [], []
        while True:
            action, _ = controller.predict(obs)
            obs, *_ = env.step(action)
            friction = u.model.geom_friction[u.idx.support_geoms, 0].copy()
            if controller.done:  # the gait is over: the chain held on every support
                np.testing.assert_array_equal(friction, [f_max] * 4)
                break
            frictions.append(friction)
            stages.append(controller.stage_index - 1)
        frictions, stages = np.array(frictions), np.array(stages)
        logs = [log for log in controller.stages if not log.impossible]
        assert len(logs) == 4
        for log in logs:  # every step of a stage: f_max on its fixed supports, f_min elsewhere
            want = np.where(log.fixed, f_max, f_min)
            np.testing.assert_array_equal(
                frictions[stages == log.index], np.tile(want, ((stages == log.index).sum(), 1))
            )
        for before, after in itertools.pairwise(logs):
            first = np.flatnonzero(stages == after.index)[0]
            changed = np.flatnonzero(frictions[first] != frictions[first - 1])
            np.testing.assert_array_equal(
                changed, np.flatnonzero(np.not_equal(before.fixed, after.fixed))
            )
    finally:
        env.close()


@pytest.mark.parametrize(
    "phi_star, dl1m, p", [(30.0, 0.4, 1.0), (100.0, 0.2, 0.5), (150.0, 0.7, 2.0), (12.0, 0.05, 0.7)]
)
def test_the_papers_stage_is_the_papers_corrector_exactly(phi_star, dl1m, p):
    task = ReconfigurationTask.from_paper(phi_star, dl1m, p)
    l0 = np.asarray(RobotParams().l0_m)
    paper = task.corrector_task(l0)
    stage = Stage(modes=PAPER_MODES, phi_target_rad=task.phi_target_rad)
    start = ChainState(o1_m=np.zeros(2), l_m=l0, phi_rad=np.asarray(task.phi_initial_rad))
    dl_max, dl_min = task.limits_m(l0)
    ours = stage.corrector_task(start, dl_max, dl_min)
    assert ours.anchors == (1, 4) and stage.fixed == (True, False, False, True)
    tau = np.linspace(0.0, 1.0, 801)
    a, b = evaluate(paper, tau), evaluate(ours, tau)
    for name in (
        "l",
        "phi",
        "stage",
        "dl_to_max",
        "dl_to_min",
        "limit_signal",
        "dphi",
        "angle_signal",
        "o1",
    ):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    # the drives' absolute limits give the same Δl as the task's when they are the task's
    abs_max, abs_min = limits_from(start, l0 - dl_min, l0 + dl_max)
    np.testing.assert_allclose(abs_max, dl_max, atol=1e-15)
    np.testing.assert_allclose(abs_min, dl_min, atol=1e-15)


@pytest.mark.slow
@pytest.mark.parametrize("gait", ["goto-planned", "goto"])
def test_goto_reaches_20_seeded_goals_within_1_percent_of_bl_and_1_degree(gait):
    missed, times = [], []
    for goal in random_goals(20, seed=2020):
        s = goto_item(goal, gait=gait)
        times.append(s["sim_time_s"])
        assert s["max_slip_fixed_rel"] <= 0.01, (goal, s["max_slip_fixed_rel"])
        ok = (
            s["reached"]
            and s["position_error_m"] <= GOTO_TOL_BL * BL_M
            and s["heading_error_deg"] <= GOTO_TOL_DEG
        )
        assert s["replans"] >= 1 and s["stages_run"] >= 2
        if not ok:
            missed.append((goal, s["position_error_m"], s["heading_error_deg"]))
    assert not missed
    assert np.mean(times) <= 0.7 * 46.3  # the rules' first version took 46.3 s on these


# --- CLI -----------------------------------------------------------------------------------------

CRAWL_KEYS = {
    "gait",
    "cycles",
    "displacement_m",
    "body_lengths_per_cycle",
    "speed_body_lengths_per_s",
    "heading_change_deg_per_cycle",
    "predicted_body_lengths_per_cycle",
    "max_slip_fixed_rel",
    "energy_j",
    "cost_of_transport",
    "stages",
    "wall_time_s",
}
STAGE_KEYS = {"fixed", "duration_s", "max_slip_fixed_rel", "impossible"}
GOTO_KEYS = {
    "reached",
    "final_pose",
    "position_error_m",
    "heading_error_deg",
    "stages_run",
    "replans",
    "sim_time_s",
    "wall_time_s",
}


@pytest.fixture
def crawler(cli_with):
    return cli_with("crawl_cmd", "goto_cmd")


@pytest.mark.slow
def test_crawl_json_has_every_key_and_writes_plot_and_recording(crawler, tmp_path, capsys):
    assert (
        crawler(
            ["crawl", "--gait", "shift-right", "--cycles", "1", "--json", "--out", str(tmp_path)]
        )
        == 0
    )
    s = json.loads(capsys.readouterr().out)
    assert CRAWL_KEYS <= set(s) and s["gait"] == "shift-right" and s["cycles"] == 1
    assert len(s["stages"]) == 2 and all(STAGE_KEYS <= set(st) for st in s["stages"])
    assert [st["fixed"] for st in s["stages"]] == [
        [False, True, True, False],
        [True, False, False, True],
    ]
    png = tmp_path / "shift-right.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((tmp_path / "shift-right.json").read_text())["gait"] == "shift-right"
    assert (tmp_path / "shift-right.rrd").stat().st_size > 0


@pytest.mark.parametrize(
    "argv",
    [
        ["crawl", "--gait", "inchworm", "--cycles", "1", "--gif"],
        ["goto", "--x", "0.3", "--y", "0", "--gif"],
        ["goto", "--scene", "corridor", "--gif"],
    ],
    ids=["crawl", "goto", "goto --scene"],
)
def test_a_gif_where_nothing_can_render_is_refused_before_the_run(
    argv, cli_with, tmp_path, capsys, monkeypatch
):
    """No OpenGL context (no display, MUJOCO_GL unset): one line naming the fix, exit code
    2, and nothing written, before any physics runs."""
    import mujoco

    def no_context(*args, **kwargs):
        raise mujoco.FatalError("an OpenGL platform library has not been loaded")

    monkeypatch.setattr(mujoco, "Renderer", no_context)
    out = tmp_path / "out"
    assert cli_with("crawl_cmd", "goto_cmd")([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot render the GIFs here" in err[0] and "MUJOCO_GL=egl" in err[0]
    assert not out.exists()


@pytest.mark.slow
def test_crawl_gif_holds_a_frame_every_sixth_of_a_simulated_second(crawler, tmp_path, capsys):
    from PIL import Image

    assert (
        crawler(
            [
                "crawl",
                "--gait",
                "shift-right",
                "--cycles",
                "1",
                "--gif",
                "--no-record",
                "--json",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    s = json.loads(capsys.readouterr().out)
    gif = Path(s["outputs"]["gif"])
    assert gif == tmp_path / "shift-right.gif" and "recording" not in s["outputs"]
    with Image.open(gif) as im:
        assert im.size == (400, 300) and im.info["loop"] == 0
        frames = []
        for k in range(im.n_frames):
            im.seek(k)
            frames.append(np.asarray(im.convert("RGB"), dtype=np.int16))
    sim_s = sum(st["duration_s"] for st in s["stages"])
    assert abs(len(frames) - sim_s * 12 / 2) <= 2  # 12 fps at twice real time
    assert np.abs(frames[-1] - frames[0]).mean() > 0.5  # the chain moved in the picture


def test_crawl_list_names_every_gait(crawler, capsys):
    assert crawler(["crawl", "--list"]) == 0
    names = capsys.readouterr().out.split()
    assert set(names) == {name for name, entry in GAITS.items() if not entry.seeks_goal}


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--gait", "inchworm", "--cycles", "0"], "--cycles"),
        (["--gait", "inchworm", "--stage-time", "nan"], "--stage-time=nan must be finite"),
        (["--gait", "inchworm", "--settle", "-1"], "--settle=-1"),
        ([], "--gait NAME is required"),
    ],
)
def test_crawl_bad_input_is_one_line_and_exit_2(crawler, argv, words, tmp_path, capsys):
    out = tmp_path / "out"
    assert crawler(["crawl", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1
    assert not out.exists() or not any(out.iterdir())


def test_crawl_unknown_gait_is_refused(crawler, capsys):
    with pytest.raises(SystemExit) as exc:
        crawler(["crawl", "--gait", "moonwalk"])
    assert exc.value.code == 2 and "invalid choice: 'moonwalk'" in capsys.readouterr().err


def test_goto_json_has_every_key(crawler, tmp_path, capsys):
    assert (
        crawler(
            [
                "goto",
                "--x",
                "0.12",
                "--y",
                "-0.05",
                "--heading",
                "10",
                "--json",
                "--no-record",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    s = json.loads(capsys.readouterr().out)
    assert GOTO_KEYS <= set(s) and s["reached"] is True
    x, y, heading = s["final_pose"]
    assert math.hypot(x - 0.12, y + 0.05) == pytest.approx(s["position_error_m"])
    assert s["position_error_m"] <= GOTO_TOL_BL * BL_M and abs(heading - 10) <= GOTO_TOL_DEG
    assert (tmp_path / "goto.png").exists() and not (tmp_path / "goto.rrd").exists()


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--x", "nan", "--y", "0"], "--x=nan must be finite"),
        (["--x", "1e9", "--y", "0"], "outside the allowed range [-10, 10]"),
        (["--x", "0.1", "--y", "0", "--stage-time", "0"], "--stage-time"),
        (["--x", "1.5", "--y", "1.5"], "within 3 BL"),
        (["--x", "1.0", "--y", "0.5", "--heading", "90", "--max-time", "5"], "needs at least"),
        (["--x", "0.1", "--y", "0", "--heading", "1000"], "--heading"),
    ],
)
def test_goto_bad_or_unreachable_goals_are_one_line_and_exit_2(
    crawler, argv, words, tmp_path, capsys
):
    out = tmp_path / "out"
    assert crawler(["goto", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1
    assert not out.exists()


def test_stages_of_the_gaits_fix_the_supports_they_name():
    settings = gait_settings(RobotParams(), 1.3, 0.2)
    l0 = np.asarray(RobotParams().l0_m)
    start = ChainState(o1_m=np.zeros(2), l_m=l0, phi_rad=np.zeros(3))
    expected = {
        "inchworm": (True, False, False, False),
        "inchworm-back": (False, False, False, True),
        "turn-left": (False, True, True, False),
        "shift-right": (False, True, True, False),
    }
    for name, fixed in expected.items():
        stage = GAITS[name](settings, None, 1).stage(0, start)
        assert stage.fixed == fixed, name
        assert all(isinstance(m, SupportMode) for m in stage.modes)


# --- the speed/slip trade-off ---------------------------------------------------------------------


def _point(t: float, slip: float, impossible: int = 0):
    from crawler_env.sweeps.gaits import SweepPoint

    return SweepPoint(
        gait="g",
        stage_time_s=t,
        body_lengths_per_cycle=0.4,
        predicted_body_lengths_per_cycle=0.4,
        speed_body_lengths_per_s=1 / t,
        heading_change_deg_per_cycle=0.0,
        turn_rate_deg_per_s=0.0,
        max_slip_fixed_rel=slip,
        max_friction_use=0.5,
        cost_of_transport=0.1,
        impossible_stages=impossible,
    )


def test_the_fastest_setting_is_the_shortest_from_which_every_slower_one_holds():
    from crawler_env.sweeps.gaits import fastest_within_bound

    points = [_point(0.5, 0.001), _point(1.0, 0.02), _point(1.5, 0.004), _point(2.0, 0.001)]
    assert fastest_within_bound(points, "g").stage_time_s == 1.5  # 0.5 s holds by chance
    assert fastest_within_bound([_point(1.0, 0.01)], "g") is None
    assert fastest_within_bound([_point(1.0, 0.0, impossible=1)], "g") is None


def test_gait_sweep_writes_the_plot_and_a_row_per_run(tmp_path, cli_with, capsys):
    import csv

    main = cli_with("gait_sweep_cmd")
    assert (
        main(
            [
                "gait-sweep",
                "--gaits",
                "shift-left",
                "--stage-times",
                "0.5,1.5",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    rows = list(csv.DictReader((tmp_path / "gait_sweep.csv").open()))
    assert [(r["gait"], float(r["stage_time_s"])) for r in rows] == [
        ("shift-left", 0.5),
        ("shift-left", 1.5),
    ]
    slow, fast = float(rows[1]["max_slip_fixed_rel"]), float(rows[0]["max_slip_fixed_rel"])
    assert fast > slow > 0  # faster stages, more slip
    assert float(rows[0]["speed_body_lengths_per_s"]) > float(rows[1]["speed_body_lengths_per_s"])
    assert (tmp_path / "gait_sweep.png").read_bytes()[:4] == b"\x89PNG"
    assert "fastest within 0.5 % slip: T = 1.5 s" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--gaits", "moonwalk"], "unknown gait 'moonwalk'"),
        (["--stage-times", "1,x"], "--stage-times must be"),
        (["--stage-times", "0.01"], "--stage-times=0.01"),
    ],
)
def test_gait_sweep_bad_input(argv, words, tmp_path, cli_with, capsys):
    main = cli_with("gait_sweep_cmd")
    assert main(["gait-sweep", *argv, "--out", str(tmp_path / "o")]) == 2
    assert words in capsys.readouterr().err and not (tmp_path / "o").exists()


def test_the_crawl_recording_marks_every_stage_and_colours_the_supports(tmp_path):
    from rerun.chunk import RrdReader

    path = tmp_path / "turn.rrd"
    result = run_gait("turn-left", cycles=1, stage_time_s=1.0, settle_s=0.1, record=path)
    events, colors = [], []
    for chunk in RrdReader(path).stream().to_chunks():
        if chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        if chunk.entity_path == "/events" and "TextLog:text" in batch.schema.names:
            events += [t[0] for t in batch.column("TextLog:text").to_pylist()]
        if chunk.entity_path == "/world/robot/supports" and "Points3D:colors" in batch.schema.names:
            colors += [c for c in batch.column("Points3D:colors").to_pylist() if c]
    names = [s.name for s in result.stages]
    assert names == ["turn-left: swing the ends", "turn-left: bring the middle"]
    assert any(names[0] in e and names[1] in e for e in events)  # the stage change
    # the supports' colours follow the modes: all fixed at the start and the end, O2, O3
    # fixed in the swing, O1, O4 in the second stage
    fixed = colors[0][0]
    shown = {tuple(c == fixed for c in row) for row in colors}
    assert shown == {(True,) * 4, (False, True, True, False), (True, False, False, True)}


def test_a_new_gait_is_one_class_and_one_registry_line(monkeypatch):
    """The runner asks the gait (the ``Gait`` protocol) for its prediction and whether it seeks
    a goal; it knows no gait class by name."""
    from controllers.gait.catalogue import GaitEntry, Stepper
    from controllers.gait.stages import GaitBase

    class HalfShift(GaitBase):  # one sideways step of a tenth of BL, then done
        name = "half-shift"

        def __init__(self, settings):
            self.step = Stepper(settings, dy_m=0.1 * settings.body_length, cycles=1)

        def stage(self, index, start):
            return self.step.stage(index, start)

        def predicted_cycle(self, start_lengths_m):
            return 0.1 * BL_M, 0.0

    monkeypatch.setitem(
        GAITS, "half-shift", GaitEntry(HalfShift, lambda s, goal, cycles: HalfShift(s))
    )
    result = run_gait("half-shift", cycles=1, stage_time_s=1.3, settle_s=0.2)
    summary = result.summary()
    assert summary["predicted_body_lengths_per_cycle"] == pytest.approx(0.1)
    assert summary["predicted_heading_change_deg_per_cycle"] == 0.0
    _, dy, _ = result.pose[-1] - result.pose[0]
    assert dy == pytest.approx(0.1 * BL_M, rel=0.1)  # the stage ran in physics
    assert not GAITS["half-shift"].seeks_goal and GAITS["goto"].seeks_goal


def test_no_runner_or_command_knows_a_gait_or_controller_by_name():
    import ast

    root = Path(__file__).resolve().parents[1] / "crawler_env"
    found = []
    for path in root.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if (
                isinstance(node, ast.Compare)
                and any(
                    isinstance(c, ast.Constant) and c.value in ("goto", "rl", "inchworm")
                    for c in node.comparators
                )
                and isinstance(node.ops[0], ast.Eq | ast.NotEq)
            ):
                found.append(f"{path.relative_to(root)}:{node.lineno}")
            if (
                isinstance(node, ast.Call)
                and getattr(node.func, "id", "") == "isinstance"
                and any(
                    n in ast.unparse(node.args[1])
                    for n in ("Inchworm", "Stepper", "Goto", "PassageGait")
                )
            ):
                found.append(f"{path.relative_to(root)}:{node.lineno}")
    assert not found, found


@pytest.mark.slow
def test_goto_random_json_summarises_the_goals(cli_with, tmp_path, capsys):
    main = cli_with("goto_random_cmd")
    assert main(["goto-random", "--goals", "2", "--json", "--out", str(tmp_path)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["goals"] == summary["reached"] == 2 and summary["success_rate"] == 1.0
    assert summary["gait"] == "goto-planned"
    assert 0 < summary["mean_sim_time_s"] < 180 and summary["max_slip_fixed_rel"] < 0.01
    saved = json.loads((tmp_path / "goto_random.json").read_text())
    assert [r["reached"] for r in saved["results"]] == [True, True]
    assert summary["outputs"]["plot"] == str(tmp_path / "goto_random.png")
