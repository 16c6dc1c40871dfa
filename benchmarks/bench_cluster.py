"""Executors against each other, measured in one run (docs/benchmarks.md, docs/cluster.md).

    PYTHONPATH=. python benchmarks/bench_cluster.py [--chunks 16] [--size 4] [--steps 24]
        [--repeat 2] [--memory-episodes 10000] [--json PATH]

1. Scaling: the same chunks of short randomized episodes (`hexgait.study.experiments.probe`) run by
   `--executor local` (this process, all its threads), a 2-worker LocalCluster and a
   1-worker LocalCluster (single-threaded worker processes). Each executor is warmed up
   first (imports, numba cache, first model) and timed `--repeat` times in alternating
   rounds, best time kept; cluster start-up is reported apart. The rows must be identical
   across all three (checked). Targets: 2 workers >= 1.8x one worker, >= 0.9x local.
2. Streaming memory: `--memory-episodes` cheap episodes (2 recalls, 0.1 s settling) in chunks
   of 100 on a 2-worker LocalCluster, each chunk's rows appended to a JSON-lines file as it
   finishes; peak RSS of this process (client and scheduler) and of each worker. Target:
   the sum under 2 GB. Runs in a fresh subprocess, so the scaling part does not count.

Absolute times depend on the machine and its load; compare the ratios.
"""

from __future__ import annotations

import argparse
import json
import logging
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hexgait.config import default_config, with_overrides
from hexgait.sim.world import default_threads
from hexgait.study.engine.executors import execute, local_dashboard
from hexgait.study.experiments.probe import probe_chunks, run_probe_chunk

GB = 1024**3


def peak_rss_bytes() -> int:
    # Linux reports ru_maxrss in KiB
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def rows_of(stream) -> dict[int, tuple]:
    return {r["seed"]: (r["x"], r["y"], r["path_m"], r["fell"])
            for _chunk, rows in stream for r in rows}


def warm_worker(config_data: dict) -> int:
    """One 1-episode chunk on a worker: its imports, numba cache and first model, so that
    the timed runs measure steady work."""
    from hexgait.study.experiments.probe import ProbeChunk

    run_probe_chunk(ProbeChunk("warm", config_data, (0,)))
    return 1


def scaling(args) -> dict:
    import distributed

    config = with_overrides(default_config(), {"simulation.recall_steps": args.steps})
    chunks = probe_chunks(config, range(args.chunks * args.size), args.size)
    data = config.model_dump(mode="json")
    out: dict = {"chunks": args.chunks, "episodes_per_chunk": args.size,
                 "recall_steps": args.steps, "local_threads": default_threads()}
    clusters, clients = {}, {}
    try:
        for n in (2, 1):
            start = time.perf_counter()
            clusters[n] = distributed.LocalCluster(n_workers=n, threads_per_worker=1,
                                                   processes=True, silence_logs=logging.ERROR,
                                                   **local_dashboard(None))
            clients[n] = distributed.Client(clusters[n])
            clients[n].run(warm_worker, data)
            out[f"startup_s_{n}w"] = round(time.perf_counter() - start, 2)
        warm_worker(data)

        def cpu_seconds(name: str) -> float:
            # CPU time of the processes that run the chunks (local: this one, all threads)
            if name == "local":
                return time.process_time()
            return sum(clients[int(name[0])].run(time.process_time).values())

        times: dict[str, list[float]] = {"local": [], "2w": [], "1w": []}
        cpu: dict[str, list[float]] = {name: [] for name in times}
        results = {}
        for _ in range(args.repeat):
            for name in times:
                kwargs = ({} if name == "local" else
                          {"executor": "dask",
                           "scheduler": clusters[int(name[0])].scheduler_address})
                cpu0, start = cpu_seconds(name), time.perf_counter()
                results[name] = rows_of(execute(chunks, run_probe_chunk, **kwargs))
                times[name].append(time.perf_counter() - start)
                cpu[name].append(cpu_seconds(name) - cpu0)
        out["identical"] = results["local"] == results["2w"] == results["1w"]
        best = {name: min(t) for name, t in times.items()}
        out["seconds"] = {name: [round(x, 2) for x in t] for name, t in times.items()}
        out["cpu_seconds"] = {name: [round(x, 2) for x in t] for name, t in cpu.items()}
        # cores actually had: CPU time over wall time (2 free cores: up to 2 for 2w and
        # local, 1 for 1w); below that, other jobs took the rest
        out["cores_had"] = {name: [round(c / w, 2) for c, w in zip(cpu[name], times[name],
                                                                     strict=True)]
                            for name in times}
        out["best_s"] = {name: round(t, 2) for name, t in best.items()}
        out["2w_over_1w"] = round(best["1w"] / best["2w"], 2)
        out["2w_over_local"] = round(best["local"] / best["2w"], 2)
        out["1w_over_local"] = round(best["local"] / best["1w"], 2)
    finally:
        for client in clients.values():
            client.close()
        for cluster in clusters.values():
            cluster.close()
    return out


def worker_peak_rss() -> int:
    return peak_rss_bytes()


def memory(args) -> dict:
    import distributed

    config = with_overrides(default_config(), {"simulation.recall_steps": 2,
                                               "simulation.settle_s": 0.1})
    chunks = probe_chunks(config, range(args.memory_episodes), 100)
    rows = 0
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp, \
            distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                     silence_logs=logging.ERROR,
                                     **local_dashboard(None)) as cluster, \
            distributed.Client(cluster) as client:
        path = Path(tmp) / "episodes.jsonl"
        with path.open("w") as f:
            for _chunk, result in execute(chunks, run_probe_chunk, executor="dask",
                                          scheduler=cluster.scheduler_address):
                f.writelines(json.dumps(r) + "\n" for r in result)
                f.flush()  # on disk as it arrives: an interrupted run keeps its chunks
                rows += len(result)
        size = path.stat().st_size
        workers = client.run(worker_peak_rss)
    client_rss = peak_rss_bytes()
    total = client_rss + sum(workers.values())
    return {"episodes": args.memory_episodes, "chunks": len(chunks), "rows_written": rows,
            "file_mb": round(size / 1024**2, 2),
            "seconds": round(time.perf_counter() - start, 1),
            "peak_rss_client_mb": round(client_rss / 1024**2),
            "peak_rss_workers_mb": sorted(round(v / 1024**2) for v in workers.values()),
            "peak_rss_total_gb": round(total / GB, 3), "under_2_gb": total < 2 * GB}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--chunks", type=int, default=16)
    parser.add_argument("--size", type=int, default=4, help="episodes per chunk")
    parser.add_argument("--steps", type=int, default=24, help="recalls per episode")
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--memory-episodes", type=int, default=10_000,
                        help="0: skip the streaming-memory check")
    parser.add_argument("--part", choices=["all", "scaling", "memory"], default="all")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    report: dict = {}
    if args.part == "memory":
        print(json.dumps(memory(args)))
        return
    report["scaling"] = scaling(args)
    print(json.dumps(report["scaling"], indent=1), flush=True)
    if args.part == "all" and args.memory_episodes:
        done = subprocess.run([sys.executable, __file__, "--part", "memory",
                               "--memory-episodes", str(args.memory_episodes)],
                              capture_output=True, text=True, check=True)
        report["memory"] = json.loads(done.stdout.strip().splitlines()[-1])
        print(json.dumps(report["memory"], indent=1))
    s = report["scaling"]
    print(f"2 workers / 1 worker: {s['2w_over_1w']}x (target >= 1.8); "
          f"2 workers / local ({s['local_threads']} threads): {s['2w_over_local']}x "
          f"(target >= 0.9); rows identical: {s['identical']}")
    if "memory" in report:
        m = report["memory"]
        print(f"{m['episodes']} episodes streamed: peak RSS {m['peak_rss_total_gb']} GB "
              f"in all (target < 2)")
    if args.json:
        args.json.write_text(json.dumps(report, indent=1) + "\n")


if __name__ == "__main__":
    main()
