"""Learning on line (hexgait.gait.online, GaitMemory.add_pattern, the teacher loop): Greville's
recursion against the batch pseudo-inverse, its refusals, and a memory taught to walk."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st

from hexgait.config import load_config, with_overrides
from hexgait.gait import associatron as A
from hexgait.gait import online
from hexgait.gait.baselines import TripodController, build_controller
from hexgait.gait.controller import GaitController
from hexgait.gait.memory import GaitMemory
from hexgait.gait.patterns import PatternCodec, build_patterns
from hexgait.hardware.calibration import HardwareSettings, load_calibration
from hexgait.hardware.session import run_robot
from hexgait.hardware.virtual.board import VirtualBoard
from hexgait.hardware.virtual.bodies import KinematicBody
from hexgait.hardware.virtual.faults import LinkFaults
from hexgait.hardware.virtual.robot import Lockstep, VirtualRobot
from hexgait.reading import ConfigError
from hexgait.runs import read_manifest
from hexgait.study.experiments.simulate import run_episode, simulate

REPO = Path(__file__).resolve().parents[1]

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


# --------------------------------------------------------------------------- GaitMemory


def test_add_pattern_returns_a_new_memory_and_leaves_the_old_one(memory):
    part = memory.keeping(["F1", "F2", "T1"])
    assert part.patterns.names == ("F1", "F2", "T1")
    assert np.abs(part.matrix - A.learn_orthogonal(memory.patterns.matrix[[0, 1, 4]])).max() \
        <= EXACT
    f3 = memory.patterns.matrix[memory.patterns.index("F3")]
    grown = part.add_pattern(f3, "F3", "forward", current_pose=memory.patterns.current_poses[2])
    assert part.patterns.names == ("F1", "F2", "T1") and len(part.patterns.matrix) == 3
    assert grown.patterns.names == ("F1", "F2", "T1", "F3")
    assert grown.patterns.gait_of[-1] == "forward"
    assert grown.patterns.current_poses[-1] == memory.patterns.current_poses[2]
    assert np.array_equal(grown.patterns.matrix[-1], f3)
    assert np.abs(grown.matrix - A.learn_orthogonal(grown.patterns.matrix)).max() <= EXACT
    assert grown.settings is part.settings and grown.codec is part.codec
    # the grown memory recalls the new pattern from its cue
    assert grown.recall(grown.cue_of(3)).nearest == 3


def test_the_whole_table_added_to_a_part_gives_the_batch_memory(memory):
    grown = memory.keeping(["T1"])
    for i, name in enumerate(memory.patterns.names):
        if name != "T1":
            grown = grown.add_pattern(memory.patterns.matrix[i], name,
                                      memory.patterns.gait_of[i])
    order = [grown.patterns.index(n) for n in memory.patterns.names]
    assert np.array_equal(grown.patterns.matrix[order], memory.patterns.matrix)
    assert np.abs(grown.matrix - memory.matrix).max() <= EXACT


def test_gait_memory_refusals(memory, config):
    with pytest.raises(online.DependentPattern) as info:
        memory.add_pattern(memory.patterns.matrix[0], "F1 again", "forward")
    assert info.value.consistent is True  # F1's cue recalls F1's next pose
    with pytest.raises(ValueError, match="new non-empty name"):
        memory.add_pattern(memory.patterns.matrix[0], "F1", "forward")
    with pytest.raises(ValueError, match="only -1, 0 or"):
        memory.add_pattern(np.full(memory.size, 2), "x", "forward")
    corr = GaitMemory.from_config(with_overrides(config, {"memory.learning": "correlation"}))
    with pytest.raises(ValueError, match="orthogonal"):
        corr.add_pattern(memory.patterns.matrix[0], "x", "forward")
    with pytest.raises(ValueError, match="no stored pattern"):
        memory.keeping(["F9"])


# --------------------------------------------------------------------------- the teacher

TURN_ONLY = {"learning.online.teacher": "tripod",
             "learning.online.start_with": ["T1", "T2", "T3", "T4"]}


def _taught(config, **overrides):
    return with_overrides(config, {**TURN_ONLY, **overrides})


def test_default_config_builds_the_memory_alone(config):
    assert config.learning.online.teacher is None and config.learning.online.start_with is None
    assert type(build_controller(config)) is GaitMemory


def test_the_tripod_follows_the_pose_it_was_commanded(config):
    tripod = TripodController.from_config(with_overrides(config, {"controller.kind": "tripod"}))
    tripod.reset(2)
    t2 = tripod.poses[1, 1]  # T2: only in the turning table
    f4 = tripod.poses[0, 3]  # F4 = T1: in both
    tripod.follow(np.stack([t2, f4]))
    assert tripod.table.tolist() == [1, 0] and tripod.phase.tolist() == [1, 3]
    tripod.follow(np.full((2, 12), np.nan))  # a held joint: no table pose, nothing changes
    assert tripod.table.tolist() == [1, 0] and tripod.phase.tolist() == [1, 3]


def test_online_config_problems(config):
    def problems(**keys):
        with pytest.raises(ConfigError) as info:
            with_overrides(config, keys)
        return " | ".join(info.value.problems)

    assert "controller.kind is 'cpg'" in problems(**{"learning.online.teacher": "tripod",
                                                     "controller.kind": "cpg"})
    assert "orthogonal" in problems(**{"learning.online.teacher": "tripod",
                                       "memory.learning": "correlation"})
    assert "no stored pattern ['X1']" in problems(**{"learning.online.start_with": ["F1", "X1"]})
    assert "fewer than the 8" in problems(**{"learning.online.max_patterns": 4})
    assert "learning.online.cue" in problems(**{"learning.online.cue": "guess"})


def test_a_teacher_runs_one_episode_at_a_time(config):
    teaching = build_controller(_taught(config))
    assert isinstance(teaching, GaitController)
    with pytest.raises(ValueError, match="one episode at a time"):
        teaching.reset(4)


@pytest.fixture(scope="module")
def tripod_episode(config):
    return run_episode(with_overrides(config, {"controller.kind": "tripod"}))


def _commands_equal(a, b) -> int:
    return sum(np.allclose(x.command, y.command) for x, y in zip(a.records, b.records,
                                                                  strict=True))


def test_taught_by_the_tripod_the_memory_walks_the_tripods_sequence_alone(config,
                                                                          tripod_episode):
    """The memory starts with the turning gait only (4 of the 8 patterns). Taught by the
    tripod in one default episode (120 recalls), it learns F1..F4 at recalls 0..3, then
    walks, turns at the box and walks on as the tripod does; the learned memory alone then
    commands the tripod's 120 poses and ends where it ends, and taught again it adds
    nothing."""
    cfg = _taught(config)
    teaching = build_controller(cfg)
    taught = run_episode(cfg, teaching)
    record = taught.learning
    assert record["added_at"] == [[0, "F1"], [1, "F2"], [2, "F3"], [3, "F4"]]
    assert record["added"] == 4 and record["patterns"] == 8
    # the other lessons: sensed cues that match no stored cue exactly (a foot switch reads
    # otherwise than the table), whose table pattern is already stored and recalled
    assert record["refused"]["dependent_contradictory"] == 0
    assert record["refused"]["full"] == record["refused"]["max_patterns"] == 0
    assert record["lessons"] == 4 + record["refused"]["dependent_consistent"]
    assert _commands_equal(taught, tripod_episode) == 120
    learned = teaching.memory
    assert type(learned) is GaitMemory and sorted(learned.patterns.names) == sorted(
        GaitMemory.from_config(config).patterns.names)
    alone = run_episode(cfg, learned)  # the learned memory, no teacher
    assert _commands_equal(alone, tripod_episode) == 120
    assert alone.summary == tripod_episode.summary
    assert alone.summary.first_turn_step == 19 and alone.summary.forward_after_turn
    again = build_controller(cfg)
    again.start = learned
    assert run_episode(cfg, again).learning["added"] == 0


def test_a_sensed_cue_teacher_confuses_the_memory(config, tripod_episode):
    """`cue: sensed` adds [sensed cue | teacher's next pose]: a foot switch that reads
    otherwise than the table makes near-duplicates of stored cues (docs/online.md). Taught
    from the turning gait, the memory learns 6 patterns (F1..F4 at recalls 0..3, T1.2 at 19,
    T2.2 at 24) and refuses contradictory ones; alone, it turns at recall 3, in the open."""
    cfg = _taught(config, **{"learning.online.cue": "sensed"})
    teaching = build_controller(cfg)
    record = run_episode(cfg, teaching).learning
    assert [step for step, _ in record["added_at"]] == [0, 1, 2, 3, 19, 24]
    assert record["refused"]["dependent_contradictory"] > 0
    alone = run_episode(cfg, teaching.memory)
    assert alone.summary.first_turn_step == 3
    assert _commands_equal(alone, tripod_episode) < 20


def test_simulate_records_the_lessons(config, tmp_path):
    cfg = with_overrides(_taught(config), {"simulation.recall_steps": 8})
    run = simulate(cfg, tmp_path, echo=lambda _: None)
    manifest = read_manifest(run)
    assert manifest["status"] == "COMPLETED"
    assert manifest["online_learning"]["added_at"] == [[0, "F1"], [1, "F2"], [2, "F3"],
                                                       [3, "F4"]]
    rows = list(csv.DictReader((run / "learning.csv").open()))
    assert [r["outcome"] for r in rows[:4]] == ["added"] * 4
    assert len(rows) == manifest["online_learning"]["lessons"]
    assert "learning.csv" in manifest["files"]


def test_run_robot_learns_on_the_virtual_board(tmp_path):
    """run-robot with a teacher, on the kinematic virtual robot: the warm-up recall's lesson
    is forgotten (reset), the walk's are in learning.csv and the manifest."""
    cal = load_calibration(REPO / "configs" / "calibration")
    robot = VirtualRobot(VirtualBoard(cal), KinematicBody(cal), LinkFaults())
    ls = Lockstep(robot)
    path = tmp_path / "online.yaml"
    path.write_text((REPO / "configs" / "online.yaml").read_text()
                    + "simulation: {recall_steps: 8}\n")
    out = run_robot(load_config(path), HardwareSettings(), cal, "lockstep", out_dir=tmp_path,
                    transport=ls.pc_end, clock=ls.clock, sleep=ls.sleep, echo=lambda _: None)
    manifest = read_manifest(out)
    assert manifest["status"] == "COMPLETED"
    learning = manifest["online_learning"]
    assert learning["added_at"][0] == [0, "F1"] and learning["start_patterns"] == [
        "T1", "T2", "T3", "T4"]
    rows = list(csv.DictReader((out / "learning.csv").open()))
    assert len(rows) == learning["lessons"] and rows[0]["step"] == "0"
    steps = list(csv.DictReader((out / "trajectory.csv").open()))
    assert [s["pattern"] for s in steps[:4]] == ["F1", "F2", "F3", "F4"]
