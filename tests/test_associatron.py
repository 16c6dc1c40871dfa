"""Tests for hexgait.gait.associatron: numba kernels against NumPy references, and properties."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from hexgait.gait import associatron as A

# Deadline off: the first example of a run may include numba (cache) loading.
SETTINGS = settings(max_examples=60, deadline=None)


# --------------------------------------------------------------------------- references


def ref_learn(X: np.ndarray, rule: str, zero_diagonal: bool = False) -> np.ndarray:
    """Textbook formulas: X^T X, and the projection rule X^T (X X^T)^+ X."""
    Xf = np.asarray(X, dtype=np.float64)
    if rule == "correlation":
        M = Xf.T @ Xf
    else:
        M = Xf.T @ np.linalg.pinv(Xf @ Xf.T, rcond=1e-10) @ Xf
    if zero_diagonal:
        M = M.copy()
        np.fill_diagonal(M, 0.0)
    return M


def ref_quantize(u: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    return np.where(u > tol, 1, np.where(u < -tol, -1, 0)).astype(np.int8)


def ref_recall(
    M: np.ndarray, x: np.ndarray, tol: float = 1e-9, max_steps: int = 50, clamp: bool = False
) -> tuple[np.ndarray, int, int]:
    """Same step/status semantics as the module docstring, written independently; with
    `clamp` the cue's non-zero elements are reset after every update."""
    x = np.asarray(x, dtype=np.int8)
    known = x != 0
    cur = x.copy()
    prev = None
    for k in range(1, max_steps + 1):
        nxt = ref_quantize(M @ cur.astype(np.float64), tol)
        if clamp:
            nxt[known] = x[known]
        if np.array_equal(nxt, cur):
            return cur, k - 1, A.FIXED_POINT
        if prev is not None and np.array_equal(nxt, prev):
            return nxt, k, A.TWO_CYCLE
        prev, cur = cur, nxt
    return cur, max_steps, A.STEP_CAP


def ref_nearest(
    x: np.ndarray, patterns: np.ndarray, segment: tuple[int, int] | None = None
) -> tuple[float, int]:
    start, stop = (0, patterns.shape[1]) if segment is None else segment
    dots = patterns[:, start:stop].astype(np.int64) @ np.asarray(x)[start:stop].astype(np.int64)
    k = int(np.argmax(dots))  # first maximum -> lowest index on ties
    return float(dots[k]) / (stop - start), k


# --------------------------------------------------------------------------- strategies

ternary = st.sampled_from([-1, 0, 1])


@st.composite
def memories(draw, max_p: int = 10, min_n: int = 2, max_n: int = 40):
    """(patterns P x N, cues B x N): cues are noisy stored patterns or fully random."""
    P = draw(st.integers(1, max_p))
    N = draw(st.integers(min_n, max_n))
    X = draw(hnp.arrays(np.int8, (P, N), elements=ternary))
    B = draw(st.integers(1, 8))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    cues = rng.integers(-1, 2, size=(B, N)).astype(np.int8)
    noisy = rng.random(B) < 0.7
    for b in np.flatnonzero(noisy):
        cue = X[rng.integers(P)].copy()
        flip = rng.random(N) < rng.uniform(0.0, 0.4)
        cue[flip] = -cue[flip]
        cue[rng.random(N) < 0.2] = 0
        cues[b] = cue
    return X, cues


rules = st.sampled_from(["orthogonal", "correlation"])


# --------------------------------------------------------------------------- numba vs reference


@SETTINGS
@given(data=memories(), rule=rules, zero_diagonal=st.booleans())
def test_learn_matches_reference(data, rule, zero_diagonal):
    X, _ = data
    M = A.learn(X, rule, zero_diagonal=zero_diagonal)
    assert M.dtype == np.float64 and M.shape == (X.shape[1], X.shape[1])
    assert M.flags.c_contiguous
    np.testing.assert_allclose(M, ref_learn(X, rule, zero_diagonal), rtol=0, atol=1e-8)


@SETTINGS
@given(
    u=hnp.arrays(np.float64, st.integers(0, 30), elements=st.floats(-3, 3)),
    tol=st.sampled_from([0.0, 1e-9, 0.5]),
)
def test_quantize_matches_reference(u, tol):
    q = A.quantize(u, tol)
    assert q.dtype == np.int8
    np.testing.assert_array_equal(q, ref_quantize(u, tol))


@SETTINGS
@given(data=memories(), rule=rules, zero_diagonal=st.booleans(), max_steps=st.integers(1, 12))
def test_recall_matches_reference(data, rule, zero_diagonal, max_steps):
    X, cues = data
    M = A.learn(X, rule, zero_diagonal=zero_diagonal)
    for cue in cues:
        want_state, want_steps, want_status = ref_recall(M, cue, max_steps=max_steps)
        got = A.recall(M, cue, max_steps=max_steps)
        assert got.state.dtype == np.int8
        np.testing.assert_array_equal(got.state, want_state)
        assert (got.steps, got.status) == (want_steps, want_status)
        assert got.converged == (want_status == A.FIXED_POINT)
        np.testing.assert_array_equal(A.recall_once(M, cue), ref_quantize(M @ cue.astype(float)))


@SETTINGS
@given(data=memories(), rule=rules, zero_diagonal=st.booleans(), max_steps=st.integers(1, 12))
def test_recall_batch_matches_reference(data, rule, zero_diagonal, max_steps):
    X, cues = data
    M = A.learn(X, rule, zero_diagonal=zero_diagonal)
    states, steps, status = A.recall_batch(M, cues, max_steps=max_steps)
    assert states.dtype == np.int8 and steps.dtype == np.int64 and status.dtype == np.int8
    assert states.shape == cues.shape and steps.shape == status.shape == (cues.shape[0],)
    for b, cue in enumerate(cues):
        want_state, want_steps, want_status = ref_recall(M, cue, max_steps=max_steps)
        np.testing.assert_array_equal(states[b], want_state)
        assert (int(steps[b]), int(status[b])) == (want_steps, want_status)


@SETTINGS
@given(
    data=memories(),
    seg=st.tuples(st.integers(0, 39), st.integers(1, 40)),
    use_segment=st.booleans(),
)
def test_nearest_pattern_matches_reference(data, seg, use_segment):
    X, cues = data
    N = X.shape[1]
    segment = None
    if use_segment:
        start = min(seg[0], N - 1)
        segment = (start, min(max(seg[1], start + 1), N))
    overlaps, indices = A.nearest_pattern_batch(cues, X, segment)
    assert overlaps.dtype == np.float64 and indices.dtype == np.int64
    for b, cue in enumerate(cues):
        want_m, want_k = ref_nearest(cue, X, segment)
        m, k = A.nearest_pattern(cue, X, segment)
        assert isinstance(m, float) and isinstance(k, int)
        assert k == want_k == indices[b]
        assert np.isclose(m, want_m) and np.isclose(overlaps[b], want_m)


# --------------------------------------------------------------------------- properties


@SETTINGS
@given(data=memories())
def test_orthogonal_memory_is_a_projector(data):
    X, _ = data
    M = A.learn_orthogonal(X)
    np.testing.assert_array_equal(M, M.T)
    np.testing.assert_allclose(M @ M, M, atol=1e-10)
    assert np.isclose(np.trace(M), np.linalg.matrix_rank(X.astype(float)))


@SETTINGS
@given(data=memories(max_p=6, min_n=12))
def test_stored_patterns_are_fixed_points_of_orthogonal_recall(data):
    # Holds for any stored set (M x = x on the span); linear independence is not needed.
    X, _ = data
    M = A.learn(X, "orthogonal")
    states, steps, status = A.recall_batch(M, X)
    np.testing.assert_array_equal(states, X)
    assert (steps == 0).all() and (status == A.FIXED_POINT).all()


def test_linearly_independent_patterns_are_fixed_points():
    rng = np.random.default_rng(0)
    for _ in range(20):
        X = rng.choice(np.array([-1, 1], np.int8), size=(8, 24))
        assert np.linalg.matrix_rank(X.astype(float)) == 8
        M = A.learn(X)
        for i, x in enumerate(X):
            r = A.recall(M, x)
            assert r.converged and r.steps == 0
            np.testing.assert_array_equal(r.state, x)
            assert A.nearest_pattern(r.state, X) == (1.0, i)


@SETTINGS
@given(
    x=hnp.arrays(np.int8, st.integers(2, 40), elements=ternary),
    zero_diagonal=st.booleans(),
    seed=st.integers(0, 2**32 - 1),
)
def test_correlation_learning_of_one_pattern_recalls_it(x, zero_diagonal, seed):
    # With the diagonal zeroed the field on a cue c is x_i (x.c) - c_i, so the recall of x
    # needs x.c >= 2 (and x itself needs at least 2 nonzeros); with it kept, x.c >= 1.
    need = 2 if zero_diagonal else 1
    if np.count_nonzero(x) < need:
        x[:2] = 1
    M = A.learn(x[None, :], "correlation", zero_diagonal=zero_diagonal)
    r = A.recall(M, x)
    assert r.converged and r.steps == 0
    np.testing.assert_array_equal(r.state, x)
    # A cue with a minority of flipped signs (x.c >= need) recalls x in one step.
    rng = np.random.default_rng(seed)
    idx = np.flatnonzero(x)
    flip = rng.choice(idx, size=(len(idx) - need) // 2, replace=False)
    cue = x.copy()
    cue[flip] = -cue[flip]
    assert int(cue.astype(int) @ x) >= need
    r = A.recall(M, cue)
    np.testing.assert_array_equal(r.state, x)
    assert r.converged and r.steps == (0 if np.array_equal(cue, x) else 1)


def test_tolerance_matters_on_explicit_field():
    u = np.array([1e-16, -1e-16, 0.0, 0.5, -0.5])
    np.testing.assert_array_equal(A.quantize(u), [0, 0, 0, 1, -1])
    np.testing.assert_array_equal(A.quantize(u, tol=0.0), [1, -1, 0, 1, -1])
    M = np.array([[1.0, 1e-16], [-1e-16, 1.0]])
    np.testing.assert_array_equal(A.recall_once(M, [0, 1]), [0, 1])
    np.testing.assert_array_equal(A.recall_once(M, [0, 1], tol=0.0), [1, 1])


def test_tolerance_matters_for_an_orthogonal_memory():
    # Zeros of a stored pattern get round-off fields (~1e-16), not exact 0, in practice.
    rng = np.random.default_rng(1)
    for _ in range(200):
        X = rng.integers(-1, 2, size=(6, 20)).astype(np.int8)
        M = A.learn_orthogonal(X)
        for x in X:
            u = M @ x.astype(float)
            zeros = x == 0
            assert np.all(np.abs(u[zeros]) < 1e-12)
            if np.any(u[zeros] != 0.0):
                np.testing.assert_array_equal(A.recall_once(M, x), x)
                wrong = A.recall_once(M, x, tol=0.0)
                assert not np.array_equal(wrong, x)
                assert np.all(np.abs(wrong[zeros & (u != 0.0)]) == 1)
                return
    pytest.fail("no round-off field found; the tolerance test did not exercise anything")


@pytest.mark.parametrize(
    ("M", "cue"),
    [
        (-np.eye(2), [1, 1]),
        (np.array([[0.0, 1.0], [1.0, 0.0]]), [1, -1]),
        (-np.eye(5), [1, 0, -1, 1, 0]),
    ],
)
def test_two_cycle_detection(M, cue):
    r = A.recall(M, cue)
    assert r.status == A.TWO_CYCLE and not r.converged
    assert r.steps == 2
    np.testing.assert_array_equal(r.state, cue)  # x -> -x (or swapped) -> x
    states, steps, status = A.recall_batch(M, np.array([cue]))
    assert status[0] == A.TWO_CYCLE and steps[0] == 2
    np.testing.assert_array_equal(states[0], cue)


def test_swap_matrix_fixed_point():
    r = A.recall(np.array([[0.0, 1.0], [1.0, 0.0]]), [1, 1])
    assert r.converged and r.steps == 0


def _shift(n: int) -> np.ndarray:
    """Nilpotent shift: e_i -> e_{i+1}, e_{n-1} -> 0."""
    return np.eye(n, k=-1)


def test_step_cap_on_long_transient():
    M, cue = _shift(6), np.eye(6, dtype=np.int8)[0]
    # e0 -> e1 -> ... -> e5 -> 0: six changing updates, confirmed by a seventh evaluation.
    r = A.recall(M, cue, max_steps=7)
    assert r.converged and r.steps == 6 and not r.state.any()
    for cap in (1, 3, 6):
        r = A.recall(M, cue, max_steps=cap)
        assert r.status == A.STEP_CAP and r.steps == cap
        np.testing.assert_array_equal(r.state, np.roll(cue, cap) if cap < 6 else 0)
    states, steps, status = A.recall_batch(M, np.stack([cue, cue]), max_steps=3)
    assert list(steps) == [3, 3] and list(status) == [A.STEP_CAP] * 2
    np.testing.assert_array_equal(states, np.roll(np.stack([cue, cue]), 3, axis=1))


def test_step_cap_on_three_cycle():
    M = np.roll(np.eye(3), 1, axis=0)  # cyclic permutation: period 3, never a 2-cycle
    for cap in (1, 2, 5, 50):
        r = A.recall(M, [1, 0, 0], max_steps=cap)
        assert r.status == A.STEP_CAP and r.steps == cap


def test_status_constants_and_result():
    assert (A.FIXED_POINT, A.TWO_CYCLE, A.STEP_CAP) == (0, 1, 2)
    r = A.RecallResult(state=np.zeros(2, np.int8), steps=0, status=A.FIXED_POINT)
    assert r.converged
    with pytest.raises(AttributeError):
        r.steps = 3  # frozen


def test_segment_overlap_is_one_iff_slice_matches():
    X = np.array([[1, 1, 1, 1, 1, 1], [1, -1, 1, -1, 1, -1]])
    x = np.array([0, 1, 1, 1, -1, -1])
    assert A.nearest_pattern(x, X, (1, 4)) == (1.0, 0)
    assert A.nearest_pattern(x, X, (4, 6)) == (0.0, 1)
    assert A.nearest_pattern(x, X, (0, 1)) == (0.0, 0)  # tie -> lowest index
    assert A.nearest_pattern(x, X, (5, 6)) == (1.0, 1)
    assert A.nearest_pattern(x, X, (0, 4)) == (0.75, 0)  # the 0 counts as a mismatch


def test_empty_batch():
    M = A.learn([[1, -1, 1]])
    states, steps, status = A.recall_batch(M, np.empty((0, 3), np.int8))
    assert states.shape == (0, 3) and steps.shape == status.shape == (0,)


# --------------------------------------------------------------------------- validation

M3 = np.eye(3)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: A.recall(np.ones((2, 3)), [1, 0]), "square"),
        (lambda: A.recall(np.ones(3), [1, 0, 1]), "square"),
        (lambda: A.recall(M3, [1, 0]), "length 2"),
        (lambda: A.recall_batch(M3, np.ones((2, 4))), "length 4"),
        (lambda: A.recall_once(M3, [1, 2, 0]), "found 2"),
        (lambda: A.recall(M3, [1, 0, 1], tol=-1e-3), "tol"),
        (lambda: A.recall(M3, [1, 0, 1], max_steps=0), "max_steps"),
        (lambda: A.recall_batch(M3, [[1, 0, 1]], max_steps=2.5), "max_steps"),
        (lambda: A.recall(np.full((3, 3), np.nan), [1, 0, 1]), "finite"),
        (lambda: A.learn([[1, 2, 0]]), "patterns must contain only -1, 0 or \\+1; found 2"),
        (lambda: A.learn([1, 0, 1]), "2-D"),
        (lambda: A.learn(np.empty((0, 3))), "at least one pattern"),
        (lambda: A.learn([[1, 0, 1]], "hebb"), "rule"),
        (lambda: A.learn_orthogonal([[0.5, 0, 1]]), "found 0.5"),
        (lambda: A.quantize([0.1], tol=-1), "tol"),
        (lambda: A.nearest_pattern([1, 0], [[1, 0, 1]]), "length 2"),
        (lambda: A.nearest_pattern([1, 0, 1], [[1, 0, 1]], (2, 2)), "segment"),
        (lambda: A.nearest_pattern([1, 0, 1], [[1, 0, 1]], (0, 4)), "segment"),
        (lambda: A.nearest_pattern_batch([[1, 0, 3]], [[1, 0, 1]]), "X must contain"),
    ],
)
def test_validation_errors(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_inputs_are_converted():
    # Float ternary input, non-contiguous M and an integer M are accepted and converted.
    X = np.array([[1.0, -1.0, 0.0, 1.0]])
    M = np.asfortranarray(A.learn(X, "correlation")).astype(np.int64)
    r = A.recall(M, X[0])
    np.testing.assert_array_equal(r.state, X[0])
    M2 = A.learn(np.array([[1, -1, 0, 1, 1, 1, 1, 1]])[:, ::2], "orthogonal")
    assert M2.flags.c_contiguous and M2.shape == (4, 4)


@SETTINGS
@given(data=memories(), rule=rules, zero_diagonal=st.booleans(), max_steps=st.integers(1, 12))
def test_clamped_recall_matches_reference(data, rule, zero_diagonal, max_steps):
    X, cues = data
    M = A.learn(X, rule, zero_diagonal=zero_diagonal)
    states, steps, status = A.recall_batch(M, cues, max_steps=max_steps, clamp=True)
    for b, cue in enumerate(cues):
        want_state, want_steps, want_status = ref_recall(M, cue, max_steps=max_steps,
                                                        clamp=True)
        np.testing.assert_array_equal(states[b], want_state)
        assert (int(steps[b]), int(status[b])) == (want_steps, want_status)
        single = A.recall(M, cue, max_steps=max_steps, clamp=True)
        np.testing.assert_array_equal(single.state, want_state)
        # the known elements of the cue are never changed
        known = cue != 0
        np.testing.assert_array_equal(states[b][known], cue[known])
