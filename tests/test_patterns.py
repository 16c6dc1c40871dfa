"""The default gait memory: the properties (a)-(f) of issue 2, and the state <-> code mapping."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hexgait.config import load_config
from hexgait.gait import analysis, associatron
from hexgait.gait.memory import GaitMemory
from hexgait.gait.patterns import RobotState
from hexgait.names import JOINTS, LEGS, TRIPOD_A

REPO = __import__("pathlib").Path(__file__).resolve().parents[1]


def test_default_is_24_by_24_with_8_patterns(memory):
    assert memory.size == 24
    assert memory.matrix.shape == (24, 24)
    assert memory.patterns.names == ("F1", "F2", "F3", "F4", "T1", "T2", "T3", "T4")


def test_a_stored_set_and_cue_block_have_full_rank(memory):
    report = analysis.ranks(memory)
    assert report.stored_rank == 8
    assert report.cue_rank == 8


def test_b_every_stored_pattern_is_a_fixed_point(memory):
    assert analysis.fixed_points(memory) == [True] * 8
    # The projector reproduces each pattern exactly, with no crosstalk.
    np.testing.assert_allclose(memory.matrix @ memory.patterns.matrix.T,
                               memory.patterns.matrix.T, atol=1e-12)


def test_c_the_cue_alone_completes_the_next_angles(memory):
    seg = memory.codec.next_angles.slice
    for i, completion in enumerate(analysis.completions(memory)):
        np.testing.assert_array_equal(completion.state[seg], memory.patterns.matrix[i, seg])
        assert completion.status == associatron.FIXED_POINT
        assert completion.similarity == 1.0


@pytest.mark.parametrize("start", ["F1", "F3", "T1", "T4"])
def test_d_gait_cycles_follow_from_recall_alone(memory, start):
    i = memory.patterns.index(start)
    gait = [n for n, g in zip(memory.patterns.names, memory.patterns.gait_of, strict=True)
            if g == memory.patterns.gait_of[i]]
    k = gait.index(start)
    expected = [gait[(k + t) % len(gait)] for t in range(9)]
    assert analysis.cycle_sequence(memory, i, 9) == expected


def test_e_obstacle_switches_to_turning_and_clear_back(memory):
    obstacle = analysis.gait_distance(memory, "turn_left")
    clear = analysis.gait_distance(memory, "forward")
    to_turn = {n: analysis.switch_recalls(memory, memory.patterns.index(n), obstacle)
               for n in ("F1", "F2", "F3", "F4")}
    to_forward = {n: analysis.switch_recalls(memory, memory.patterns.index(n), clear)
                  for n in ("T1", "T2", "T3", "T4")}
    # At the pose both gaits share (F4 = T1) the distance alone decides, in one recall; from
    # the other poses the walk carries on until it reaches that pose (docs/patterns.md).
    assert to_turn == {"F1": 4, "F2": 3, "F3": 2, "F4": 1}
    assert to_forward == {"T1": 1, "T2": 4, "T3": 3, "T4": 2}
    assert sum(v <= 3 for v in to_turn.values()) == 3


def test_e_switch_at_the_shared_pose_is_a_complete_recall(memory):
    f4, t1 = memory.patterns.index("F4"), memory.patterns.index("T1")
    cue = memory.cue_of(f4)
    cue[memory.codec.distance.slice] = memory.patterns.matrix[t1, memory.codec.distance.slice]
    completion = memory.recall(cue)
    assert completion.steps <= 3
    assert memory.pattern_name(completion.nearest) == "T1"
    assert completion.similarity == 1.0


def test_f_correlation_learning_fails_fixed_points_or_completion(config):
    corr = GaitMemory.from_config(config.model_copy(
        update={"memory": config.memory.model_copy(update={"learning": "correlation"})}))
    fixed = analysis.fixed_points(corr)
    completed = analysis.completes_exactly(corr)
    assert not (all(fixed) and all(completed))
    assert sum(completed) < 8


def test_the_tripod_trap_config_is_rank_deficient_and_completes_nothing():
    memory = GaitMemory.from_config(load_config(REPO / "configs" / "naive_tripod24.yaml"))
    assert memory.size == 24
    x = memory.patterns.matrix.astype(int)
    # F1 + F3 = F2 + F4 on the cue block, the linear dependence REFERENCE section 3 measured.
    cue = slice(0, memory.codec.cue_size)
    np.testing.assert_array_equal(x[0, cue] + x[2, cue], x[1, cue] + x[3, cue])
    assert analysis.ranks(memory).cue_rank < 8
    assert sum(analysis.completes_exactly(memory)) == 0


def test_noise_table_is_exact_without_noise_and_degrades(memory):
    rows = analysis.noise_table(memory, 3, samples=50, seed=1)
    assert rows[0].next_exact == 1.0 and rows[0].pattern_exact == 1.0
    assert rows[0].cues == 8
    assert rows[1].cues == 8 * memory.codec.cue_size  # every single flip is tried
    exact = [r.next_exact for r in rows]
    assert exact[3] < exact[0]
    assert all(0.0 <= e <= 1.0 for e in exact)


# -- the state <-> code mapping ---------------------------------------------------------------


def test_stored_poses_encode_to_their_codes(memory):
    codec = memory.codec
    for i in range(8):
        state = analysis.pose_state(memory, i, memory.gaits[i // 4].distance_m)
        np.testing.assert_array_equal(codec.encode_state(state)[: codec.cue_size],
                                      memory.patterns.matrix[i, : codec.cue_size])
        # decode -> encode is the identity on a stored code
        again = codec.encode_state(codec.decode_state(memory.patterns.matrix[i]))
        np.testing.assert_array_equal(again[: codec.cue_size],
                                      memory.patterns.matrix[i, : codec.cue_size])


def test_next_angles_decode_to_the_next_pose(memory):
    for i in range(8):
        target = memory.codec.decode_next(memory.patterns.matrix[i])
        np.testing.assert_allclose(target,
                                   memory.codec.pose_angles(memory.patterns.next_poses[i]))


def test_unknown_code_elements_decode_to_nan(memory):
    code = np.zeros(memory.codec.next_angles.size, dtype=np.int8)
    assert np.isnan(memory.codec.decode_angles(code)).all()


def test_angles_in_the_dead_band_read_unknown(memory):
    a = memory.codec.layout.angles
    mid_lift = np.radians((a.lift_up_deg + a.lift_down_deg) / 2)
    angles = np.zeros(len(JOINTS))
    angles[1::2] = mid_lift  # all lift joints at the midpoint
    signs = memory.codec.joint_signs(angles)
    assert (signs[1::2] == 0).all()
    assert memory.codec.encode_angles(angles)[0] == 0  # tripod_lift: no information


def test_distance_thermometer(memory):
    codec = memory.codec
    assert list(codec.encode_distance(0.8)) == [-1, -1]
    assert list(codec.encode_distance(0.2)) == [1, -1]
    assert list(codec.encode_distance(0.05)) == [1, 1]
    assert list(codec.encode_distance(float("nan"))) == [0, 0]
    assert codec.decode_distance(np.array([1, -1])) == (0.10, 0.30)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.sampled_from(["UF", "UB", "DF", "DB"]), min_size=6, max_size=6),
       st.floats(0.0, 2.0))
def test_any_tripod_pose_round_trips(memory, states, distance):
    """A pose whose legs keep the tripod structure (B the mirror of A in lift) survives
    angles -> code -> angles exactly."""
    pose = dict(zip(LEGS, states, strict=True))
    lift_a = pose["L1"][0]
    for leg in LEGS:  # force a tripod: A legs share a lift, B legs the other one
        up = (lift_a == "U") == (leg in TRIPOD_A)
        pose[leg] = ("U" if up else "D") + pose[leg][1]
    # swings inside a unit must agree for the code to carry them
    pose["L3"] = pose["L3"][0] + pose["L1"][1]
    pose["R3"] = pose["R3"][0] + pose["R1"][1]
    codec = memory.codec
    angles = codec.pose_angles(pose)
    code = codec.encode_angles(angles)
    np.testing.assert_allclose(codec.decode_angles(code), angles)
    state = RobotState(angles, np.zeros(6, bool), distance)
    low, high = codec.decode_distance(codec.encode_state(state)[codec.distance.slice])
    assert low <= distance < high


def test_without_a_shared_pose_the_obstacle_never_switches():
    memory = GaitMemory.from_config(load_config(REPO / "configs" / "turn_without_shared_pose.yaml"))
    assert analysis.completes_exactly(memory) == [True] * 8
    obstacle = analysis.gait_distance(memory, "turn_left")
    assert [analysis.switch_recalls(memory, i, obstacle) for i in range(4)] == [None] * 4
