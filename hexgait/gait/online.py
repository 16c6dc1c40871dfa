"""Learning on line: the orthogonal memory grown one pattern at a time (docs/online.md).

The orthogonal memory M is the projector onto the span of the stored patterns
(`associatron.learn_orthogonal`). Greville's recursion adds a pattern x without a new SVD:

    r = x - M x                      (the part of x the memory cannot reach)
    ||r|| >  tol ||x||:  M' = M + r r^T / (r^T r)    (x is new: the span grows by r)
    ||r|| <= tol ||x||:  refused, M unchanged        (x is already in the span)

M' is the projector onto span{stored, x}, the same matrix the batch pseudo-inverse gives
(tests/test_online.py: to 1e-12 over up to 127 additions at N = 128). Two more refusals:

* **dependent** (`DependentPattern`): x lies in the span, so M x = x and x is already a fixed
  point of recall; adding it would change nothing. The refusal names the pattern, its
  residual, and, when the caller says which part a cue leaves unknown (`unknown`, the next
  angles), whether the memory's recall from x's cue already gives x's unknown part
  (`consistent`: the memory knows it) or another one (`contradictory`: x asks for a next pose
  the stored patterns do not imply; the projector cannot hold both).
* **full** (`MemoryFull`): x is new but the rank would reach N. M would be the identity,
  every cue a fixed point of itself, and recall would complete nothing.

Numerically: the residual is projected twice (r <- r - M r once more, "twice is enough"), so
the rounding of M x does not leave a component inside the span, and M' is re-symmetrised.
Pure NumPy: two matrix-vector products and one rank-1 update, O(N^2) (no numba kernel: BLAS
does it in microseconds; docs/online.md has the benchmark). Nothing is modified in place.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from hexgait.gait import associatron

__all__ = [
    "DEPENDENCE_TOL",
    "DependentPattern",
    "MemoryFull",
    "Outcome",
    "RefusedPattern",
    "add_pattern",
    "empty_memory",
    "learn_one_by_one",
    "rank_of",
    "residual",
]

#: ||x - M x|| <= DEPENDENCE_TOL * ||x|| counts x as linearly dependent on the stored
#: patterns. Rounding leaves ~1e-15 ||x||; an independent ternary pattern of N <= 128 leaves
#: far more (the smallest seen over the tests' random and gait-table sets: docs/online.md).
DEPENDENCE_TOL = 1e-9

#: How far M may be from symmetric, and x^T M x from ||M x||^2 (relative to ||x||^2), before
#: it is refused as not an orthogonal projector (a correlation matrix, a zeroed diagonal).
_PROJECTOR_TOL = 1e-8


class RefusedPattern(ValueError):
    """An addition the memory refuses; M is unchanged. `reason` is "dependent" or "full"."""

    reason: Literal["dependent", "full"]

    def __init__(self, message: str, *, name: str, residual: float, rank: int, size: int
                 ) -> None:
        super().__init__(message)
        self.name = name
        self.residual = residual  # ||x - M x||
        self.rank = rank  # stored independent patterns (M's rank)
        self.size = size  # N


class DependentPattern(RefusedPattern):
    """x lies in the span of the stored patterns (M x = x: already a fixed point).

    `consistent`: True when the recall from x's cue (its `unknown` part zeroed) gives x's
    unknown part, False when it gives another (contradictory), None when no `unknown` part
    was given."""

    reason = "dependent"

    def __init__(self, message: str, *, consistent: bool | None, fixed_point: bool,
                 **kwargs: object) -> None:
        super().__init__(message, **kwargs)  # type: ignore[arg-type]
        self.consistent = consistent
        self.fixed_point = fixed_point  # phi(M x) == x


class MemoryFull(RefusedPattern):
    """x is new, but with it the rank would reach N: M would be the identity."""

    reason = "full"


# --------------------------------------------------------------------------- validation


def _as_projector(M: object) -> np.ndarray:
    arr = associatron._as_memory(M)  # a finite, non-empty square float64 matrix
    asym = float(np.abs(arr - arr.T).max())
    if asym > _PROJECTOR_TOL:
        raise ValueError(f"M must be symmetric (an orthogonal projector); max |M - M^T| = "
                         f"{asym:.3g}")
    trace = float(np.trace(arr))
    if abs(trace - round(trace)) > 1e-6:
        raise ValueError(f"M is not an orthogonal projector: its trace {trace:.9g} (its "
                         "rank) is not an integer")
    return arr


def _check_tol(tol: object) -> float:
    if isinstance(tol, bool) or not isinstance(tol, int | float) or not math.isfinite(tol) \
            or tol < 0:
        raise ValueError(f"tol must be a finite number >= 0, got {tol!r}")
    return float(tol)


def _check_unknown(unknown: object, n: int) -> slice | None:
    if unknown is None:
        return None
    if not isinstance(unknown, slice) or unknown.step not in (None, 1):
        raise ValueError(f"unknown must be a slice of step 1 or None, got {unknown!r}")
    start, stop, _ = unknown.indices(n)
    if not 0 <= start < stop <= n:
        raise ValueError(f"unknown must select elements of 0..{n - 1}, got {unknown!r}")
    return slice(start, stop)


def rank_of(M: object) -> int:
    """The rank of a projector: its trace, rounded (the number of independent patterns)."""
    return round(float(np.trace(_as_projector(M))))


def empty_memory(n: int) -> np.ndarray:
    """The memory of no patterns: the zero matrix (N x N), the projector onto {0}."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"n must be an integer >= 1, got {n!r}")
    return np.zeros((n, n))


# --------------------------------------------------------------------------- the recursion


def _residual(M: np.ndarray, x: np.ndarray) -> np.ndarray:
    r = x - M @ x
    return r - M @ r  # the second projection removes what rounding left inside the span


def residual(M: object, x: object) -> np.ndarray:
    """r = x - M x (projected twice): the component of x outside the stored span."""
    Mf = _as_projector(M)
    xv = associatron._as_ternary(x, "x", 1)
    associatron._check_length(xv.shape[0], Mf.shape[0], "x", "M")
    return _residual(Mf, xv.astype(np.float64))


def add_pattern(M: object, x: object, *, name: str = "pattern", tol: float = DEPENDENCE_TOL,
                unknown: slice | None = None, recall_tol: float = 1e-9,
                max_steps: int = 20, clamp: bool = False) -> np.ndarray:
    """The projector onto span{stored, x} from the projector M onto the stored span (a new
    float64 array; M is not modified). Raises `DependentPattern` when
    ||x - M x|| <= tol ||x|| (its consistency judged by `associatron.recall` from x with
    `unknown` zeroed, with `recall_tol`, `max_steps`, `clamp`), `MemoryFull` when the rank
    would reach N, and ValueError for a bad argument (M not a symmetric projector, x not
    ternary or of another length)."""
    Mf = _as_projector(M)
    xv = associatron._as_ternary(x, "x", 1)
    n = Mf.shape[0]
    associatron._check_length(xv.shape[0], n, "x", "M")
    tol = _check_tol(tol)
    part = _check_unknown(unknown, n)
    recall_tol = associatron._check_tol(recall_tol, "recall_tol")
    max_steps = associatron._check_max_steps(max_steps)
    xf = xv.astype(np.float64)
    Mx = Mf @ xf
    norm2 = float(xf @ xf)
    if abs(float(xf @ Mx) - float(Mx @ Mx)) > _PROJECTOR_TOL * max(norm2, 1.0):
        raise ValueError("M is not an orthogonal projector (x^T M x differs from ||M x||^2): "
                         "online learning needs the orthogonal rule without a zeroed diagonal")
    r = xf - Mx
    r -= Mf @ r
    rr = float(r @ r)
    res = math.sqrt(rr)
    rank = round(float(np.trace(Mf)))
    facts = {"name": name, "residual": res, "rank": rank, "size": n}
    bound = tol * math.sqrt(norm2)
    if res <= bound:
        raise _dependent(Mf, xv, part, recall_tol, max_steps, clamp,
                         f"residual {res:.3g} <= tol x ||x|| = {bound:.3g}", facts)
    if rank + 1 >= n:
        raise MemoryFull(
            f"pattern {name!r} refused: the memory is full (rank {rank} of N = {n}; with it the "
            f"projector would be the identity, every cue its own fixed point, and recall would "
            f"complete nothing); residual {res:.3g}", **facts)  # type: ignore[arg-type]
    out = Mf + np.outer(r, r) / rr
    return np.ascontiguousarray(0.5 * (out + out.T))


def _dependent(M: np.ndarray, x: np.ndarray, part: slice | None, recall_tol: float,
               max_steps: int, clamp: bool, why: str, facts: dict[str, object]
               ) -> DependentPattern:
    fixed = bool(np.array_equal(associatron.recall_once(M, x, tol=recall_tol), x))
    consistent: bool | None = None
    what = ""
    if part is not None:
        cue = x.copy()
        cue[part] = 0
        got = associatron.recall(M, cue, tol=recall_tol, max_steps=max_steps, clamp=clamp)
        consistent = bool(np.array_equal(got.state[part], x[part]))
        what = ("; consistent: the recall from its cue already gives its unknown part"
                if consistent else
                "; contradictory: the recall from its cue gives another unknown part "
                f"({int(np.count_nonzero(got.state[part] != x[part]))} of "
                f"{part.stop - part.start} elements differ)")
    return DependentPattern(
        f"pattern {facts['name']!r} refused: linearly dependent on the stored patterns "
        f"({why}; M x = x, "
        f"{'a fixed point already' if fixed else 'not a fixed point of the quantised recall'})"
        f"{what}", consistent=consistent, fixed_point=fixed, **facts)


@dataclass(frozen=True)
class Outcome:
    """What became of each pattern of `learn_one_by_one`, in order."""

    added: tuple[int, ...]  # indices of the patterns that grew the span
    refused: tuple[RefusedPattern, ...] = field(default=())  # the others' refusals


def learn_one_by_one(patterns: object, *, tol: float = DEPENDENCE_TOL,
                     names: tuple[str, ...] | None = None,
                     unknown: slice | None = None) -> tuple[np.ndarray, Outcome]:
    """The rows of a P x N pattern matrix added in order from the empty memory; refusals are
    collected, not raised. The result equals `associatron.learn_orthogonal` of the added
    rows."""
    X = associatron._as_patterns(patterns)
    if names is not None and len(names) != len(X):
        raise ValueError(f"names has {len(names)} entries for {len(X)} patterns")
    M = empty_memory(X.shape[1])
    added, refused = [], []
    for i, x in enumerate(X):
        try:
            M = add_pattern(M, x, name=names[i] if names else f"pattern {i}", tol=tol,
                            unknown=unknown)
            added.append(i)
        except RefusedPattern as exc:
            refused.append(exc)
    return M, Outcome(tuple(added), tuple(refused))
