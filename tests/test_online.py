"""Learning on line (hexgait.gait.online, GaitMemory.add_pattern, the teacher loop): Greville's
recursion against the batch pseudo-inverse, its refusals, and a memory taught to walk."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st

from hexgait.config import load_config
from hexgait.gait import associatron as A
from hexgait.gait import online
from hexgait.gait.patterns import PatternCodec, build_patterns

SETTINGS = settings(max_examples=60, deadline=None)
EXACT = 1e-12  # max abs difference to the batch SVD


def oracle_rank(rows: list[np.ndarray], n: int) -> int:
    """The rank of a list of patterns by NumPy's SVD (its own default cutoff)."""
    return int(np.linalg.matrix_rank(np.array(rows, dtype=float))) if rows else 0


@st.composite
def pattern_streams(draw, max_n: int = 128):
    """(N, patterns in order): random +-1 or ternary rows, P up to N + 2 (often N - 1 and
    beyond, so that the memory fills), with dependent rows mixed in (repeats, negations,
    (a +- b) / 2 of +-1 rows, sums of rows of disjoint support) so that refusals happen; the
    bulk comes from a seeded NumPy generator."""
    n = draw(st.integers(2, max_n))
    p = draw(st.one_of(st.integers(1, n + 2), st.sampled_from([n - 1, n, n + 2])))
    kind = draw(st.sampled_from(["pm1", "ternary", "sparse"]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    zero = {"pm1": 0.0, "ternary": 1 / 3, "sparse": 0.8}[kind]
    dependent_share = draw(st.sampled_from([0.0, 0.2, 0.5]))
    rows: list[np.ndarray] = []
    for _ in range(p):
        x = None
        if rows and rng.random() < dependent_share:
            a = rows[rng.integers(len(rows))]
            b = rows[rng.integers(len(rows))]
            how = rng.integers(4)
            if how == 0:
                x = a.copy()
            elif how == 1:
                x = -a
            elif how == 2 and np.all(np.abs(a) == 1) and np.all(np.abs(b) == 1):
                x = ((a + rng.choice([-1, 1]) * b) // 2).astype(np.int8)
            elif how == 3 and not np.any((a != 0) & (b != 0)):
                x = (a + b).astype(np.int8)
        if x is None:
            x = rng.choice(np.array([-1, 1], np.int8), n)
            x[rng.random(n) < zero] = 0
        rows.append(x.astype(np.int8))
    return n, rows


def test_the_first_pattern_gives_its_own_projector():
    x = np.array([1, -1, 0, 1], np.int8)
    M = online.add_pattern(online.empty_memory(4), x)
    assert np.abs(M - np.outer(x, x) / 3).max() < EXACT
    assert online.rank_of(M) == 1


@SETTINGS
@given(pattern_streams())
def test_one_by_one_equals_the_batch_pseudo_inverse(stream):
    n, rows = stream
    M = online.empty_memory(n)
    accepted: list[np.ndarray] = []
    for i, x in enumerate(rows):
        grows = oracle_rank([*accepted, x], n) > len(accepted)
        try:
            new = online.add_pattern(M, x, name=f"x{i}")
        except online.DependentPattern as exc:
            assert not grows, f"x{i} refused as dependent with residual {exc.residual:.3g}"
            assert exc.fixed_point and f"'x{i}'" in str(exc) and exc.consistent is None
            event("refused: dependent")
            continue
        except online.MemoryFull as exc:
            assert grows and len(accepted) == n - 1 and exc.rank == n - 1
            event("refused: full")
            continue
        assert grows and len(accepted) < n - 1, f"x{i} accepted"
        M = new
        accepted.append(x)
        assert np.abs(M - M.T).max() == 0.0  # re-symmetrised
    assert online.rank_of(M) == len(accepted)
    if accepted:
        assert np.abs(M - A.learn_orthogonal(np.array(accepted))).max() <= EXACT
        # every stored pattern is a fixed point, as with the batch memory
        for x in accepted:
            assert np.array_equal(A.recall_once(M, x), x)
    else:
        assert not M.any()


@pytest.mark.parametrize("n", [24, 64, 128])
@pytest.mark.parametrize("zero", [0.0, 1 / 3])
def test_n_minus_one_additions_at_the_largest_sizes(n, zero):
    rng = np.random.default_rng(n)
    X = rng.choice(np.array([-1, 1], np.int8), (n - 1, n))
    X[rng.random(X.shape) < zero] = 0
    M, outcome = online.learn_one_by_one(X)
    kept = X[list(outcome.added)]
    assert len(outcome.added) == np.linalg.matrix_rank(X.astype(float))
    assert np.abs(M - A.learn_orthogonal(kept)).max() <= EXACT
    # and the N-th independent pattern would make it the identity: refused
    extra = rng.choice(np.array([-1, 1], np.int8), n)
    if len(outcome.added) == n - 1:
        with pytest.raises(online.MemoryFull, match="full"):
            online.add_pattern(M, extra)


@pytest.mark.parametrize("path", [None, "configs/irregular.yaml"])
def test_the_repo_pattern_sets_added_in_order(path):
    config = load_config(path)
    codec = PatternCodec.from_layout(config.layout)
    stored = build_patterns(config.gaits, codec)
    M, outcome = online.learn_one_by_one(stored.matrix, names=stored.names,
                                         unknown=codec.next_angles.slice)
    assert outcome.added == tuple(range(len(stored.names))) and not outcome.refused
    assert np.abs(M - A.learn_orthogonal(stored.matrix)).max() <= EXACT
    # each again: dependent, a fixed point, and consistent (its cue recalls its next part)
    for name, x in zip(stored.names, stored.matrix, strict=True):
        with pytest.raises(online.DependentPattern) as info:
            online.add_pattern(M, x, name=name, unknown=codec.next_angles.slice)
        assert info.value.consistent and info.value.fixed_point
        assert f"pattern {name!r} refused" in str(info.value) and "consistent" in str(info.value)


def test_dependent_and_contradictory():
    # x = a - b - c lies in the span, but the recall from its cue (last two elements
    # unknown) gives another last part: the stored patterns imply another next pose
    X = np.array([[-1, 1, -1, -1, 1], [0, -1, -1, 0, 1], [0, 1, -1, -1, 1]], np.int8)
    x = np.array([-1, 1, 1, 0, -1], np.int8)
    assert np.array_equal(X[0] - X[1] - X[2], x)
    M = A.learn_orthogonal(X)
    with pytest.raises(online.DependentPattern) as info:
        online.add_pattern(M, x, name="odd", unknown=slice(3, 5))
    exc = info.value
    assert exc.reason == "dependent" and exc.consistent is False and exc.fixed_point
    assert exc.residual < 1e-14 and exc.rank == 3 and exc.size == 5
    assert "'odd'" in str(exc) and "contradictory" in str(exc) and "1 of 2" in str(exc)
    assert isinstance(exc, ValueError)


def test_the_memory_is_not_changed_by_an_addition_or_a_refusal():
    X = np.array([[1, -1, 1, 1], [1, 1, -1, 1]], np.int8)
    M = A.learn_orthogonal(X)
    before = M.copy()
    online.add_pattern(M, np.array([1, 1, 1, -1], np.int8))
    with pytest.raises(online.DependentPattern):
        online.add_pattern(M, X[0])
    assert np.array_equal(M, before)


def test_full_memory_is_refused_with_its_reason():
    M = online.empty_memory(3)
    M = online.add_pattern(M, np.array([1, 1, 0], np.int8))
    M = online.add_pattern(M, np.array([0, 1, 1], np.int8))
    with pytest.raises(online.MemoryFull) as info:
        online.add_pattern(M, np.array([1, 0, 1], np.int8), name="third")
    assert info.value.reason == "full" and info.value.rank == 2
    assert "'third'" in str(info.value) and "identity" in str(info.value)


@pytest.mark.parametrize(("M", "x", "kw", "match"), [
    (np.zeros((3, 3)), [1, 0], {}, "length 2"),
    (np.zeros((3, 2)), [1, 0, 1], {}, "square"),
    (np.zeros((3, 3)), [1, 2, 0], {}, "only -1, 0 or \\+1"),
    (np.full((3, 3), np.nan), [1, 0, 1], {}, "finite"),
    (np.triu(np.ones((3, 3))), [1, 0, 1], {}, "symmetric"),
    (np.diag([0.5, 0.0, 0.0]), [1, 0, 1], {}, "trace"),
    (A.learn_correlation([[1, 1, 0], [0, 1, 1]]), [1, 0, 1], {}, "projector|trace"),
    (np.zeros((3, 3)), [1, 0, 1], {"tol": -1.0}, "tol"),
    (np.zeros((3, 3)), [1, 0, 1], {"unknown": slice(2, 9, 2)}, "unknown"),
    (np.zeros((3, 3)), [1, 0, 1], {"max_steps": 0}, "max_steps"),
])
def test_bad_arguments_are_named(M, x, kw, match):
    with pytest.raises(ValueError, match=match):
        online.add_pattern(M, np.asarray(x), **kw)


def test_a_projector_in_disguise_is_refused():
    # symmetric, integer trace, but not idempotent: x^T M x != ||M x||^2
    M = np.array([[2.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="not an orthogonal projector"):
        online.add_pattern(M, np.array([1, 0, 0], np.int8))
