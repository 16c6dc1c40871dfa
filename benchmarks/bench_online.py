"""Learning on line: the cost of adding one pattern by Greville's update (hexgait.gait.online)
against relearning the memory from scratch (associatron.learn_orthogonal, the batch SVD),
measured in the same run.

For each N a memory of P = N // 2 random ternary patterns is built; one more (independent)
pattern is then added, by `online.add_pattern` (the public API, input validation included),
by the bare update (r = x - M x projected twice, M + r r^T / r^T r, re-symmetrised: what is
left without the validation) and by `learn_orthogonal` of all P + 1 patterns. The results
are checked to agree to 1e-12 before timing. A second row per N builds the whole memory of
N - 1 patterns one by one (`online.learn_one_by_one`) against one batch learn of them. Each
measurement repeats calls for at least ``--min-time`` seconds; the best of ``--repeat`` runs
is reported. The load average is recorded: the machine is shared.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_online.py [--repeat 5] [--min-time 0.2]
        [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

try:
    from hexgait.gait import associatron, online
except ImportError:  # running from a source checkout without installing the package
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from hexgait.gait import associatron, online

SIZES = (24, 64, 114, 128)
TARGET_MS = 1.0  # per added pattern, N <= 128


def bare_update(M: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The update without validation or refusals (x assumed new)."""
    xf = x.astype(np.float64)
    r = xf - M @ xf
    r -= M @ r
    out = M + np.outer(r, r) / (r @ r)
    return 0.5 * (out + out.T)


def patterns(n: int, p: int, seed: int) -> np.ndarray:
    """p linearly independent random ternary patterns of length n (+-1 with 10 % zeros)."""
    rng = np.random.default_rng(seed)
    while True:
        X = rng.choice(np.array([-1, 1], np.int8), (p, n))
        X[rng.random(X.shape) < 0.1] = 0
        if np.linalg.matrix_rank(X.astype(float)) == p:
            return X


def best_seconds(fn: Callable[[], object], repeat: int, min_time: float) -> float:
    """Best seconds per call over ``repeat`` runs; each run loops ``fn`` >= min_time s."""
    best = float("inf")
    for _ in range(repeat):
        calls = 0
        t0 = time.perf_counter()
        while True:
            fn()
            calls += 1
            elapsed = time.perf_counter() - t0
            if elapsed >= min_time:
                break
        best = min(best, elapsed / calls)
    return best


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs per measurement (best kept)")
    ap.add_argument("--min-time", type=float, default=0.2, help="seconds per run")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", type=Path, default=None, metavar="PATH", help="write results")
    args = ap.parse_args(argv)
    if args.repeat < 1 or args.min_time <= 0:
        ap.error("--repeat must be >= 1 and --min-time > 0")
    load_before = Path("/proc/loadavg").read_text().split()[:3]

    rows = []
    for n in SIZES:
        X = patterns(n, n - 1, args.seed + n)
        p = n // 2
        M = associatron.learn_orthogonal(X[:p])
        x = X[p]
        batch = associatron.learn_orthogonal(X[: p + 1])
        added = online.add_pattern(M, x)
        assert np.abs(added - batch).max() <= 1e-12, "online and batch memories disagree"
        assert np.abs(bare_update(M, x) - batch).max() <= 1e-12
        t_online = best_seconds(lambda M=M, x=x: online.add_pattern(M, x), args.repeat,
                                args.min_time)
        t_bare = best_seconds(lambda M=M, x=x: bare_update(M, x), args.repeat, args.min_time)
        t_batch = best_seconds(lambda X=X, p=p: associatron.learn_orthogonal(X[: p + 1]),
                               args.repeat, args.min_time)
        whole, outcome = online.learn_one_by_one(X)
        assert len(outcome.added) == n - 1
        assert np.abs(whole - associatron.learn_orthogonal(X)).max() <= 1e-12
        t_whole = best_seconds(lambda X=X: online.learn_one_by_one(X), args.repeat,
                               args.min_time)
        t_whole_batch = best_seconds(lambda X=X: associatron.learn_orthogonal(X), args.repeat,
                                     args.min_time)
        rows.append({
            "N": n, "stored": p,
            "online_add_us": t_online * 1e6, "bare_update_us": t_bare * 1e6,
            "batch_relearn_us": t_batch * 1e6,
            "ratio_batch_over_online": t_batch / t_online,
            "one_by_one_patterns": n - 1, "one_by_one_ms": t_whole * 1e3,
            "one_by_one_per_pattern_us": t_whole / (n - 1) * 1e6,
            "batch_learn_all_ms": t_whole_batch * 1e3,
            "under_target": t_online * 1e3 < TARGET_MS,
        })
    load_after = Path("/proc/loadavg").read_text().split()[:3]

    print(f"add one pattern to a memory of N // 2 random ternary patterns; best of "
          f"{args.repeat} runs of >= {args.min_time} s; public API incl. validation")
    print(f"load average before {' '.join(load_before)}, after {' '.join(load_after)}")
    print()
    print(f"{'N':>4} | {'online us':>10} | {'bare us':>8} | {'batch us':>9} | "
          f"{'batch/online':>12} | {'N-1 one by one ms':>17} | {'batch all ms':>12}")
    print("-" * 90)
    for r in rows:
        print(f"{r['N']:>4} | {r['online_add_us']:>10.1f} | {r['bare_update_us']:>8.1f} | "
              f"{r['batch_relearn_us']:>9.1f} | {r['ratio_batch_over_online']:>11.1f}x | "
              f"{r['one_by_one_ms']:>17.2f} | {r['batch_learn_all_ms']:>12.2f}")
    print()
    print(f"target: < {TARGET_MS:g} ms per added pattern at N <= 128: "
          + ("met" if all(r["under_target"] for r in rows) else "NOT met"))

    if args.json is not None:
        payload = {
            "benchmark": "bench_online",
            "config": {"sizes": list(SIZES), "stored": "N // 2", "seed": args.seed,
                       "repeat": args.repeat, "min_time_s": args.min_time,
                       "target_ms": TARGET_MS},
            "environment": {
                "python": platform.python_version(), "numpy": np.__version__,
                "machine": platform.machine(), "platform": platform.platform(),
                "cpus": os.cpu_count(),
                "blas_threads": os.environ.get("OPENBLAS_NUM_THREADS"),
                "loadavg_before": load_before, "loadavg_after": load_after,
            },
            "results": rows,
        }
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(payload, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
