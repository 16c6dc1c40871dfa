"""Recall throughput: numba kernels (hexgait.gait.associatron) vs a plain NumPy reference.

An orthogonal memory is built from 8 random ternary patterns of N = 24; noisy cues (stored
patterns with some signs flipped and some elements erased) are recalled for B = 1 (one
``recall`` call per cue) and B = 100 (one ``recall_batch`` call). Both implementations
follow the same step/status semantics and their results are checked to be identical
before timing. Each measurement repeats calls for at least ``--min-time`` seconds and the
best of ``--repeat`` runs is reported. The numba functions are called once beforehand so
compile (or cache load) time is excluded.

Absolute recalls/s depend on the machine; compare the numba/NumPy ratios across machines.

    python benchmarks/bench_recall.py [--repeat 5] [--min-time 0.2] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numba
import numpy as np

try:
    from hexgait.gait import associatron
except ImportError:  # running from a source checkout without installing the package
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from hexgait.gait import associatron

FIXED_POINT, TWO_CYCLE, STEP_CAP = (
    associatron.FIXED_POINT,
    associatron.TWO_CYCLE,
    associatron.STEP_CAP,
)


# --------------------------------------------------------------------------- NumPy reference


def np_quantize(u: np.ndarray, tol: float) -> np.ndarray:
    return np.where(u > tol, 1, np.where(u < -tol, -1, 0)).astype(np.int8)


def np_recall(M: np.ndarray, x: np.ndarray, tol: float, max_steps: int):
    """One cue; returns (state, steps, status) with the associatron semantics."""
    cur = x.astype(np.int8)
    prev = None
    for k in range(1, max_steps + 1):
        nxt = np_quantize(M @ cur, tol)
        if np.array_equal(nxt, cur):
            return cur, k - 1, FIXED_POINT
        if prev is not None and np.array_equal(nxt, prev):
            return nxt, k, TWO_CYCLE
        prev, cur = cur, nxt
    return cur, max_steps, STEP_CAP


def np_recall_batch(M: np.ndarray, X: np.ndarray, tol: float, max_steps: int):
    """All cues at once (vectorised over the batch; finished cues drop out)."""
    B = X.shape[0]
    cur = X.astype(np.int8, copy=True)
    prev = np.zeros_like(cur)
    steps = np.full(B, max_steps, dtype=np.int64)
    status = np.full(B, STEP_CAP, dtype=np.int8)
    active = np.arange(B)
    for k in range(1, max_steps + 1):
        if active.size == 0:
            break
        c = cur[active]
        nxt = np_quantize(c @ M.T, tol)  # row form of M @ x
        fixed = np.all(nxt == c, axis=1)
        cycle = ~fixed & np.all(nxt == prev[active], axis=1) if k >= 2 else np.zeros_like(fixed)
        steps[active[fixed]] = k - 1
        status[active[fixed]] = FIXED_POINT
        steps[active[cycle]] = k
        status[active[cycle]] = TWO_CYCLE
        cur[active[cycle]] = nxt[cycle]
        go = ~(fixed | cycle)
        moving = active[go]
        prev[moving] = c[go]
        cur[moving] = nxt[go]
        active = moving
    return cur, steps, status


# --------------------------------------------------------------------------- benchmark


def make_problem(seed: int, n_patterns: int = 8, n: int = 24, n_cues: int = 100):
    rng = np.random.default_rng(seed)
    patterns = rng.choice(np.array([-1, 0, 1], np.int8), size=(n_patterns, n), p=[0.45, 0.1, 0.45])
    M = associatron.learn(patterns, "orthogonal")
    cues = patterns[rng.integers(n_patterns, size=n_cues)].copy()
    cues[rng.random(cues.shape) < 0.15] *= -1  # sign noise
    cues[rng.random(cues.shape) < 0.10] = 0  # erased elements
    return M, cues


def best_rate(fn: Callable[[], int], repeat: int, min_time: float) -> float:
    """Best recalls/s over ``repeat`` runs; each run loops ``fn`` for >= min_time seconds."""
    best = 0.0
    for _ in range(repeat):
        done = 0
        t0 = time.perf_counter()
        while True:
            done += fn()
            elapsed = time.perf_counter() - t0
            if elapsed >= min_time:
                break
        best = max(best, done / elapsed)
    return best


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs per measurement (best kept)")
    ap.add_argument("--min-time", type=float, default=0.2, help="seconds per run (>= 0.2)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", type=Path, default=None, metavar="PATH", help="write results")
    args = ap.parse_args(argv)
    if args.repeat < 1 or args.min_time <= 0:
        ap.error("--repeat must be >= 1 and --min-time > 0")

    tol, max_steps = 1e-9, 50
    M, cues = make_problem(args.seed)

    # Same results first (this call also warms up / compiles the numba kernels).
    states, steps, status = associatron.recall_batch(M, cues, tol=tol, max_steps=max_steps)
    ref = np_recall_batch(M, cues, tol, max_steps)
    for a, b in zip((states, steps, status), ref, strict=True):
        assert np.array_equal(a, b), "numba and NumPy batch recall disagree"
    for i, cue in enumerate(cues):
        r = associatron.recall(M, cue, tol=tol, max_steps=max_steps)
        s, k, st = np_recall(M, cue, tol, max_steps)
        assert np.array_equal(r.state, s) and (r.steps, r.status) == (k, st), f"cue {i}"

    def single(impl: str) -> Callable[[], int]:
        def run() -> int:
            for cue in cues:
                if impl == "numba":
                    associatron.recall(M, cue, tol=tol, max_steps=max_steps)
                else:
                    np_recall(M, cue, tol, max_steps)
            return len(cues)

        return run

    def batch(impl: str) -> Callable[[], int]:
        def run() -> int:
            if impl == "numba":
                associatron.recall_batch(M, cues, tol=tol, max_steps=max_steps)
            else:
                np_recall_batch(M, cues, tol, max_steps)
            return len(cues)

        return run

    rows = []
    for B, make in ((1, single), (len(cues), batch)):
        rate_np = best_rate(make("numpy"), args.repeat, args.min_time)
        rate_nb = best_rate(make("numba"), args.repeat, args.min_time)
        rows.append(
            {
                "B": B,
                "numpy_recalls_per_s": rate_np,
                "numba_recalls_per_s": rate_nb,
                "ratio_numba_over_numpy": rate_nb / rate_np,
            }
        )

    mean_steps = float(steps.mean())
    print(
        f"orthogonal memory: P=8, N={M.shape[0]}, {len(cues)} noisy cues, "
        f"mean steps {mean_steps:.2f}, statuses {np.bincount(status, minlength=3).tolist()} "
        f"(fixed, 2-cycle, cap)"
    )
    print(f"best of {args.repeat} runs of >= {args.min_time} s; public API incl. validation")
    print()
    print(f"{'B':>5} | {'NumPy recalls/s':>16} | {'numba recalls/s':>16} | {'numba/NumPy':>11}")
    print(f"{'-' * 5}-+-{'-' * 16}-+-{'-' * 16}-+-{'-' * 11}")
    for r in rows:
        print(
            f"{r['B']:>5} | {r['numpy_recalls_per_s']:>16,.0f} | "
            f"{r['numba_recalls_per_s']:>16,.0f} | {r['ratio_numba_over_numpy']:>10.1f}x"
        )
    print()
    print("Absolute rates are machine-specific; compare the numba/NumPy ratios across machines.")

    if args.json is not None:
        payload = {
            "benchmark": "bench_recall",
            "config": {
                "patterns": 8,
                "N": int(M.shape[0]),
                "cues": len(cues),
                "tol": tol,
                "max_steps": max_steps,
                "seed": args.seed,
                "repeat": args.repeat,
                "min_time_s": args.min_time,
                "mean_steps": mean_steps,
            },
            "environment": {
                "python": platform.python_version(),
                "numpy": np.__version__,
                "numba": numba.__version__,
                "machine": platform.machine(),
                "platform": platform.platform(),
            },
            "results": rows,
        }
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(payload, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
