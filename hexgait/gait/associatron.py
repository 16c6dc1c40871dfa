"""Associatron: an associative memory over ternary vectors (Nakano 1972).

Patterns are vectors with elements in {-1, 0, +1}; 0 means "no information".

Learning (P stored patterns ``x_k`` of length N, pattern matrix ``X`` of shape P x N):

* correlation rule: ``M = sum_k x_k x_k^T = X^T X`` (optionally with the diagonal zeroed,
  which removes each unit's self-feedback);
* orthogonal rule: ``M`` is the orthogonal projector onto span{x_k}. It is computed from the
  SVD ``X = U S V^T`` as ``M = V_r V_r^T`` with r the numerical rank, which equals the
  pseudo-inverse (projection) rule ``X^T (X X^T)^+ X``. Every stored pattern satisfies
  ``M x_k = x_k`` and is therefore a fixed point of recall.

Recall is synchronous: ``x_{t+1} = phi(M x_t)`` with the ternary quantiser
``phi(u) = +1 if u > tol, -1 if u < -tol, else 0``. The tolerance is essential: a field that
is exactly 0 in exact arithmetic typically comes out as ~1e-16 in floating point and must
still map to 0.

Iteration semantics (identical in every implementation here):

* evaluation k (k = 1 .. max_steps) computes ``y = phi(M x_{k-1})``;
* if ``y == x_{k-1}``: status FIXED_POINT, ``steps = k - 1`` (the confirming evaluation is
  not counted, so a cue that is already a fixed point reports 0 steps), state ``x_{k-1}``;
* elif ``k >= 2`` and ``y == x_{k-2}``: status TWO_CYCLE, ``steps = k``, state ``y``;
* if neither happened within max_steps evaluations: status STEP_CAP, ``steps = max_steps``,
  state ``x_{max_steps}``. Confirming a fixed point reached after s changing updates
  therefore needs ``max_steps >= s + 1``.

For symmetric M (both learning rules) synchronous threshold dynamics have period 1 or 2,
so STEP_CAP only occurs for long transients or user-supplied non-symmetric M.

Similarity: the overlap of a state x with a stored pattern xi over a segment [start, stop)
is ``m = (1/n) sum_{start<=j<stop} x_j xi_j`` with ``n = stop - start``. ``m == 1`` exactly
when x equals xi (with no zeros) on that slice. ``nearest_pattern`` returns the maximum
overlap and the index of the pattern attaining it (ties -> lowest index).

The hot loops are numba kernels that write into preallocated arrays; the public functions
are plain Python wrappers that validate and convert their inputs.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Literal

import numba
import numpy as np

__all__ = [
    "FIXED_POINT",
    "STEP_CAP",
    "TWO_CYCLE",
    "LearningRule",
    "RecallResult",
    "learn",
    "learn_correlation",
    "learn_orthogonal",
    "nearest_pattern",
    "nearest_pattern_batch",
    "quantize",
    "recall",
    "recall_batch",
    "recall_once",
]

LearningRule = Literal["orthogonal", "correlation"]

# Status codes of an iterated recall. The numba kernels return the same literal values
# (they deliberately do not read module globals).
FIXED_POINT = 0
TWO_CYCLE = 1
STEP_CAP = 2

_RULES: tuple[str, ...] = ("orthogonal", "correlation")
_STATUS_NAMES = {FIXED_POINT: "FIXED_POINT", TWO_CYCLE: "TWO_CYCLE", STEP_CAP: "STEP_CAP"}


@dataclass(frozen=True, eq=False)  # eq=False: field-wise == on arrays is ambiguous
class RecallResult:
    """Outcome of an iterated recall.

    Attributes:
        state: final state, int8 array of shape (N,).
        steps: number of synchronous updates applied until the state stopped changing
            (0 when the cue is already a fixed point); see the module docstring.
        status: FIXED_POINT, TWO_CYCLE or STEP_CAP.
    """

    state: np.ndarray
    steps: int
    status: int

    @property
    def converged(self) -> bool:
        """True when the recall ended in a fixed point."""
        return self.status == FIXED_POINT

    def __repr__(self) -> str:
        name = _STATUS_NAMES.get(self.status, str(self.status))
        return f"RecallResult(state={self.state!r}, steps={self.steps}, status={name})"


# --------------------------------------------------------------------------- validation


def _as_ternary(a: object, name: str, ndim: int) -> np.ndarray:
    """Check that ``a`` is an ``ndim``-D array of -1/0/+1 and return it as int8 C-contiguous."""
    arr = np.asarray(a)
    if arr.dtype.kind not in "biuf":
        raise ValueError(
            f"{name} must be a numeric array with values in {{-1, 0, 1}}, got dtype {arr.dtype}"
        )
    if arr.ndim != ndim:
        raise ValueError(f"{name} must be {ndim}-D, got shape {arr.shape}")
    # Cheap checks first (np.isin costs ~15 us, which would dominate a single recall).
    if arr.size == 0 or arr.dtype.kind == "b":
        ok = True
    elif arr.dtype.kind in "iu":
        ok = bool(arr.min() >= -1 and arr.max() <= 1)  # exact for integers
    else:
        ok = bool(((arr == 0) | (arr == 1) | (arr == -1)).all())  # NaN fails too
    if not ok:
        bad = (arr != 0) & (arr != 1) & (arr != -1)
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ValueError(
            f"{name} must contain only -1, 0 or +1; found {arr[idx].item()!r} at index {idx}"
        )
    return np.ascontiguousarray(arr, dtype=np.int8)


def _as_patterns(patterns: object, name: str = "patterns") -> np.ndarray:
    X = _as_ternary(patterns, name, 2)
    if X.shape[0] < 1:
        raise ValueError(f"{name} must contain at least one pattern, got shape {X.shape}")
    if X.shape[1] < 1:
        raise ValueError(f"{name} must have at least one element per pattern, got {X.shape}")
    return X


def _as_memory(M: object) -> np.ndarray:
    arr = np.asarray(M)
    if arr.dtype.kind not in "biuf":
        raise ValueError(f"M must be a real numeric matrix, got dtype {arr.dtype}")
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1] or arr.shape[0] < 1:
        raise ValueError(f"M must be a non-empty square matrix, got shape {arr.shape}")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    if not np.isfinite(arr).all():
        raise ValueError("M must contain only finite values (found NaN or inf)")
    return arr


def _check_tol(tol: object, name: str = "tol") -> float:
    if type(tol) is not float and (isinstance(tol, bool) or not isinstance(tol, numbers.Real)):
        raise ValueError(f"{name} must be a real number >= 0, got {tol!r}")
    value = float(tol)
    if not math.isfinite(value) or value < 0:
        raise ValueError(f"{name} must be a finite number >= 0, got {tol!r}")
    return value


def _check_max_steps(max_steps: object) -> int:
    if type(max_steps) is not int and (
        isinstance(max_steps, bool) or not isinstance(max_steps, numbers.Integral)
    ):
        raise ValueError(f"max_steps must be an integer >= 1, got {max_steps!r}")
    if max_steps < 1:
        raise ValueError(f"max_steps must be an integer >= 1, got {max_steps!r}")
    return int(max_steps)


def _check_length(n: int, N: int, name: str, what: str) -> None:
    if n != N:
        raise ValueError(f"{name} has length {n} but {what} has N = {N}")


def _check_segment(segment: object, N: int) -> tuple[int, int]:
    if segment is None:
        return 0, N
    try:
        start, stop = segment  # type: ignore[misc]
    except (TypeError, ValueError):
        raise ValueError(
            f"segment must be a (start, stop) pair of integers, got {segment!r}"
        ) from None
    for v in (start, stop):
        if isinstance(v, bool) or not isinstance(v, numbers.Integral):
            raise ValueError(f"segment must be a (start, stop) pair of integers, got {segment!r}")
    if not 0 <= start < stop <= N:
        raise ValueError(f"segment must satisfy 0 <= start < stop <= N = {N}, got {segment!r}")
    return int(start), int(stop)


# --------------------------------------------------------------------------- learning


def learn_correlation(patterns: object, zero_diagonal: bool = False) -> np.ndarray:
    """Correlation learning ``M = X^T X`` (float64, N x N); optionally zero the diagonal."""
    X = _as_patterns(patterns).astype(np.float64)
    M = X.T @ X  # integer-valued, so exact in float64
    if zero_diagonal:
        np.fill_diagonal(M, 0.0)
    return np.ascontiguousarray(M)


def learn_orthogonal(patterns: object, rcond: float = 1e-10) -> np.ndarray:
    """Orthogonal learning: the projector onto the span of the patterns (float64, N x N).

    Uses ``M = V_r V_r^T`` from the SVD of the P x N pattern matrix, where r counts the
    singular values greater than ``rcond * s_max``. Duplicate or dependent patterns are
    handled naturally (they do not increase r). All-zero patterns give ``M = 0``.
    """
    X = _as_patterns(patterns).astype(np.float64)
    rcond = _check_tol(rcond, "rcond")
    _, s, vt = np.linalg.svd(X, full_matrices=False)
    r = int(np.count_nonzero(s > rcond * s[0])) if s[0] > 0 else 0
    V = vt[:r].T
    M = V @ V.T
    # Exact symmetry keeps the recall dynamics in the symmetric (period <= 2) regime.
    return np.ascontiguousarray(0.5 * (M + M.T))


def learn(
    patterns: object, rule: LearningRule = "orthogonal", *, zero_diagonal: bool = False
) -> np.ndarray:
    """Build the memory matrix (float64, N x N) from a P x N ternary pattern matrix.

    ``zero_diagonal`` removes self-feedback for either rule; note that for the orthogonal
    rule the result is then no longer a projector.
    """
    if rule not in _RULES:
        raise ValueError(f"rule must be one of {_RULES}, got {rule!r}")
    if rule == "correlation":
        return learn_correlation(patterns, zero_diagonal=zero_diagonal)
    M = learn_orthogonal(patterns)
    if zero_diagonal:
        np.fill_diagonal(M, 0.0)
    return M


def quantize(u: object, tol: float = 1e-9) -> np.ndarray:
    """Ternary quantiser phi: +1 where u > tol, -1 where u < -tol, else 0 (int8, same shape)."""
    tol = _check_tol(tol)
    arr = np.asarray(u, dtype=np.float64)
    if np.isnan(arr).any():
        raise ValueError("u must not contain NaN")
    out = np.zeros(arr.shape, dtype=np.int8)
    out[arr > tol] = 1
    out[arr < -tol] = -1
    return out


# --------------------------------------------------------------------------- numba kernels
#
# Conventions: M is float64 (N, N) C-contiguous, states are int8. Outputs are preallocated by
# the caller; the kernels only allocate O(N^2) scratch once per call, never per cue or step.
# Status literals: 0 FIXED_POINT, 1 TWO_CYCLE, 2 STEP_CAP.


@numba.njit(cache=True)
def _transpose(M):  # pragma: no cover - compiled
    """C-contiguous copy of M^T."""
    n = M.shape[0]
    Mt = np.empty((n, n), dtype=np.float64)
    for i in range(n):
        for j in range(n):
            Mt[j, i] = M[i, j]
    return Mt


@numba.njit(cache=True)
def _step(Mt, x, tol, u, out):  # pragma: no cover - compiled
    """out = phi(M x), given Mt = M^T; u is float64 scratch of length N.

    The field is accumulated as +/- rows of Mt (contiguous, so the inner loop vectorises)
    and rows for x_j = 0 are skipped. Each u_i still sums over j in ascending order, so the
    result equals the plain row-times-vector loop bit for bit.
    """
    n = Mt.shape[0]
    for i in range(n):
        u[i] = 0.0
    for j in range(n):
        xj = x[j]
        if xj > 0:
            for i in range(n):
                u[i] += Mt[j, i]
        elif xj < 0:
            for i in range(n):
                u[i] -= Mt[j, i]
    for i in range(n):
        if u[i] > tol:
            out[i] = 1
        elif u[i] < -tol:
            out[i] = -1
        else:
            out[i] = 0


@numba.njit(cache=True)
def _equal(a, b):  # pragma: no cover - compiled
    for i in range(a.shape[0]):
        if a[i] != b[i]:
            return False
    return True


@numba.njit(cache=True)
def _iterate(Mt, x0, tol, max_steps, clamp, state, prev, nxt, u):  # pragma: no cover
    """Iterate one cue x0 (given Mt = M^T); the final state goes to ``state``.

    With ``clamp`` the known elements of the cue (x0_i != 0) are held at their cue values
    after every update, so only the unknown ones are recalled.
    ``prev``/``nxt`` (int8) and ``u`` (float64) are length-N scratch. Returns (steps, status).
    """
    n = x0.shape[0]
    for i in range(n):
        state[i] = x0[i]
    for k in range(1, max_steps + 1):
        _step(Mt, state, tol, u, nxt)
        if clamp:
            for i in range(n):
                if x0[i] != 0:
                    nxt[i] = x0[i]
        if _equal(nxt, state):
            return k - 1, 0
        if k >= 2 and _equal(nxt, prev):
            for i in range(n):
                state[i] = nxt[i]
            return k, 1
        # Copy instead of swapping references so the result always ends up in ``state``.
        for i in range(n):
            prev[i] = state[i]
            state[i] = nxt[i]
    return max_steps, 2


@numba.njit(cache=True)
def _recall_once_kernel(M, x, tol, out):  # pragma: no cover - compiled
    """out = phi(M x)."""
    _step(_transpose(M), x, tol, np.empty(M.shape[0], dtype=np.float64), out)


@numba.njit(cache=True)
def _recall_kernel(M, x0, tol, max_steps, clamp, state):  # pragma: no cover - compiled
    """Iterated recall of one cue into ``state``; returns (steps, status)."""
    n = M.shape[0]
    return _iterate(
        _transpose(M), x0, tol, max_steps, clamp, state,
        np.empty(n, dtype=np.int8), np.empty(n, dtype=np.int8), np.empty(n, dtype=np.float64),
    )  # fmt: skip


@numba.njit(cache=True)
def _recall_batch_kernel(M, X, tol, max_steps, clamp, states, steps,
                         status):  # pragma: no cover
    """Recall each row of X into the matching row of ``states`` / entry of ``steps``, ``status``."""
    n = M.shape[0]
    Mt = _transpose(M)  # once per batch, shared by all cues
    prev = np.empty(n, dtype=np.int8)
    nxt = np.empty(n, dtype=np.int8)
    u = np.empty(n, dtype=np.float64)
    for b in range(X.shape[0]):
        s, st = _iterate(Mt, X[b], tol, max_steps, clamp, states[b], prev, nxt, u)
        steps[b] = s
        status[b] = st


@numba.njit(cache=True)
def _overlap_kernel(X, patterns, start, stop, overlaps, indices):  # pragma: no cover
    """Best overlap over [start, stop) of each row of X with the patterns (ties -> lowest)."""
    n = stop - start
    for b in range(X.shape[0]):
        best = np.int64(-(n + 1))  # below any attainable dot product
        best_k = 0
        for k in range(patterns.shape[0]):
            acc = np.int64(0)  # int64 accumulator: int8 products would overflow
            for j in range(start, stop):
                acc += np.int64(X[b, j]) * np.int64(patterns[k, j])
            if acc > best:  # strict: keeps the lowest index on ties
                best = acc
                best_k = k
        overlaps[b] = best / n
        indices[b] = best_k


# --------------------------------------------------------------------------- recall API


def recall_once(M: object, x: object, tol: float = 1e-9) -> np.ndarray:
    """One synchronous update ``phi(M x)`` (int8, shape (N,))."""
    Mf = _as_memory(M)
    xv = _as_ternary(x, "x", 1)
    _check_length(xv.shape[0], Mf.shape[0], "x", "M")
    tol = _check_tol(tol)
    out = np.empty(Mf.shape[0], dtype=np.int8)
    _recall_once_kernel(Mf, xv, tol, out)
    return out


def recall(M: object, x: object, *, tol: float = 1e-9, max_steps: int = 50,
           clamp: bool = False) -> RecallResult:
    """Iterate ``x <- phi(M x)`` from cue x to a fixed point, a 2-cycle or the step cap;
    with ``clamp`` the cue's known (non-zero) elements are held after every update."""
    Mf = _as_memory(M)
    xv = _as_ternary(x, "x", 1)
    n = Mf.shape[0]
    _check_length(xv.shape[0], n, "x", "M")
    tol = _check_tol(tol)
    max_steps = _check_max_steps(max_steps)
    state = np.empty(n, dtype=np.int8)
    steps, status = _recall_kernel(Mf, xv, tol, max_steps, bool(clamp), state)
    return RecallResult(state=state, steps=int(steps), status=int(status))


def recall_batch(
    M: object, X: object, *, tol: float = 1e-9, max_steps: int = 50, clamp: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Recall every row of the B x N cue matrix X independently.

    Returns ``(states int8 (B, N), steps int64 (B,), status int8 (B,))`` with the same
    per-cue semantics as :func:`recall`.
    """
    Mf = _as_memory(M)
    Xc = _as_ternary(X, "X", 2)
    n = Mf.shape[0]
    _check_length(Xc.shape[1], n, "rows of X", "M")
    tol = _check_tol(tol)
    max_steps = _check_max_steps(max_steps)
    B = Xc.shape[0]
    states = np.empty((B, n), dtype=np.int8)
    steps = np.empty(B, dtype=np.int64)
    status = np.empty(B, dtype=np.int8)
    _recall_batch_kernel(Mf, Xc, tol, max_steps, bool(clamp), states, steps, status)
    return states, steps, status


def nearest_pattern(
    x: object, patterns: object, segment: tuple[int, int] | None = None
) -> tuple[float, int]:
    """Overlap with, and index of, the stored pattern closest to x (ties -> lowest index).

    With ``segment=(start, stop)`` only the slice [start, stop) is compared and the overlap
    is normalised by ``stop - start``.
    """
    xv = _as_ternary(x, "x", 1)
    P = _as_patterns(patterns)
    _check_length(xv.shape[0], P.shape[1], "x", "patterns")
    overlaps, indices = nearest_pattern_batch(xv[None, :], P, segment)
    return float(overlaps[0]), int(indices[0])


def nearest_pattern_batch(
    X: object, patterns: object, segment: tuple[int, int] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Row-wise :func:`nearest_pattern`: ``(overlaps float64 (B,), indices int64 (B,))``."""
    Xc = _as_ternary(X, "X", 2)
    P = _as_patterns(patterns)
    n = P.shape[1]
    _check_length(Xc.shape[1], n, "rows of X", "patterns")
    start, stop = _check_segment(segment, n)
    B = Xc.shape[0]
    overlaps = np.empty(B, dtype=np.float64)
    indices = np.empty(B, dtype=np.int64)
    _overlap_kernel(Xc, P, start, stop, overlaps, indices)
    return overlaps, indices


def compile_kernels() -> None:
    """Compile (or load from numba's on-disk cache) every kernel now, through the public
    functions so the argument types are the ones real recalls use: a command can then show
    this phase on its own ("compiling numba kernels...") instead of inside its first recall."""
    M = np.eye(2)
    x = np.array([1, -1], dtype=np.int8)
    recall_once(M, x)
    recall(M, x)
    recall_batch(M, x[None, :])
    nearest_pattern_batch(x[None, :], x[None, :])
