"""Run many independent tasks (sweep points, sensitivity samples) and hand back each
outcome as it finishes: local worker processes by default, a dask.distributed
cluster when given its scheduler address.

`run_tasks(fn, tasks, ...)` calls `fn(arg)` for each `(key, arg)` in `tasks` in
other processes and calls `on_done(TaskOutcome)` in this process as each one ends,
so a caller can store results as they come (an interrupted run keeps them). `fn`
must be importable by the workers (a module-level function) and `arg` picklable.

- Local: a `concurrent.futures.ProcessPoolExecutor` of `workers` processes, forked
  where the platform can (Linux: a worker inherits the imported modules and the
  compiled numba kernels, so it starts in milliseconds, where a spawned one
  re-imports everything: ~5 s idle, ~15 s on the shared 2-core machine), spawned
  elsewhere. A worker that dies
  (killed, out of memory) breaks the pool: the pool is rebuilt and every task that
  had not finished is run again, up to `retries` more times; after that it is
  reported failed and the others go on.
- dask.distributed (`scheduler="tcp://HOST:PORT"`): the same tasks as futures; the
  scheduler reruns a task whose worker died (its `allowed-failures`), `retries`
  reruns a task that raised. An unreachable scheduler raises ExecutorError after
  `connect_timeout_s`.

A task that raises is reported with `ok=False` and the error text (after its retries);
results do not depend on where a task ran.
"""
from __future__ import annotations

import re
import time
from dataclasses import dataclass

from controllers.errors import ConfigError

SCHEDULER = re.compile(r"^(tcp|tls|inproc|ucx)://[^\s:/]+(:\d{1,5})?$")


class ExecutorError(ConfigError):
    """Bad executor input or an unreachable cluster (names the CLI flag)."""


@dataclass
class TaskOutcome:
    key: object
    ok: bool
    value: object = None
    error: str = ""
    attempts: int = 1
    where: str = "local"


def check_scheduler(address: str) -> str:
    if not isinstance(address, str) or not SCHEDULER.match(address):
        raise ExecutorError("--scheduler", address, "tcp://HOST:PORT (a dask.distributed "
                            "scheduler address)")
    return address


def check_reachable(address: str, timeout_s: float = 5.0) -> str:
    """A TCP connection to the scheduler's host and port within `timeout_s`, before any
    work starts (so a sweep with an unreachable cluster fails in seconds, having
    written nothing); ExecutorError naming --scheduler otherwise. Other protocols
    (inproc, tls, ucx) are left to the client's own connection timeout."""
    import socket
    check_scheduler(address)
    proto, rest = address.split("://", 1)
    if proto != "tcp":
        return address
    host, _, port = rest.partition(":")
    t0 = time.perf_counter()
    try:
        with socket.create_connection((host, int(port or 8786)), timeout=timeout_s):
            pass
    except OSError as exc:
        raise ExecutorError("--scheduler", address, f"a reachable dask scheduler (no answer "
                            f"in {time.perf_counter() - t0:.1f} s: {exc})") from None
    return address


def check_workers(workers) -> int:
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= 256:
        raise ExecutorError("--workers", workers, "an integer from 1 to 256")
    return workers


def check_placement(scheduler, workers, default_workers: int) -> int:
    """The `--scheduler` / `--workers` pair of a front-end: a valid scheduler address
    takes no worker count (the cluster's workers run the tasks); otherwise the local
    worker count (`default_workers` when not given). Returns the local worker count."""
    if scheduler is not None:
        check_scheduler(scheduler)
        if workers is not None:
            raise ExecutorError("--workers", workers, "no value with --scheduler (the "
                                "cluster's workers run the points)")
    return check_workers(default_workers if workers is None else workers)


def run_tasks(fn, tasks, workers: int = 2, scheduler: str | None = None, retries: int = 1,
              on_done=None, connect_timeout_s: float = 5.0) -> list[TaskOutcome]:
    """Run `fn(arg)` for every (key, arg) in `tasks`; outcomes in completion order."""
    tasks = list(tasks)
    outcomes: list[TaskOutcome] = []

    def done(o: TaskOutcome) -> None:
        outcomes.append(o)
        if on_done is not None:
            on_done(o)

    if not tasks:
        return outcomes
    if scheduler is not None:
        _run_dask(fn, tasks, check_scheduler(scheduler), retries, done, connect_timeout_s)
    else:
        _run_local(fn, tasks, check_workers(workers), retries, done)
    return outcomes


def _run_local(fn, tasks, workers: int, retries: int, done) -> None:
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    attempts = {key: 0 for key, _ in tasks}
    pending = list(tasks)
    ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
    while pending:
        pool = ProcessPoolExecutor(max_workers=min(workers, len(pending)), mp_context=ctx,
                                   initializer=_worker_init)
        futs = {}
        try:
            for key, arg in pending:
                attempts[key] += 1
                futs[pool.submit(fn, arg)] = (key, arg)
            pending = []
            broken = False
            remaining = set(futs)
            while remaining:
                finished, remaining = wait(remaining, return_when=FIRST_COMPLETED)
                for f in finished:
                    key, arg = futs[f]
                    try:
                        done(TaskOutcome(key, True, f.result(), attempts=attempts[key]))
                    except BrokenProcessPool:
                        broken = True
                        if attempts[key] <= retries:
                            pending.append((key, arg))
                        else:
                            done(TaskOutcome(key, False, error="worker process died",
                                             attempts=attempts[key]))
                    except Exception as exc:  # the task raised: its own failure
                        if attempts[key] <= retries:
                            pending.append((key, arg))
                        else:
                            done(TaskOutcome(key, False, error=f"{type(exc).__name__}: {exc}",
                                             attempts=attempts[key]))
                if broken:
                    # every unfinished future of a broken pool fails; rerun them in a new pool
                    for f in remaining:
                        key, arg = futs[f]
                        if attempts[key] <= retries:
                            pending.append((key, arg))
                        else:
                            done(TaskOutcome(key, False, error="worker process died",
                                             attempts=attempts[key]))
                    remaining = set()
        except KeyboardInterrupt:
            # Ctrl-C / SIGTERM: a running task's result is lost either way, so its worker
            # stops now instead of finishing a run that may take minutes (an SPH ramp)
            for proc in list((getattr(pool, "_processes", None) or {}).values()):
                proc.terminate()
            raise
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


def _worker_init() -> None:
    """Workers leave Ctrl-C to the parent (which stops the run and keeps the results),
    so an interrupt prints no traceback from them; SIGTERM ends a worker at once (a
    forked worker would otherwise inherit the parent's SIGTERM-as-interrupt handler,
    and the pool would take that interrupt for the task's own failure and go on)."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _run_dask(fn, tasks, address: str, retries: int, done, timeout_s: float) -> None:
    from distributed import Client, as_completed

    t0 = time.perf_counter()
    try:
        client = Client(address, timeout=timeout_s, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise ExecutorError("--scheduler", address, f"a reachable dask scheduler (no answer "
                            f"in {time.perf_counter() - t0:.1f} s: {exc})") from None
    try:
        futs = {client.submit(fn, arg, key=f"vivo-bench-{key}-{time.time_ns()}", pure=False,
                              retries=retries): key for key, arg in tasks}
        for f in as_completed(list(futs), loop=client.loop):
            key = futs[f]
            try:
                done(TaskOutcome(key, True, f.result(), where=address))
            except Exception as exc:  # raised in the task, or its worker died too often
                done(TaskOutcome(key, False, error=f"{type(exc).__name__}: {exc}",
                                 attempts=retries + 1, where=address))
    finally:
        client.close()
