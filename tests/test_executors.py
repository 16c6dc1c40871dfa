"""The executors (hexgait.study.engine.executors): same numbers whichever executor, worker count
or chunk size, a killed worker's chunk retried elsewhere, and one-line errors for a missing
extra, an unreachable scheduler and mismatched workers. The tests marked `cluster` start
Dask LocalClusters (a few seconds each, three in all)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass

import cloudpickle
import pytest

from hexgait.config import default_config, with_overrides
from hexgait.study.engine import executors
from hexgait.study.engine.executors import ExecutorError, WorkerMismatch, chunk_key, execute
from hexgait.study.experiments.probe import ProbeChunk, probe_chunks, run_probe_chunk

# the toy function and chunk below travel to the workers by value: tests/ is not importable
# there
cloudpickle.register_pickle_by_value(sys.modules[__name__])

SEEDS = list(range(100, 108))


@dataclass(frozen=True)
class Toy:
    chunk_id: str
    seeds: tuple[int, ...]


def toy(chunk: Toy) -> list[float]:
    """Deterministic and cheap: a value per seed that depends on nothing else."""
    return [((s * 2654435761) % 2**32) / 2**32 for s in chunk.seeds]


def toys(n: int, size: int) -> list[Toy]:
    return [Toy(f"t{i}", tuple(range(i * size, (i + 1) * size))) for i in range(n)]


@pytest.fixture(scope="module")
def short_config():
    # 4 recalls after settling: 850 physics steps, a few hundredths of a second per episode
    return with_overrides(default_config(), {"simulation.recall_steps": 4})


@pytest.fixture(scope="module")
def reference(short_config):
    """The rows of SEEDS run locally in one batch: what every executor must reproduce."""
    (chunk,) = probe_chunks(short_config, SEEDS, len(SEEDS))
    return by_seed(run_probe_chunk(chunk))


def by_seed(rows):
    return {r["seed"]: (r["x"], r["y"], r["path_m"], r["fell"]) for r in rows}


def collect(stream):
    return by_seed([row for _chunk, rows in stream for row in rows])


@pytest.fixture(scope="module")
def cluster2():
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=":0")
    yield cluster
    cluster.close()


# ---------------------------------------------------------------------------------------------
# local, keys, arguments


def test_local_runs_in_order_and_reports_progress():
    events = []
    chunks = toys(4, 3)
    out = list(execute(chunks, toy, on_progress=events.append))
    assert [c for c, _ in out] == chunks
    assert [r for _, r in out] == [toy(c) for c in chunks]
    assert [e.kind for e in events] == ["ready", "done", "done", "done", "done"]
    assert [e.done for e in events] == [0, 1, 2, 3, 4] and {e.total for e in events} == {4}
    assert events[0].info.executor == "local" and events[0].info.dashboard is None


def test_local_executor_imports_no_dask():
    code = ("import sys\n"
            "from hexgait.study.engine.executors import execute\n"
            "print(list(execute([1, 2], abs)))\n"
            "print('DASK', [m for m in ('dask', 'distributed') if m in sys.modules])\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env=os.environ.copy()).stdout
    assert "[(1, 1), (2, 2)]" in out and "DASK []" in out


def test_local_chunk_size_changes_no_number(short_config, reference):
    for size in (1, 3):
        assert collect(execute(probe_chunks(short_config, SEEDS, size), run_probe_chunk)) \
            == reference


def test_chunk_keys_are_deterministic_and_tell_chunks_apart(short_config):
    a, b = probe_chunks(short_config, SEEDS, 4)
    again = ProbeChunk(a.chunk_id, json.loads(json.dumps(dict(a.config))), a.seeds)
    assert chunk_key(run_probe_chunk, a) == chunk_key(run_probe_chunk, again)
    assert chunk_key(run_probe_chunk, a).startswith(f"run_probe_chunk-{a.chunk_id}-")
    assert chunk_key(run_probe_chunk, a) != chunk_key(run_probe_chunk, b)
    # same id, other content (a config key swept): another key
    other = ProbeChunk(a.chunk_id, with_overrides(short_config, {"sensors.touch.on_n": 0.6})
                       .model_dump(mode="json"), a.seeds)
    assert chunk_key(run_probe_chunk, a) != chunk_key(run_probe_chunk, other)
    assert chunk_key(toy, Toy("t0", (1,))) != chunk_key(run_probe_chunk, Toy("t0", (1,)))


@pytest.mark.parametrize(("kwargs", "needle"), [
    ({"executor": "slurm"}, "--executor 'slurm'"),
    ({"scheduler": "tcp://127.0.0.1:8786"}, "--scheduler needs --executor dask"),
    ({"workers": 2}, "--workers needs --executor dask"),
    ({"executor": "dask", "workers": 0}, "--workers 0"),
    ({"executor": "dask", "timeout_s": 0}, "timeout"),
])
def test_bad_arguments_are_one_line_errors(kwargs, needle):
    with pytest.raises(ExecutorError) as caught:
        execute(toys(1, 1), toy, **kwargs)
    assert needle in str(caught.value) and "\n" not in str(caught.value)


def test_a_repeated_chunk_is_refused():
    pytest.importorskip("distributed")
    with pytest.raises(ExecutorError, match="more than once"):
        execute([Toy("a", (1,)), Toy("a", (1,))], toy, executor="dask")


def test_missing_extra_is_one_line(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # `import distributed` fails
    with pytest.raises(ExecutorError) as caught:
        execute(toys(1, 1), toy, executor="dask")
    assert str(caught.value) == executors.MISSING_EXTRA
    assert "pip install 'hexgait[cluster]'" in str(caught.value)


@pytest.mark.parametrize("via_env", [False, True])
def test_unreachable_scheduler_is_one_line_within_the_timeout(monkeypatch, via_env):
    pytest.importorskip("distributed")
    address = "tcp://127.0.0.1:1"  # nothing listens on port 1
    if via_env:
        monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", address)
    stream = execute(toys(1, 1), toy, executor="dask", scheduler=None if via_env else address,
                     timeout_s=1.0)
    start = time.monotonic()
    with pytest.raises(ExecutorError) as caught:
        next(stream)
    assert time.monotonic() - start < 15
    message = str(caught.value)
    assert address in message and "1 s" in message and "\n" not in message


def test_thread_cap(monkeypatch, short_config):
    from hexgait.reading import ConfigError
    from hexgait.sim.world import THREADS_ENV, BatchWorld, EpisodeSpec, default_threads

    monkeypatch.setenv(THREADS_ENV, "1")
    assert default_threads() == 1
    # an explicit thread count (a config's experiments.threads) is capped too
    assert BatchWorld(short_config, [EpisodeSpec(seed=1)] * 2, nthread=2).nthread == 1
    monkeypatch.setenv(THREADS_ENV, "zero")
    with pytest.raises(ConfigError, match=THREADS_ENV):
        default_threads()


def test_a_task_refuses_other_code(short_config):
    pytest.importorskip("distributed")
    (chunk,) = probe_chunks(short_config, SEEDS[:1], 1)
    wrong = {**executors.code_fingerprint(), "mujoco": "3.0.0"}
    with pytest.raises(WorkerMismatch, match=r"mujoco 4\.0\.1 \(here 3\.0\.0\)"):
        executors._in_worker(run_probe_chunk, chunk, wrong)


# ---------------------------------------------------------------------------------------------
# on clusters


@pytest.mark.cluster
def test_two_workers_give_the_same_numbers(monkeypatch, cluster2, short_config, reference):
    # the address through the standard variable, as on a real cluster
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", cluster2.scheduler_address)
    events = []
    chunks = probe_chunks(short_config, SEEDS, 2)
    got = list(execute(chunks, run_probe_chunk, executor="dask", on_progress=events.append))
    assert sorted(c.chunk_id for c, _ in got) == [c.chunk_id for c in chunks]
    assert collect(got) == reference
    info = events[0].info
    assert (info.executor, info.workers, info.threads, info.local_cluster) \
        == ("dask", 2, 1, False)
    assert info.scheduler == cluster2.scheduler_address
    assert info.dashboard == cluster2.dashboard_link and info.dashboard in info.describe()
    assert [e.done for e in events] == list(range(len(chunks) + 1))
    # the toy as well: results are whatever fn returns
    assert dict(execute(toys(5, 2), toy, executor="dask")) == {c: toy(c) for c in toys(5, 2)}


@pytest.mark.cluster
def test_mismatched_workers_are_refused(monkeypatch, cluster2):
    real = executors.code_fingerprint()
    monkeypatch.setattr(executors, "code_fingerprint", lambda: {**real, "source": "0" * 16})
    stream = execute(toys(1, 1), toy, executor="dask", scheduler=cluster2.scheduler_address)
    with pytest.raises(WorkerMismatch) as caught:
        next(stream)
    message = str(caught.value)
    assert "tcp://" in message and f"source {real['source']}" in message
    assert "\n" not in message


@pytest.mark.cluster
def test_one_worker_local_cluster_gives_the_same_numbers(short_config, reference):
    events = []
    got = execute(probe_chunks(short_config, SEEDS, 3), run_probe_chunk, executor="dask",
                  workers=1, dashboard_address=None, on_progress=events.append)
    assert collect(got) == reference
    info = events[0].info
    assert (info.workers, info.threads, info.local_cluster, info.dashboard) == (1, 1, True, None)


@pytest.mark.cluster
def test_a_worker_killed_mid_run_changes_no_number(short_config):
    distributed = pytest.importorskip("distributed")
    # longer episodes, so that a chunk is still running when its worker dies
    config = with_overrides(short_config, {"simulation.recall_steps": 24})
    seeds = list(range(12))
    (whole,) = probe_chunks(config, seeds, len(seeds))
    expected = by_seed(run_probe_chunk(whole))
    chunks = probe_chunks(config, seeds, 2)
    killed = {}
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as watcher:

        def kill_a_busy_worker(event):
            if event.kind != "done" or killed:
                return
            busy = {w: keys for w, keys in watcher.processing().items() if keys}
            if not busy:  # between two chunks: the next event
                return
            address = sorted(busy)[0]
            nanny = next(n for n in cluster.workers.values() if n.worker_address == address)
            killed.update(address=address, keys=set(busy[address]))
            os.kill(nanny.process.process.pid, signal.SIGKILL)

        got = list(execute(chunks, run_probe_chunk, executor="dask",
                           scheduler=cluster.scheduler_address, on_progress=kill_a_busy_worker))
        alive = set(watcher.scheduler_info(n_workers=-1)["workers"])
    assert killed and killed["address"] not in alive
    # the chunks the dead worker was running came back all the same, with the same numbers
    finished = {chunk_key(run_probe_chunk, c) for c, _ in got}
    assert killed["keys"] <= finished
    assert len(got) == len(chunks) and collect(got) == expected
