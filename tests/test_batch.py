"""run_batch and crawler tune: the same numbers in this process, on a process pool and on Ray;
a killed worker costs no item; Ctrl-C stops the workers and writes nothing; bad input is one
clear error with exit code 2."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import pickle
import re
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from crawler_env.cli import main
from crawler_env.runs import batch
from crawler_env.runs.batch import Backend, WorkerLostError, run_batch

# Ray heads, process pools and training trials; a test still running after 5 min has hung
# (every wait of the Ray backend polls, so the timeout's signal reaches it) and fails with
# its stack instead of holding the suite.
pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]

ROOT = Path(__file__).resolve().parents[1]
RAY_EXE = Path(sys.executable).with_name("ray")
TINY_TRAIN = dict(
    n_envs=2,
    n_steps=128,
    batch_size=64,
    n_epochs=2,
    eval_freq=0,
    checkpoint_freq=256,
    n_processes=1,
    net_arch=(32, 32),
)
TINY_FLAGS = [
    "--n-envs",
    "2",
    "--n-steps",
    "128",
    "--batch-size",
    "64",
    "--n-epochs",
    "2",
    "--eval-freq",
    "0",
    "--checkpoint-freq",
    "256",
]


# --- tasks (top level: the workers find them by name or receive them by value) -------------------


def _toy(x: int) -> tuple[int, float, float]:
    return x, math.sqrt(x) / 3.0, math.sin(x) * 1e-7


def _envelope_point(args):
    from crawler_env.sweeps.envelope import _run_point

    return _run_point(args)


def _episode(task):
    """One held-out episode of the analytic controller with a 1 s maneuver."""
    import crawler_env
    from crawler_env.control.analytic import AnalyticController
    from crawler_env.runs.evaluation import run_episode

    env = crawler_env.make(crawler_env.ENV_ID, action_mode="absolute", maneuver_time_s=1.0)
    try:
        return run_episode(env, AnalyticController.for_env(env), task)
    finally:
        env.close()


def _sleep_then_return(arg: tuple[int, float]) -> int:
    i, delay_s = arg
    time.sleep(delay_s)
    return i


def _dies_once(arg: tuple[int, str, str]) -> int:
    """Item 2 kills its own worker the first time (a marker file remembers), then succeeds."""
    x, marker, how = arg
    if x == 2 and not os.path.exists(marker):
        Path(marker).write_text(str(os.getpid()))
        if how == "sigkill":
            os.kill(os.getpid(), signal.SIGKILL)
        os._exit(1)
    return 10 * x


def _threads(_: int) -> tuple[str | None, int]:
    import torch

    return os.environ.get("OMP_NUM_THREADS"), torch.get_num_threads()


def _always_dies(x: int) -> int:
    if x == 1:
        os.kill(os.getpid(), signal.SIGKILL)
    return x


def _fails_on_three(x: int) -> float:
    return 1.0 / (x - 3)


def _slow_or_fails_on_three(arg: tuple[int, str]) -> int:
    """Item 3 raises at once; the others take a second, then leave a marker."""
    x, folder = arg
    if x == 3:
        raise ZeroDivisionError("item 3")
    time.sleep(1.0)
    Path(folder, f"{x}.done").write_text("")
    return x


def _toy_and_node_ip(x: int) -> tuple[tuple[int, float, float], str]:
    import ray

    return _toy(x), ray.util.get_node_ip_address()


def _trial_dies_after_checkpoint(args):
    """Train to the first checkpoint, then kill the worker, once; afterwards a normal trial."""
    import dataclasses

    from crawler_env.rl.train import train
    from crawler_env.rl.tune import run_trial

    marker = Path(args.run_dir).with_suffix(".died")
    if not marker.exists():
        train(dataclasses.replace(args, total_timesteps=256))
        marker.write_text(str(os.getpid()))
        os.kill(os.getpid(), signal.SIGKILL)
    return run_trial(args)


def _bits(results) -> bytes:
    return pickle.dumps(results)


# --- a Ray head for the module -------------------------------------------------------------------


def _group_pids(pgid: int) -> list[int]:
    pids = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                if os.getpgid(int(entry)) == pgid:
                    pids.append(int(entry))
            except ProcessLookupError:
                pass
    return pids


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rpartition(")")[2].split()[0] != "Z"
    except OSError:
        return False


def _comm(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/comm").read_text().strip()
    except OSError:
        return ""


def _stop_head(pgid: int) -> None:
    """Stop the processes of the head's own process group, in `ray stop`'s order (raylet, the
    agents, the GCS last), SIGKILL after 3 s each; no other Ray on the machine is touched."""
    rank = {"raylet": 0, "gcs_server": 2}
    pids = _group_pids(pgid)
    for bucket in (0, 1, 2):
        members = [p for p in pids if rank.get(_comm(p), 1) == bucket]
        for p in members:
            with contextlib.suppress(ProcessLookupError):
                os.kill(p, signal.SIGTERM)
        deadline = time.monotonic() + 3.0
        while any(_alive(p) for p in members) and time.monotonic() < deadline:
            time.sleep(0.05)
        for p in members:
            if _alive(p):
                with contextlib.suppress(ProcessLookupError):
                    os.kill(p, signal.SIGKILL)


@pytest.fixture(scope="module")
def ray_token(tmp_path_factory):
    """A token of the module's own (Ray authenticates every client), set for this process."""
    pytest.importorskip("ray")
    token = tmp_path_factory.mktemp("ray") / "auth_token"
    token.write_text(secrets.token_hex(32))
    token.chmod(0o600)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("RAY_AUTH_TOKEN_PATH", str(token))
        _forget_ray_token()  # a token an earlier local instance cached in this process
        yield token
    _forget_ray_token()


def _forget_ray_token() -> None:
    """Drop the token Ray's loader caches per process: this module's head and a local instance
    of another test module (the same process) each authenticate with their own."""
    with contextlib.suppress(ImportError, AttributeError):
        from ray._private.authentication_test_utils import reset_auth_token_state

        reset_auth_token_state()


@pytest.fixture(scope="module")
def ray_head(ray_token):
    """``HOST:PORT`` of a 2-CPU Ray head bound to 127.0.0.1, stopped after the module.

    Its GCS binds a free port of its own choosing (``--port=0``), read back from the address
    file ``ray start`` writes into the head's own temporary directory: a port picked here and
    handed over could be taken in between by another process on the machine (another test
    run's Ray, say), and the machine-wide address file may be another run's. The directory
    is short (Ray's socket paths must stay under ~100 bytes) and removed afterwards."""
    temp_dir = Path(tempfile.mkdtemp(prefix="ray-head-"))
    # Ray keeps 127.0.0.1 as the node address only in its single-machine mode.
    env = {**os.environ, "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0", "PYTHONPATH": str(ROOT)}
    cmd = [
        str(RAY_EXE),
        "start",
        "--head",
        "--node-ip-address=127.0.0.1",
        "--port=0",
        f"--temp-dir={temp_dir}",
        "--num-cpus=2",
        "--include-dashboard=false",
        "--disable-usage-stats",
    ]
    start = time.perf_counter()
    proc = subprocess.Popen(
        cmd,
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    try:
        try:
            out, _ = proc.communicate(timeout=90)
        except subprocess.TimeoutExpired:
            pytest.fail("waited 90 s for `ray start --head` to return")
        if proc.returncode != 0:
            pytest.fail(f"ray start failed:\n{out[-2000:]}")
        address_file = temp_dir / "ray_current_cluster"
        address = address_file.read_text().strip() if address_file.is_file() else ""
        if not re.fullmatch(r"127\.0\.0\.1:\d+", address):
            pytest.fail(
                f"ray start wrote no 127.0.0.1 address to {address_file} (found "
                f"{address!r}):\n{out[-2000:]}"
            )
        # the logs are there; a run that dies before the teardown leaves them for the soak
        print(
            f"ray head on {address} up in {time.perf_counter() - start:.1f} s, logs in {temp_dir}"
        )
        yield address
    finally:
        if proc.poll() is None:
            proc.kill()
        _stop_head(proc.pid)  # the group ray start led: its daemons kept it
        shutil.rmtree(temp_dir, ignore_errors=True)


# --- configuration -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(kind="dask"), "kind must be one of local, process, ray"),
        (dict(kind="process", workers=0), r"workers must be an integer in \[1, 1024\], got 0"),
        (dict(kind="process", workers=1025), "got 1025"),
        (dict(kind="process", workers=True), "got True"),
        (dict(kind="local", workers=2), "workers must be 1"),
        (dict(kind="process", workers=2, ray_address="h:1"), "kind 'ray' only"),
        (dict(kind="ray", ray_address="headnode"), "HOST:PORT"),
        (dict(kind="ray", ray_address="h:70000"), "HOST:PORT"),
    ],
)
def test_a_bad_backend_is_refused_with_the_value_and_range(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Backend(**kwargs)


def test_backend_flags_select_the_backend():
    parser = argparse.ArgumentParser()
    batch.add_backend_arguments(parser)
    pick = lambda *argv: batch.backend_from_args(parser.parse_args(argv))  # noqa: E731
    assert pick() == Backend()
    assert pick("--workers", "3") == Backend("process", 3)
    assert pick("--ray") == Backend("ray", os.cpu_count() or 1)
    assert pick("--ray", "--workers", "2") == Backend("ray", 2)
    assert pick("--ray-address", "10.0.0.5:6379") == Backend("ray", 1024, "10.0.0.5:6379")
    with pytest.raises(ValueError, match=r"--workers must be in \[1, 1024\]"):
        pick("--workers", "0")
    with pytest.raises(SystemExit):
        parser.parse_args(["--ray", "--ray-address", "h:1"])


def test_retries_are_bounded():
    with pytest.raises(ValueError, match=r"retries must be an integer in \[0, 100\]"):
        run_batch(_toy, [1], retries=-1)


def test_the_core_package_does_not_import_ray():
    code = (
        "import sys, crawler_env, crawler_env.runs.batch, crawler_env.rl.tune; "
        "from crawler_env.cli import build_parser; build_parser(); "
        "print('ray' in sys.modules)"
    )
    run = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.strip() == "False"


# --- local and process pool ----------------------------------------------------------------------

ENVELOPE_POINTS = [(1.0, 0.6, 0.1, (30.0, 0.25, 1.0)), (1.0, 0.2, 0.1, (30.0, 0.25, 1.0))]


@pytest.fixture(scope="module")
def jobs():
    """name: (fn, items, results in this process), the reference for every backend."""
    from crawler_env.runs.evaluation import held_out_tasks

    tasks = held_out_tasks(n_per_region=1)  # one per corrector region
    return {
        name: (fn, items, run_batch(fn, items))
        for name, fn, items in (
            ("toy", _toy, list(range(12))),
            ("envelope", _envelope_point, ENVELOPE_POINTS),
            ("evaluate", _episode, tasks),
        )
    }


def test_the_process_pool_gives_the_local_results_bit_for_bit(jobs):
    assert len(jobs["envelope"][2]) == 2 and len(jobs["evaluate"][2]) == 4
    for name, (fn, items, expected) in jobs.items():
        got = run_batch(fn, items, backend=Backend("process", 2))
        assert _bits(got) == _bits(expected), name


def test_the_pool_keeps_the_order_of_the_items_when_late_ones_finish_first():
    items = [(i, 0.4 if i < 2 else 0.01) for i in range(8)]
    assert run_batch(_sleep_then_return, items, backend=Backend("process", 2)) == list(range(8))


def test_pool_workers_run_torch_on_one_thread_unless_the_caller_says_otherwise(monkeypatch):
    pytest.importorskip("torch")
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    assert run_batch(_threads, range(2), backend=Backend("process", 2)) == [("1", 1)] * 2
    monkeypatch.setenv("OMP_NUM_THREADS", "2")
    assert run_batch(_threads, range(2), backend=Backend("process", 2)) == [("2", 2)] * 2


def test_a_killed_pool_worker_costs_no_item(tmp_path):
    marker = tmp_path / "died"
    items = [(x, str(marker), "sigkill") for x in range(6)]
    got = run_batch(_dies_once, items, backend=Backend("process", 2))
    assert marker.exists()  # the worker really died once
    assert got == [10 * x for x in range(6)]


def test_stopping_a_pool_ends_its_manager_thread_so_its_semaphores_are_released():
    """After ``_stop_pool`` (Ctrl-C) the pool's manager thread has ended: it frees the
    queues, whose semaphores unregister from the resource tracker; a process that exits
    while it runs leaves the tracker warning of a leaked semaphore after it is gone."""
    pool = batch.worker_pool(2)
    futures = [pool.submit(time.sleep, 30.0) for _ in range(4)]
    time.sleep(0.5)  # the workers started, on the first two tasks
    manager = pool._executor_manager_thread
    assert manager is not None and manager.is_alive()
    batch._stop_pool(pool)
    assert not manager.is_alive()
    assert all(f.done() for f in futures)


def test_a_worker_that_keeps_dying_stops_the_batch_after_its_retries():
    with pytest.raises(WorkerLostError, match=r"died 2 times .*retries=1"):
        run_batch(_always_dies, range(4), backend=Backend("process", 2), retries=1)


@pytest.mark.parametrize("backend", [Backend(), Backend("process", 2)], ids=["local", "process"])
def test_an_exception_in_a_task_propagates_naming_the_item(backend):
    with pytest.raises(ZeroDivisionError) as info:
        run_batch(_fails_on_three, range(6), backend=backend)
    assert "run_batch: raised by item 3 of 6: 3" in "\n".join(info.value.__notes__)


START_WAIT_S = 90.0  # the tasks of interrupt_batch.py start (Ray workers included)
STOP_WAIT_S = 30.0  # the batch and its workers end after SIGINT; its tasks would sleep an hour


def _wait_until(done, timeout_s: float, what: str) -> None:
    """Poll ``done()`` every 50 ms; fail naming ``what`` after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while not done():
        if time.monotonic() > deadline:
            pytest.fail(f"waited {timeout_s:g} s for {what}")
        time.sleep(0.05)


def _interrupt(kind: str, workers: int, address: str, tmp_path: Path, env: dict) -> None:
    """Run tests/interrupt_batch.py, SIGINT it once its tasks run; it must end long before its
    hour-long tasks would, its workers with it, and leave no output file.

    How soon it ends is printed (about 0.3 s on a quiet machine), not asserted: a time bound
    here measures the machine's load, not the code."""
    out, markers = tmp_path / "out" / "results.json", tmp_path / "markers"
    out.parent.mkdir()
    markers.mkdir()
    log = tmp_path / "stderr.txt"  # a file, not a pipe nobody reads while the child runs
    with open(log, "w") as err_file:
        proc = subprocess.Popen(
            [
                sys.executable,
                str(ROOT / "tests" / "interrupt_batch.py"),
                kind,
                str(workers),
                address,
                str(out),
                str(markers),
            ],
            cwd=ROOT,
            env={**env, "PYTHONPATH": str(ROOT)},
            stderr=err_file,
        )
    try:

        def started() -> bool:
            assert proc.poll() is None, f"interrupt_batch.py ended early:\n{log.read_text()}"
            return len(list(markers.glob("*.pid"))) == workers

        _wait_until(
            started,
            START_WAIT_S,
            f"the {workers} tasks of interrupt_batch.py ({kind}) to write their pid markers",
        )
        pids = [int(p.read_text()) for p in markers.glob("*.pid")]
        start = time.perf_counter()
        proc.send_signal(signal.SIGINT)
        _wait_until(
            lambda: proc.poll() is not None,
            STOP_WAIT_S,
            f"interrupt_batch.py ({kind}) to exit after SIGINT",
        )
        took = time.perf_counter() - start
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    print(f"{kind}: stopped {took:.2f} s after SIGINT")
    err = log.read_text()
    assert "KeyboardInterrupt" in err and proc.returncode != 0, err[-2000:]
    _wait_until(
        lambda: not any(_alive(p) for p in pids),
        STOP_WAIT_S,
        f"the workers {pids} to end after the interrupt",
    )
    assert list(out.parent.iterdir()) == []  # no results file, no temporary file


def test_ctrl_c_stops_the_pool_workers_and_writes_nothing(tmp_path):
    _interrupt("process", 2, "-", tmp_path, dict(os.environ))


# --- Ray -----------------------------------------------------------------------------------------


def test_a_ray_head_gives_the_local_results_bit_for_bit(ray_head, jobs):
    for name, (fn, items, expected) in jobs.items():
        got = run_batch(fn, items, backend=Backend("ray", 2, ray_head))
        assert _bits(got) == _bits(expected), name


def test_ray_keeps_the_order_of_the_items_when_late_ones_finish_first(ray_head):
    items = [(i, 0.4 if i < 2 else 0.01) for i in range(8)]
    assert run_batch(_sleep_then_return, items, backend=Backend("ray", 2, ray_head)) == list(
        range(8)
    )


def test_a_killed_ray_worker_costs_no_item(ray_head, tmp_path):
    marker = tmp_path / "died"
    items = [(x, str(marker), "exit") for x in range(6)]
    got = run_batch(_dies_once, items, backend=Backend("ray", 2, ray_head))
    assert marker.exists()
    assert got == [10 * x for x in range(6)]


def test_an_exception_in_a_ray_task_propagates_naming_the_item(ray_head):
    with pytest.raises(ZeroDivisionError) as info:
        run_batch(_fails_on_three, range(6), backend=Backend("ray", 2, ray_head))
    assert "run_batch: raised by item 3 of 6: 3" in "\n".join(info.value.__notes__)


def test_an_exception_on_ray_lets_the_tasks_in_flight_end_first(ray_head, tmp_path):
    """Item 2 is still running when item 3 raises: it runs to its end (a force-cancel of a task
    whose reply is on its way aborts the driver inside Ray), then the error propagates; items
    4 and 5 never start."""
    items = [(x, str(tmp_path)) for x in range(6)]
    with pytest.raises(ZeroDivisionError):
        run_batch(_slow_or_fails_on_three, items, backend=Backend("ray", 2, ray_head))
    assert sorted(p.stem for p in tmp_path.glob("*.done")) == ["0", "1", "2"]


def test_a_ray_worker_that_cannot_import_the_task_is_a_clear_error(ray_head, monkeypatch):
    # Sent by name, this module's functions are unknown to the workers (pytest imports it from
    # tests/, which is not on their path): the same failure as a node without the package.
    monkeypatch.setattr(batch, "_ships_by_value", lambda module_name: False)
    with pytest.raises(
        ValueError,
        match=r"cannot import 'test_batch': install the package "
        r"providing 'test_batch' on every node",
    ):
        run_batch(_toy, [1, 2], backend=Backend("ray", 2, ray_head))


def test_ctrl_c_stops_the_ray_tasks_and_writes_nothing(ray_head, tmp_path):
    _interrupt("ray", 2, ray_head, tmp_path, dict(os.environ))


def test_a_local_ray_instance_binds_to_loopback_and_gives_the_local_results(ray_token):
    got = run_batch(_toy_and_node_ip, range(12), backend=Backend("ray", 2))
    assert _bits([toy for toy, _ in got]) == _bits(run_batch(_toy, range(12)))
    assert {ip for _, ip in got} == {"127.0.0.1"}


def test_an_unreachable_ray_address_fails_fast_with_the_fix(tmp_path, capsys, monkeypatch):
    import ray

    def init(*args, **kwargs):  # Ray's own connect retries for a minute before it gives up
        raise AssertionError("ray.init was asked to connect to an address nothing listens on")

    monkeypatch.setattr(ray, "init", init)
    # A port bound here and never listened on: connections to it are refused, and no other
    # process on the machine can take it while the test runs.
    with socket.socket() as closed:
        closed.bind(("127.0.0.1", 0))
        address = f"127.0.0.1:{closed.getsockname()[1]}"
        with pytest.raises(ValueError, match=f"no Ray cluster answers at {address}.*ray start"):
            run_batch(_toy, [1], backend=Backend("ray", 1, address))
        assert (
            main(
                ["tune", "--seeds", "1", "--run-dir", str(tmp_path / "t"), "--ray-address", address]
            )
            == 2
        )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("crawler tune: error: no Ray cluster answers")
    assert not (tmp_path / "t").exists()


def test_ray_not_installed_names_the_extra(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray now raises ImportError
    with pytest.raises(ValueError, match=r"pip install 'telescopic-crawler\[cluster\]'"):
        run_batch(_toy, [1], backend=Backend("ray", 1))
    assert main(["tune", "--seeds", "1", "--run-dir", str(tmp_path / "t"), "--ray"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Ray is not installed" in err[0]
    assert not (tmp_path / "t").exists()


# --- crawler tune --------------------------------------------------------------------------------


def _trials(run_dir: Path) -> dict[str, dict]:
    return {r["trial"]: r for r in json.loads((run_dir / "trials.json").read_text())["trials"]}


def test_tune_trains_each_seed_and_continues_from_the_checkpoints(tmp_path, capsys):
    pytest.importorskip("stable_baselines3")
    run_dir = tmp_path / "tune"
    base = ["tune", "--seeds", "1,2", "--run-dir", str(run_dir), *TINY_FLAGS]
    assert main([*base, "--total-timesteps", "256"]) == 0
    first = _trials(run_dir)
    assert set(first) == {"seed1_lr0.0003", "seed2_lr0.0003"}
    assert all(r["num_timesteps"] >= 256 and r["resumed_from"] is None for r in first.values())
    # A larger budget continues each trial from its 256-step checkpoint.
    assert main([*base, "--total-timesteps", "512"]) == 0
    second = _trials(run_dir)
    for r in second.values():
        assert Path(r["resumed_from"]).name == "ppo_crawler_256_steps.zip"
        assert r["num_timesteps"] == 512 and r["trained_steps"] == 256
    table = (run_dir / "trials.md").read_text()
    assert "| seed1_lr0.0003 | 1 | 0.0003 | 512 | 256 |" in table
    assert "| seed2_lr0.0003 | 2 | 0.0003 | 512 | 256 |" in table
    # At its budget a trial is not trained again.
    assert main([*base, "--total-timesteps", "512"]) == 0
    assert all(r["trained_steps"] == 0 for r in _trials(run_dir).values())
    assert "2 trials in this process" in capsys.readouterr().out


def test_a_trial_whose_worker_died_resumes_from_its_checkpoint(tmp_path):
    pytest.importorskip("stable_baselines3")
    from crawler_env.rl.tune import make_trials

    trials = make_trials([5], [1e-3], tmp_path, total_timesteps=512, **TINY_TRAIN)
    [row] = run_batch(_trial_dies_after_checkpoint, trials, backend=Backend("process", 1))
    assert Path(trials[0].run_dir).with_suffix(".died").exists()  # the first worker died
    assert Path(row["resumed_from"]).name == "ppo_crawler_256_steps.zip"
    assert row["num_timesteps"] == 512 and row["trained_steps"] == 256


def test_tune_runs_a_trial_on_a_ray_head(ray_head, tmp_path):
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO

    from crawler_env.rl.tune import make_trials, tune

    trials = make_trials([3], [3e-4], tmp_path / "ray", total_timesteps=512, **TINY_TRAIN)
    [row] = tune(trials, tmp_path / "ray", backend=Backend("ray", 1, ray_head))
    assert row["trial"] == "seed3_lr0.0003" and row["num_timesteps"] >= 512
    assert "| seed3_lr0.0003 | 3 |" in (tmp_path / "ray" / "trials.md").read_text()
    # The same trial in this process trains the same weights, bit for bit.
    local = make_trials([3], [3e-4], tmp_path / "local", total_timesteps=512, **TINY_TRAIN)
    tune(local, tmp_path / "local")
    a, b = (
        PPO.load(tmp_path / d / "seed3_lr0.0003" / "model.zip", device="cpu").policy.state_dict()
        for d in ("ray", "local")
    )
    assert all(a[k].equal(b[k]) for k in a)
