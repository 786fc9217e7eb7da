"""Run a batch of independent tasks in this process, on a process pool, or on Ray.

``run_batch(fn, items, backend=...)`` applies ``fn`` to every item and returns the results in the
order of ``items``. The backend changes where the work runs, never what it computes: for a
deterministic ``fn`` (same item, same result: seeds come from the item, not from a global or the
clock) the results are the same objects, bit for bit, on every backend.

* ``Backend()``: in this process, one item after the other.
* ``Backend("process", workers=N)``: a pool of N processes on this machine.
* ``Backend("ray", workers=N)``: a Ray instance started for the call on this machine (N CPUs,
  bound to 127.0.0.1, no dashboard, no usage stats) and shut down afterwards.
* ``Backend("ray", ray_address="HOST:PORT")``: an existing Ray cluster, at most
  ``workers`` tasks at once. Every node must have this package installed; functions from
  modules that no installed distribution provides (a script, a test) travel by value.

A worker that dies (killed, out of memory, a crash in native code) costs no item: what it was
running is run again, up to ``retries`` times. An exception raised by ``fn`` propagates with a
note naming the item (on Ray once the other tasks in flight have ended, ``DRAIN_TIMEOUT_S`` at
most; a pool stops its workers at once). Ctrl-C cancels what is outstanding, stops the
workers and re-raises.

Ray is an optional extra (``pip install 'telescopic-crawler[cluster]'``), imported only when a
Ray backend runs. Where the caller has connected already (``ray.init``, or ``session``), that
connection is used as it is and left open: several batches in one ``with session(backend):``
start Ray (and its workers' imports) once.
"""

from __future__ import annotations

import argparse
import collections
import concurrent.futures as cf
import contextlib
import ipaddress
import logging
import multiprocessing
import os
import signal
import socket
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

KINDS = ("local", "process", "ray")
MAX_WORKERS = 1024
MAX_RETRIES = 100
CONNECT_TIMEOUT_S = 3.0  # TCP check of --ray-address before Ray is asked to connect
INSTALL_RAY = "pip install 'telescopic-crawler[cluster]'"
_OWN_PACKAGES = ("crawler_env", "controllers")
_POLL_S = 0.25  # waits are sliced so that Ctrl-C is handled promptly
_STOP_GRACE_S = 1.0  # from SIGTERM to SIGKILL for pool workers
DRAIN_TIMEOUT_S = 60.0  # a Ray batch that failed waits this long for its tasks in flight


class WorkerLostError(RuntimeError):
    """Workers died running the same items more often than ``retries`` allows."""


@dataclass(frozen=True)
class Backend:
    """Where ``run_batch`` runs its tasks.

    Attributes:
        kind: ``"local"`` (this process), ``"process"`` (a process pool) or ``"ray"``.
        workers: processes of the pool, CPUs of the local Ray instance, or the most tasks in
            flight at once on a Ray cluster; in [1, 1024] on a cluster, [1, 32] on this
            machine, and 1 for ``"local"``.
        ray_address: ``HOST:PORT`` of an existing Ray cluster (kind ``"ray"`` only); None
            starts a local Ray instance for the call.
    """

    kind: str = "local"
    workers: int = 1
    ray_address: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"backend kind must be one of {', '.join(KINDS)}, got {self.kind!r}")
        w = self.workers
        if isinstance(w, bool) or not isinstance(w, int) or not 1 <= w <= MAX_WORKERS:
            raise ValueError(f"workers must be an integer in [1, {MAX_WORKERS}], got {w!r}")
        if self.kind != "ray" or self.ray_address is None:  # processes on this machine
            from crawler_env.common.budget import MAX_WORKERS as MAX_LOCAL

            if w > MAX_LOCAL:
                raise ValueError(
                    f"workers={w} is outside the allowed range [1, {MAX_LOCAL}] "
                    "on one machine (each worker holds its own Python, MuJoCo "
                    "and model); use --ray-address for a cluster"
                )
        if self.kind == "local" and w != 1:
            raise ValueError(
                f"the local backend runs in this process: workers must be 1, got "
                f"{w} (use kind 'process' for a pool)"
            )
        if self.ray_address is not None:
            if self.kind != "ray":
                raise ValueError(f"ray_address applies to kind 'ray' only, got kind {self.kind!r}")
            parse_address(self.ray_address)

    def describe(self) -> str:
        """One phrase for logs: where the tasks run."""
        if self.kind == "local":
            return "in this process"
        if self.kind == "process":
            return f"on a pool of {self.workers} processes"
        if self.ray_address is None:
            return f"on a local Ray instance with {self.workers} CPUs"
        return f"on the Ray cluster at {self.ray_address} (at most {self.workers} at once)"


LOCAL = Backend()  # the default: in this process


def parse_address(address: str) -> tuple[str, int]:
    """Split ``HOST:PORT`` (IPv6 as ``[HOST]:PORT``); raise ValueError naming the problem."""
    host, sep, port = str(address).strip().rpartition(":")
    host = host.strip("[]")
    if not sep or not host or not port.isdigit() or not 1 <= int(port) <= 65535:
        raise ValueError(
            f"Ray address must be HOST:PORT with a port in [1, 65535], got {address!r}"
        )
    return host, int(port)


# --- command line --------------------------------------------------------------------------------


def add_backend_arguments(parser: argparse.ArgumentParser, *, default_workers: int = 1) -> None:
    """Add ``--workers N``, ``--ray`` and ``--ray-address ADDRESS`` to ``parser``."""
    from crawler_env.common.budget import add_bounded

    add_bounded(
        parser,
        "--workers",
        type=int,
        lo=1,
        hi=MAX_WORKERS,
        default=None,
        metavar="N",
        help="parallel workers, in {range}: N > 1 runs a process pool on this "
        "machine; with --ray the CPUs of the local Ray instance, with --ray-address the "
        f"most tasks in flight at once (default {default_workers}; with --ray all cores; "
        f"with --ray-address {MAX_WORKERS})",
    )
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        "--ray",
        action="store_true",
        help="run on a local Ray instance started for this command (bound to "
        f"127.0.0.1; needs {INSTALL_RAY})",
    )
    group.add_argument(
        "--ray-address",
        default=None,
        metavar="ADDRESS",
        help="run on the existing Ray cluster at HOST:PORT (every node needs "
        "this package installed; default: no cluster)",
    )
    parser.set_defaults(_default_workers=default_workers)


def backend_from_args(args: argparse.Namespace) -> Backend:
    """The ``Backend`` selected by the flags of ``add_backend_arguments``."""
    workers = args.workers
    if workers is not None and not 1 <= workers <= MAX_WORKERS:
        raise ValueError(f"--workers must be in [1, {MAX_WORKERS}], got {workers}")
    if args.ray_address is not None:
        return Backend("ray", MAX_WORKERS if workers is None else workers, args.ray_address)
    if args.ray:
        return Backend("ray", (os.cpu_count() or 1) if workers is None else workers)
    if workers is None:
        workers = getattr(args, "_default_workers", 1)
    if isinstance(workers, int) and workers > 1:
        return Backend("process", workers)
    return Backend("local", workers)


# --- the batch -----------------------------------------------------------------------------------


def run_batch(
    fn: Callable[[Any], Any],
    items: Iterable[Any],
    *,
    backend: Backend = LOCAL,
    progress: bool | str = False,
    retries: int = 2,
    on_result: Callable[[int, Any], None] | None = None,
) -> list:
    """Apply ``fn`` to every item on ``backend``; return the results in the order of ``items``.

    Args:
        fn: a picklable top-level function of one item; deterministic (same item, same
            result) for the results to be identical across backends.
        items: the tasks, each picklable.
        backend: where to run (default: in this process).
        progress: show a tqdm bar (a string is its label).
        retries: how often an item whose worker died is run again, in [0, 100].
        on_result: called with (index, result) as each item finishes, in the order they
            finish (e.g. to keep the finished part of a sweep that is interrupted).

    Returns:
        ``[fn(item) for item in items]``.

    Raises:
        ValueError: a bad backend, Ray missing or unreachable, or a worker that cannot import
            a module the task needs (the message names the fix).
        WorkerLostError: workers died more than ``retries`` times on the same items.
        KeyboardInterrupt: re-raised once the outstanding tasks are cancelled and the workers
            stopped.
    """
    if isinstance(retries, bool) or not isinstance(retries, int) or not 0 <= retries <= MAX_RETRIES:
        raise ValueError(f"retries must be an integer in [0, {MAX_RETRIES}], got {retries!r}")
    if not isinstance(backend, Backend):
        raise ValueError(f"backend must be a Backend, got {type(backend).__name__}")
    items = list(items)
    if not items:
        return []
    if backend.kind == "ray":  # connect first: a bad address fails before any bar is drawn
        with _ray_session(backend) as ray, _progress_bar(progress, len(items), on_result) as tick:
            return _run_ray(ray, fn, items, backend, tick, retries)
    runner = _run_pool if backend.kind == "process" else _run_local
    with _progress_bar(progress, len(items), on_result) as tick:
        return runner(fn, items, backend, tick, retries)


def session(backend: Backend = LOCAL) -> contextlib.AbstractContextManager:
    """A context in which every ``run_batch`` on a Ray ``backend`` shares one connection (a
    local instance started once and stopped at the end); nothing for the other backends."""
    return _ray_session(backend) if backend.kind == "ray" else contextlib.nullcontext()


def _note_item(exc: BaseException, index: int, items: list) -> BaseException:
    text = repr(items[index])
    if len(text) > 200:
        text = text[:197] + "..."
    exc.add_note(f"run_batch: raised by item {index} of {len(items)}: {text}")
    return exc


@contextlib.contextmanager
def _progress_bar(
    progress: bool | str, total: int, on_result: Callable[[int, Any], None] | None = None
) -> Iterator[Callable[[int, Any], None]]:
    """``tick(index, result)``: one item finished (the bar moves, ``on_result`` is told)."""

    def tell(i: int, result: Any) -> None:
        if on_result is not None:
            on_result(i, result)

    bar = None
    if progress:
        try:
            from tqdm import tqdm
        except ImportError:  # tqdm comes with the rl extra; without it, no bar
            pass
        else:
            bar = tqdm(
                total=total, desc=progress if isinstance(progress, str) else "batch", unit="task"
            )

    def tick(i: int, result: Any) -> None:
        if bar is not None:
            bar.update(1)
        tell(i, result)

    try:
        yield tick
    finally:
        if bar is not None:
            bar.close()


def _run_local(fn, items, backend, tick, retries) -> list:
    out = []
    for i, item in enumerate(items):
        try:
            out.append(fn(item))
        except Exception as exc:
            _note_item(exc, i, items)
            raise
        tick(i, out[-1])
    return out


# --- process pool --------------------------------------------------------------------------------

WORKER_THREADS_ENV = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")
"""Thread counts a pool worker sets to 1 unless the caller's environment sets one of them (as
Ray does for its workers): a worker per core with a thread pool per core each oversubscribes the
cores; the policies' small MLPs ran several times slower so."""


def _init_worker(threads_env: dict[str, str]) -> None:
    """A pool worker's start: Ctrl-C left to the parent; the caller's thread counts where it
    sets any, else 1 for each (the forkserver keeps the environment it started with, so the
    caller's come as arguments)."""
    # Ctrl-C in a terminal reaches the whole process group; the parent stops the workers.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for key in WORKER_THREADS_ENV:
        os.environ.pop(key, None)
    os.environ.update(threads_env or dict.fromkeys(WORKER_THREADS_ENV, "1"))
    torch = sys.modules.get("torch")
    if torch is not None and not threads_env:
        torch.set_num_threads(1)


def worker_pool(workers: int) -> cf.ProcessPoolExecutor:
    """The process pool of ``Backend("process")``: ``workers`` forkserver processes (a clean
    interpreter each, not a fork of a threaded parent such as torch or Ray; they inherit
    sys.path, so they import the same packages as this process), Ctrl-C left to the parent,
    one thread each for torch and the BLAS unless the caller sets a thread count."""
    threads_env = {k: os.environ[k] for k in WORKER_THREADS_ENV if k in os.environ}
    return cf.ProcessPoolExecutor(
        max_workers=workers,
        mp_context=multiprocessing.get_context("forkserver"),
        initializer=_init_worker,
        initargs=(threads_env,),
    )


def _stop_pool(pool: cf.ProcessPoolExecutor) -> None:
    """Cancel what is queued and end the worker processes (SIGTERM, then SIGKILL).

    ``shutdown`` lets running tasks finish; ending them needs the pool's own process table.
    """
    procs = list((getattr(pool, "_processes", None) or {}).values())
    for p in procs:
        with contextlib.suppress(Exception):
            p.terminate()
    deadline = time.monotonic() + _STOP_GRACE_S
    for p in procs:
        with contextlib.suppress(Exception):
            p.join(max(0.0, deadline - time.monotonic()))
            if p.is_alive():
                p.kill()
                p.join(1.0)
    # The pool's manager thread notices the dead workers and, as it ends, frees the pool's
    # queues, whose semaphores unregister from the resource tracker then: a process that
    # exits before that leaves the tracker warning of a leaked semaphore after it is gone.
    manager = getattr(pool, "_executor_manager_thread", None)
    pool.shutdown(wait=False, cancel_futures=True)
    if manager is not None:
        manager.join(_STOP_GRACE_S)


def _run_pool(fn, items, backend, tick, retries) -> list:
    n = len(items)
    results: list[Any] = [None] * n
    attempts = [0] * n
    todo = collections.deque(range(n))
    empty_breaks = 0  # pools that broke before running anything (a worker that cannot start)
    while todo:
        pool = worker_pool(min(backend.workers, len(todo)))
        running: dict[cf.Future, int] = {}
        lost: list[int] = []
        broken = False
        try:
            while (todo or running) and not broken:
                while todo and len(running) < 2 * backend.workers:
                    try:
                        fut = pool.submit(fn, items[todo[0]])
                    except cf.process.BrokenProcessPool:
                        broken = True
                        break
                    running[fut] = i = todo.popleft()
                    attempts[i] += 1
                done, _ = cf.wait(running, timeout=_POLL_S, return_when=cf.FIRST_COMPLETED)
                for fut in done:
                    i = running.pop(fut)
                    try:
                        results[i] = fut.result()
                    except cf.process.BrokenProcessPool:
                        lost.append(i)
                        broken = True
                    except Exception as exc:
                        _note_item(exc, i, items)
                        raise
                    else:
                        tick(i, results[i])
            if broken:
                # A broken pool fails every future it still holds; keep what had finished.
                cf.wait(running, timeout=10.0)
                for fut, i in running.items():
                    error = fut.exception(timeout=0) if fut.done() else None
                    if fut.done() and error is None:
                        results[i] = fut.result()
                        tick(i, results[i])
                    elif error is not None and not isinstance(error, cf.process.BrokenProcessPool):
                        raise _note_item(error, i, items)
                    else:
                        lost.append(i)
                lost.sort()
                _raise_if_exhausted(lost, attempts, retries, items)
                empty_breaks = 0 if lost else empty_breaks + 1
                if empty_breaks > retries:
                    raise WorkerLostError(
                        f"the process pool broke {empty_breaks} times before "
                        "running a task: its workers cannot start"
                    )
                todo.extendleft(reversed(lost))
        except BaseException:
            _stop_pool(pool)
            raise
        if broken:
            _stop_pool(pool)
        else:
            pool.shutdown(wait=True)
    return results


def _raise_if_exhausted(lost: list[int], attempts: list[int], retries: int, items: list) -> None:
    spent = [i for i in lost if attempts[i] > retries]
    if spent:
        shown = ", ".join(f"{i} ({items[i]!r:.80})" for i in spent[:5])
        raise WorkerLostError(
            f"a worker process died {attempts[spent[0]]} times while running items {shown} "
            f"(retries={retries}): one of them kills its worker (out of memory, a crash in "
            f"native code, or a kill)"
        )


# --- Ray -----------------------------------------------------------------------------------------


def _call(fn: Callable[[Any], Any], item: Any) -> Any:
    """The Ray task: ``fn(item)`` (a top-level function of this package, found by name)."""
    return fn(item)


def _import_ray():
    try:
        import ray
    except ImportError:
        raise ValueError(f"Ray is not installed; install it with {INSTALL_RAY}") from None
    return ray


def _tcp_open(host: str, port: int, timeout_s: float) -> bool:
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            return True
    except OSError:
        return False


def _is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


@contextlib.contextmanager
def _environ(**values: str) -> Iterator[None]:
    """Set environment variables not set already; restore them afterwards."""
    added = [k for k in values if k not in os.environ]
    for k in added:
        os.environ[k] = values[k]
    try:
        yield
    finally:
        for k in added:
            os.environ.pop(k, None)


@contextlib.contextmanager
def _loopback_node(enabled: bool) -> Iterator[None]:
    """Make ``ray.init`` take 127.0.0.1 as this node's address while it runs.

    On Linux Ray replaces a loopback address by the machine's outward address (and binds its
    servers there); its single-machine mode, for macOS and Windows, keeps 127.0.0.1. That mode
    is a module constant read when Ray looks up the node's address, so it is switched for the
    call only.
    """
    if not enabled:
        yield
        return
    from ray._private import ray_constants

    saved = getattr(ray_constants, "ENABLE_RAY_CLUSTER", None)
    if saved is None:  # a Ray without that switch: its own choice of address stands
        yield
        return
    ray_constants.ENABLE_RAY_CLUSTER = False
    try:
        yield
    finally:
        ray_constants.ENABLE_RAY_CLUSTER = saved


@contextlib.contextmanager
def _ray_session(backend: Backend):
    """Connect to (or start) Ray for one batch; disconnect (or stop it) afterwards."""
    ray = _import_ray()
    if ray.is_initialized():  # the caller's own connection: use it, leave it open
        yield ray
        return
    quiet = dict(logging_level=logging.WARNING, log_to_driver=False)
    if backend.ray_address is None:
        with _environ(RAY_USAGE_STATS_ENABLED="0"), _loopback_node(True):
            ray.init(address="local", num_cpus=backend.workers, include_dashboard=False, **quiet)
    else:
        host, port = parse_address(backend.ray_address)
        if not _tcp_open(host, port, CONNECT_TIMEOUT_S):
            raise ValueError(
                f"no Ray cluster answers at {backend.ray_address} (nothing "
                f"accepts connections on port {port} within {CONNECT_TIMEOUT_S:g} "
                "s); start one with `ray start --head` or fix --ray-address"
            )
        # A head bound to loopback only is joined as a loopback node; one that also listens
        # on this machine's outward address is joined the usual way.
        loopback = _is_loopback(host) and not _tcp_open(
            ray.util.get_node_ip_address(), port, CONNECT_TIMEOUT_S
        )
        try:
            with _environ(RAY_gcs_server_port_wait_time_s="5"), _loopback_node(loopback):
                ray.init(address=f"{host}:{port}", **quiet)
        except ray.exceptions.AuthenticationError:
            raise ValueError(
                f"cannot authenticate to the Ray cluster at {backend.ray_address}: "
                "copy the head's token (`ray get-auth-token` there) to "
                "~/.ray/auth_token or to the file RAY_AUTH_TOKEN_PATH names "
                "(RAY_AUTH_MODE=disabled for a cluster without tokens)"
            ) from None
        except (ConnectionError, TimeoutError, RuntimeError) as exc:
            first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise ValueError(
                f"cannot connect to the Ray cluster at {backend.ray_address} "
                f"({first}): check the address and that the cluster is up (`ray "
                "status` on its head)"
            ) from None
    try:
        yield ray
    finally:
        ray.shutdown()


def _ships_by_value(module_name: str) -> bool:
    """Whether a function of ``module_name`` must travel by value: no installed distribution
    provides it (a script, a test module), so the workers cannot import it by name."""
    import importlib.metadata

    top = module_name.partition(".")[0]
    if top in _OWN_PACKAGES:
        return False
    if module_name == "__main__":
        return True
    return top not in importlib.metadata.packages_distributions()


def _module_not_found(exc: BaseException) -> ModuleNotFoundError | None:
    """The ModuleNotFoundError a task failed with, raised by ``fn`` or by Ray unpickling the
    task's code or arguments (a RaySystemError holding it)."""
    if isinstance(exc, ModuleNotFoundError):
        return exc
    inner = getattr(exc, "client_exc", None)
    return inner if isinstance(inner, ModuleNotFoundError) else None


def _missing_module_error(exc: ModuleNotFoundError, address: str | None) -> ValueError:
    name = exc.name or str(exc)
    where = f"the Ray cluster at {address}" if address else "the local Ray instance"
    if name.partition(".")[0] in _OWN_PACKAGES:
        fix = (
            "install telescopic-crawler, the same version as here, on every node "
            "(pip install -e '.[cluster]' from the repository)"
        )
    else:
        fix = f"install the package providing {name!r} on every node"
    return ValueError(f"a worker of {where} cannot import {name!r}: {fix}")


def _run_ray(ray, fn, items, backend, tick, retries) -> list:
    from ray import cloudpickle

    module = sys.modules.get(getattr(fn, "__module__", "") or "")
    by_value = module is not None and _ships_by_value(module.__name__)
    if by_value:
        cloudpickle.register_pickle_by_value(module)
    try:
        return _ray_loop(ray, fn, items, backend, tick, retries)
    finally:
        if by_value:
            cloudpickle.unregister_pickle_by_value(module)


def _ray_loop(ray, fn, items, backend, tick, retries) -> list:
    lost_errors = (
        ray.exceptions.WorkerCrashedError,
        ray.exceptions.NodeDiedError,
        ray.exceptions.LocalRayletDiedError,
        ray.exceptions.ObjectLostError,
        ray.exceptions.OutOfMemoryError,
    )
    task = ray.remote(num_cpus=1, max_retries=retries, retry_exceptions=False)(_call)
    fn_ref = ray.put(fn)
    n = len(items)
    results: list[Any] = [None] * n
    pending: dict[Any, int] = {}
    next_i = 0
    try:
        while next_i < n or pending:
            while next_i < n and len(pending) < backend.workers:
                pending[task.remote(fn_ref, items[next_i])] = next_i
                next_i += 1
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=_POLL_S)
            for ref in ready:
                i = pending.pop(ref)
                try:
                    results[i] = ray.get(ref)
                except (ray.exceptions.RayTaskError, ray.exceptions.RaySystemError) as err:
                    cause = getattr(err, "cause", None)
                    cause = cause if isinstance(cause, BaseException) else err
                    missing = _module_not_found(cause)
                    if missing is not None:
                        raise _missing_module_error(missing, backend.ray_address) from None
                    raise _note_item(cause, i, items) from err
                except lost_errors as err:
                    raise WorkerLostError(
                        f"item {i} ({items[i]!r:.80}) was lost {retries + 1} times: "
                        f"{type(err).__name__}: {str(err).splitlines()[0]}"
                    ) from err
                tick(i, results[i])
    except Exception:
        # A task raised (or was lost): the others in flight run to their end before the
        # error propagates. Force-cancelling a task whose reply is already on its way aborts
        # this process inside Ray ("Tried to complete task that was not pending", Ray 2.61:
        # 1 batch in about 35 of tests/test_batch.py).
        _drain(ray, list(pending))
        raise
    except BaseException:  # Ctrl-C: stop now
        for ref in pending:
            with contextlib.suppress(Exception):
                ray.cancel(ref, force=True)
        raise
    return results


def _drain(ray, refs: list, timeout_s: float = DRAIN_TIMEOUT_S) -> None:
    """Wait for ``refs`` to finish (their results and errors dropped), ``timeout_s`` at most;
    force-cancel what is still running then."""
    deadline = time.monotonic() + timeout_s
    while refs and time.monotonic() < deadline:
        _, refs = ray.wait(refs, num_returns=len(refs), timeout=_POLL_S)
    for ref in refs:
        with contextlib.suppress(Exception):
            ray.cancel(ref, force=True)
