"""Where a sweep's chunks of episodes run, with the same numbers wherever that is
(docs/cluster.md).

`execute(chunks, fn, executor=...)` yields `(chunk, fn(chunk))` as each chunk finishes:

- "local" (the default): in this process, one chunk after another, in order; `fn` runs the
  mujoco.batch lockstep on this machine's threads. Dask is not imported.
- "dask": on a Dask cluster, the scheduler at `scheduler` (else DASK_SCHEDULER_ADDRESS or
  dask's `scheduler-address` config), or without an address a LocalCluster of `workers`
  single-threaded worker processes. Each chunk is one task under a key derived from the
  chunk (its id and a digest of its content), retried up to 3 times when it fails; a chunk
  whose worker dies is rescheduled on another worker by Dask itself. Results come back
  with `as_completed`, so the caller can write each to the run folder at once and resume
  an interrupted sweep from the finished chunk ids.

A chunk is plain picklable data (a config mapping and seeds, never MuJoCo objects) and its
result plain rows, so only those travel. A chunk's numbers depend only on the chunk: the
batched engine gives an episode the same numbers in any batch and on any thread count
(tests/test_batch.py), and every worker must run the same code: `code_fingerprint()` is
compared on every worker before and inside every task, and a mismatch is refused.

Inside a worker the batch physics runs on 1 thread (HEXGAIT_THREADS=1, unless the worker's
environment sets it): a worker is one of many processes on its machine, and more threads
each would oversubscribe the cores. hexgait's numba kernels are serial (no thread pool), and
the Dask nanny already starts workers with OMP/MKL/OPENBLAS_NUM_THREADS=1.

Failures the user can fix (the `cluster` extra missing, a scheduler that cannot be reached
in time, mismatched workers, a chunk whose workers keep dying) raise `ExecutorError`, one
line, which the CLI prints and exits non-zero on. `distributed` is imported only inside
functions, so importing this module (and `hexgait --help`) stays light."""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import json
import logging
import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import CancelledError
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from hexgait.runs import RunInterrupted

EXECUTORS = ("local", "dask")
MISSING_EXTRA = ("--executor dask needs `pip install 'hexgait[cluster]'` "
                 "(the distributed package is not installed)")
#: Seconds to reach the scheduler, and for a scheduler to have a worker.
DEFAULT_TIMEOUT_S = 30.0
#: Extra tries of a chunk whose function raised (a lost worker is Dask's own
#: `distributed.scheduler.allowed-failures`, 3 by default).
RETRIES = 3
#: The Dask convention; a busy port makes Dask pick another.
DEFAULT_DASHBOARD = ":8787"


class ExecutorError(RuntimeError):
    """A problem with where the chunks run, in one line for the CLI."""


class ExecutorLost(ExecutorError, RunInterrupted):
    """The cluster went away mid-run (the scheduler died or stopped answering, a chunk was
    cancelled): the run stops as an interruption (INCOMPLETE) and can be resumed."""


class WorkerMismatch(ExecutorError):
    """A worker runs other code (hexgait, mujoco, numba or numpy) than this process."""


@dataclass(frozen=True)
class ExecutorInfo:
    """Where the chunks run."""

    executor: Literal["local", "dask"]
    workers: int  # processes running chunks (local: this one)
    threads: int  # batch-physics threads per process
    scheduler: str | None = None
    dashboard: str | None = None  # the Dask dashboard's address, when there is one
    local_cluster: bool = False

    def describe(self) -> str:
        if self.executor == "local":
            return f"local: this process, {self.threads} thread(s)"
        where = "a LocalCluster" if self.local_cluster else "the Dask scheduler"
        text = (f"dask: {self.workers} worker(s) of {where} at {self.scheduler}, "
                f"{self.threads} thread(s) each")
        return text + (f"; dashboard {self.dashboard}" if self.dashboard else "")


@dataclass(frozen=True)
class ExecutorEvent:
    """What `on_progress` is told: "ready" once, before the first chunk ends (with the
    dashboard address, when there is one), then "done" as each chunk finishes."""

    kind: Literal["ready", "done"]
    info: ExecutorInfo
    done: int  # chunks finished so far
    total: int
    chunk: Any = None


def execute(chunks: Iterable[Any], fn: Callable[[Any], Any], *,
            executor: str = "local", scheduler: str | None = None,
            workers: int | None = None,
            on_progress: Callable[[ExecutorEvent], None] | None = None,
            timeout_s: float = DEFAULT_TIMEOUT_S,
            dashboard_address: str | None = DEFAULT_DASHBOARD) -> Iterator[tuple[Any, Any]]:
    """(chunk, fn(chunk)) for every chunk, as each finishes (local: in order). The
    arguments are checked and `distributed` imported now; the cluster is reached on the
    first `next()`. Closing the iterator early cancels what is left and closes a
    LocalCluster it started. `fn` and the chunks must be importable by the workers (module
    functions and dataclasses of hexgait, installed on every worker)."""
    if executor not in EXECUTORS:
        raise ExecutorError(f"--executor {executor!r}: expected one of {', '.join(EXECUTORS)}")
    if workers is not None and workers < 1:
        raise ExecutorError(f"--workers {workers}: need at least 1")
    if not timeout_s > 0:
        raise ExecutorError(f"timeout {timeout_s}: need a positive number of seconds")
    chunks = list(chunks)
    if executor == "local":
        if scheduler is not None:
            raise ExecutorError("--scheduler needs --executor dask")
        if workers is not None:
            raise ExecutorError("--workers needs --executor dask")
        return _run_local(chunks, fn, on_progress)
    distributed = import_distributed()
    keys = [chunk_key(fn, c) for c in chunks]
    if len(set(keys)) != len(keys):
        repeated = sorted({k for k in keys if keys.count(k) > 1})
        raise ExecutorError(f"the same chunk appears more than once: {repeated[0]}")
    return _run_dask(distributed, chunks, keys, fn, scheduler_address(scheduler), workers,
                     on_progress, timeout_s, dashboard_address)


def bind(executor: str = "local", *, scheduler: str | None = None, workers: int | None = None,
         timeout_s: float | None = None, echo: Callable[[str], None] | None = None
         ) -> Callable[[Iterable[Any], Callable[[Any], Any]], Iterator[tuple[Any, Any]]]:
    """`execute` with these settings as a `(chunks, fn)` executor for the grid engine
    (`study.grid.run_grid`), telling `echo` where the chunks run (and the Dask dashboard).
    The arguments (and the `cluster` extra, for dask) are checked now, before a run folder
    exists."""
    timeout_s = timeout_s or DEFAULT_TIMEOUT_S
    execute([], lambda chunk: None, executor=executor, scheduler=scheduler, workers=workers,
            timeout_s=timeout_s)  # checks only: no chunk, nothing runs

    def on_progress(event: ExecutorEvent) -> None:
        if event.kind == "ready" and echo is not None:
            echo(event.info.describe())

    def run(chunks: Iterable[Any], fn: Callable[[Any], Any]) -> Iterator[tuple[Any, Any]]:
        return execute(chunks, fn, executor=executor, scheduler=scheduler, workers=workers,
                       on_progress=on_progress, timeout_s=timeout_s)

    return run


@contextlib.contextmanager
def session(executor: str = "local", *, scheduler: str | None = None,
            workers: int | None = None, timeout_s: float | None = None) -> Iterator[str | None]:
    """The scheduler address for a series of `execute` calls (an experiment that plans its
    chunks batch by batch, as `hexgait learn search` does a generation at a time): with
    --executor dask and no address, one LocalCluster of `workers` single-threaded worker
    processes for all of them, started here and closed on leaving, instead of one per call;
    otherwise `scheduler` as given. The arguments are checked first (`bind`)."""
    bind(executor, scheduler=scheduler, workers=workers, timeout_s=timeout_s)
    if executor != "dask" or scheduler_address(scheduler) is not None:
        yield scheduler
        return
    distributed = import_distributed()
    from hexgait.sim.world import default_threads

    cluster = distributed.LocalCluster(
        n_workers=workers or default_threads(), threads_per_worker=1, processes=True,
        silence_logs=logging.ERROR, **local_dashboard(None))
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close()


def import_distributed():
    """The distributed module, or ExecutorError naming the extra to install."""
    try:
        import distributed
    except ImportError:
        raise ExecutorError(MISSING_EXTRA) from None
    return distributed


def scheduler_address(given: str | None) -> str | None:
    """The scheduler to use: `given`, else DASK_SCHEDULER_ADDRESS, else dask's
    `scheduler-address` config (e.g. ~/.config/dask/*.yaml); None: start a LocalCluster."""
    if given:
        return given
    if os.environ.get("DASK_SCHEDULER_ADDRESS"):
        # read here: dask's config reads the environment only when dask is first imported
        return os.environ["DASK_SCHEDULER_ADDRESS"]
    import dask

    return dask.config.get("scheduler-address", None) or None


def chunk_key(fn: Callable[[Any], Any], chunk: Any) -> str:
    """The chunk's Dask key: the function, the chunk's id and a digest of its content. The
    same chunk always gets the same key, and two sweeps sharing a scheduler only share a
    key when they would compute the same thing."""
    if dataclasses.is_dataclass(chunk) and not isinstance(chunk, type):
        content = json.dumps(dataclasses.asdict(chunk), sort_keys=True, default=repr)
    else:
        content = repr(chunk)
    name = f"{getattr(fn, '__module__', '')}.{getattr(fn, '__qualname__', repr(fn))}"
    digest = hashlib.sha256(f"{name}\n{content}".encode()).hexdigest()[:16]
    ident = getattr(chunk, "chunk_id", getattr(chunk, "id", None))
    label = getattr(fn, "__name__", "chunk")
    return f"{label}-{ident}-{digest}" if ident is not None else f"{label}-{digest}"


# ---------------------------------------------------------------------------------------------
# local


def _run_local(chunks: list[Any], fn: Callable[[Any], Any],
               on_progress: Callable[[ExecutorEvent], None] | None
               ) -> Iterator[tuple[Any, Any]]:
    from hexgait.sim.world import default_threads

    info = ExecutorInfo("local", workers=1, threads=default_threads())
    if on_progress is not None:
        on_progress(ExecutorEvent("ready", info, 0, len(chunks)))
    for done, chunk in enumerate(chunks, start=1):
        result = fn(chunk)
        if on_progress is not None:
            on_progress(ExecutorEvent("done", info, done, len(chunks), chunk))
        yield chunk, result


# ---------------------------------------------------------------------------------------------
# dask


def _run_dask(distributed, chunks: list[Any], keys: list[str], fn: Callable[[Any], Any],
              address: str | None, workers: int | None,
              on_progress: Callable[[ExecutorEvent], None] | None, timeout_s: float,
              dashboard_address: str | None) -> Iterator[tuple[Any, Any]]:
    cluster = client = None
    pending: dict[Any, Any] = {}
    try:
        if address is None:
            from hexgait.sim.world import default_threads

            cluster = distributed.LocalCluster(
                n_workers=workers or default_threads(), threads_per_worker=1, processes=True,
                silence_logs=logging.ERROR, **local_dashboard(dashboard_address))
            client = distributed.Client(cluster, timeout=timeout_s)
        else:
            client = _within(timeout_s, f"the Dask scheduler at {address}: no answer to the "
                             "handshake", _connect, distributed, address, timeout_s)
            try:
                _within(timeout_s, f"the Dask scheduler at {address}: no worker",
                        client.wait_for_workers, 1, timeout=timeout_s)
            except (TimeoutError, OSError):
                raise ExecutorError(f"the Dask scheduler at {address} has no worker after "
                                    f"{timeout_s:g} s") from None
        expected = code_fingerprint()
        where = address or "the LocalCluster"
        _within(timeout_s, f"{where}: the workers did not answer", check_workers, client,
                expected)
        # a LocalCluster asked for none still serves /health on some port: no dashboard
        info = _within(timeout_s, f"{where}: the workers did not answer", _info, client,
                       cluster is not None, cluster is None or dashboard_address is not None)
        if on_progress is not None:
            on_progress(ExecutorEvent("ready", info, 0, len(chunks)))
        for chunk, key in zip(chunks, keys, strict=True):
            future = client.submit(_in_worker, fn, chunk, expected, key=key,
                                   retries=RETRIES, pure=False)
            pending[future] = chunk
        done = 0
        # this client's loop: as_completed would take the default client's, another one
        # when the process has several clients
        for future in _as_completed(distributed, client, list(pending), timeout_s, where):
            chunk = pending.pop(future)
            try:
                result = future.result()
            except distributed.KilledWorker as exc:
                raise ExecutorError(f"chunk {getattr(chunk, 'chunk_id', future.key)}: its "
                                    f"workers died each time they ran it ({exc}); see the "
                                    "worker logs") from None
            except CancelledError:
                raise ExecutorLost(f"{where}: chunk {getattr(chunk, 'id', future.key)} was "
                                   "cancelled (the scheduler went away?); the finished chunks "
                                   "are recorded: resume with --resume RUN_DIR") from None
            future.release()  # the worker may drop the result now: memory stays flat
            done += 1
            if on_progress is not None:
                on_progress(ExecutorEvent("done", info, done, len(chunks), chunk))
            yield chunk, result
    finally:
        if client is not None:
            if pending:
                client.cancel(list(pending))
            client.close()
        if cluster is not None:
            cluster.close()


def _within(seconds: float, what: str, fn: Callable[..., Any], *args: Any, **kwargs: Any
            ) -> Any:
    """fn(*args, **kwargs), or ExecutorError when it has not returned within `seconds`: a
    peer that accepts a connection and never answers must not hang the run. (The call goes
    on in a daemon thread; it cannot be cancelled, only left behind.)"""
    import threading

    out: dict[str, Any] = {}

    def call() -> None:
        try:
            out["value"] = fn(*args, **kwargs)
        except BaseException as exc:  # handed to the caller's thread below
            out["error"] = exc

    thread = threading.Thread(target=call, name="hexgait-deadline", daemon=True)
    thread.start()
    thread.join(seconds + 1.0)  # the call's own timeout first, when it has one
    if thread.is_alive():
        raise ExecutorError(f"{what} within {seconds:g} s (--timeout)")
    if "error" in out:
        raise out["error"]
    return out.get("value")


def _as_completed(distributed, client, futures: list[Any], timeout_s: float, where: str
                  ) -> Iterator[Any]:
    """The futures as they finish; ExecutorLost when the client has been cut off from the
    scheduler for longer than `timeout_s` (a chunk may run for hours; a silent scheduler
    may not stop the run for longer than the timeout)."""
    import time

    done = distributed.as_completed(futures, loop=client.loop)
    cut_since = None
    while not done.is_empty():
        if done.has_ready():
            yield next(done)
            continue
        if client.status == "running":
            cut_since = None
        else:
            cut_since = cut_since if cut_since is not None else time.monotonic()
            if time.monotonic() - cut_since > timeout_s:
                raise ExecutorLost(f"{where}: cut off from the scheduler for over {timeout_s:g}"
                                   " s (--timeout); the finished chunks are recorded: resume "
                                   "with --resume RUN_DIR")
        time.sleep(0.05)


def local_dashboard(address: str | None) -> dict[str, Any]:
    """LocalCluster arguments for a dashboard at `address`, or none. The scheduler serves
    HTTP (/health) even without a dashboard, on 8787 by default: on a free port then, so a
    busy 8787 is no warning."""
    if address is not None:
        return {"dashboard_address": address}
    return {"dashboard_address": ":0", "scheduler_kwargs": {"dashboard": False}}


def _connect(distributed, address: str, timeout_s: float):
    try:
        return distributed.Client(address, timeout=timeout_s)
    except (OSError, TimeoutError):
        raise ExecutorError(f"cannot reach the Dask scheduler at {address} within "
                            f"{timeout_s:g} s") from None
    except (ValueError, TypeError) as exc:
        raise ExecutorError(f"--scheduler {address!r}: not a Dask scheduler address "
                            f"({_first_line(exc)})") from None


def _info(client, local_cluster: bool, dashboard: bool) -> ExecutorInfo:
    workers = client.scheduler_info(n_workers=-1)["workers"]
    threads = client.run(_worker_threads)
    link = None
    if dashboard and "dashboard" in client.scheduler_info(n_workers=0).get("services", {}):
        link = client.dashboard_link
    return ExecutorInfo("dask", workers=len(workers), threads=max(threads.values(), default=1),
                        scheduler=client.scheduler.address, dashboard=link,
                        local_cluster=local_cluster)


def _worker_threads() -> int:
    _limit_threads()
    from hexgait.sim.world import default_threads

    return default_threads()


def check_workers(client, expected: dict[str, str]) -> None:
    """WorkerMismatch naming the first worker whose `code_fingerprint()` differs from
    `expected`, or ExecutorError if a worker cannot import hexgait at all."""
    try:
        found = client.run(_worker_fingerprint)
    except ImportError as exc:
        raise ExecutorError(f"a Dask worker cannot import hexgait ({_first_line(exc)}): "
                            "install the same hexgait on every worker") from None
    for address, fingerprint in sorted(found.items()):
        _compare(address, fingerprint, expected)


def _compare(address: str, found: dict[str, str], expected: dict[str, str]) -> None:
    if found != expected:
        diff = ", ".join(f"{k} {found.get(k)} (here {expected.get(k)})"
                         for k in sorted(set(found) | set(expected))
                         if found.get(k) != expected.get(k))
        raise WorkerMismatch(f"Dask worker {address} runs other code: {diff}; install the "
                             "same hexgait, mujoco, numba and numpy on every worker")


def _limit_threads() -> None:
    from hexgait.reading import THREADS_ENV

    os.environ.setdefault(THREADS_ENV, "1")


def _worker_fingerprint() -> dict[str, str]:
    # looked up at call time, in the worker's own module
    return code_fingerprint()


def _in_worker(fn: Callable[[Any], Any], chunk: Any, expected: dict[str, str]) -> Any:
    """One chunk on a Dask worker: 1 physics thread, the same code as the client (checked
    here too, for workers that joined after the start), then `fn(chunk)`."""
    _limit_threads()
    from distributed import get_worker

    try:
        address = get_worker().address
    except ValueError:  # not inside a worker (a test calling this directly)
        address = "?"
    _compare(address, code_fingerprint(), expected)
    return fn(chunk)


@functools.cache
def code_fingerprint() -> dict[str, str]:
    """What a chunk's numbers depend on besides the chunk: the hexgait version and a digest
    of its source, data and MuJoCo model files, and the versions of mujoco, numba and numpy
    (the two pinned ones change numbers between releases)."""
    from importlib.metadata import PackageNotFoundError, version

    import hexgait
    from hexgait.sim.model import model_dir

    package = Path(hexgait.__file__).resolve().parent
    files = sorted(p for p in [*package.rglob("*.py"), *(package / "data").rglob("*")]
                   if p.is_file() and "__pycache__" not in p.parts)
    digest = hashlib.sha256()
    for path in files:
        digest.update(path.relative_to(package).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    models = model_dir()
    for path in sorted(models.glob("*.xml")):
        digest.update(f"models/{path.name}".encode() + b"\0" + path.read_bytes() + b"\0")
    out = {"hexgait": hexgait.__version__, "source": digest.hexdigest()[:16]}
    for name in ("mujoco", "numba", "numpy"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:  # pragma: no cover - the dependencies are installed
            out[name] = "missing"
    return out


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__
