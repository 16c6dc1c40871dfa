"""`hexgait learn demo` (docs/learning.md): a memory learned from recorded runs."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hexgait.config import load_config, with_overrides
from hexgait.gait.demonstration import (
    Demonstration,
    DemonstrationError,
    learn_from_demonstrations,
    servo_stride,
    simplest_between,
    transitions_of,
)
from hexgait.gait.memory import GaitMemory
from hexgait.gait.patterns import PatternCodec, build_patterns
from hexgait.names import LEGS
from hexgait.study.experiments.learn_demo import (
    check_memory,
    learn_demo,
    read_demonstration,
    rebuild_command,
)
from hexgait.study.experiments.learning_targets import agreement, commands, in_world_of

REPO = Path(__file__).resolve().parents[1]
HEXGAIT = [sys.executable, "-m", "hexgait.cli"]


# -- synthetic demonstrations (no physics) ---------------------------------------------------


def _table_demo(cycles_far: int, near_after: int, near_m: float = 0.2, far_m: float = 0.8,
                period: float = 0.3, source: str = "synthetic") -> Demonstration:
    """The default gait table played as the tripod plays it: the forward cycle while the
    distance reads far, the turning cycle (entered at the shared pose F4 = T1) once it reads
    near; the touch is the pose's down feet."""
    cfg = load_config()
    codec = PatternCodec.from_layout(cfg.layout)
    fwd, turn = cfg.gaits
    poses_f = [codec.pose_angles({leg: fwd.legs[leg][k] for leg in LEGS}) for k in range(4)]
    poses_t = [codec.pose_angles({leg: turn.legs[leg][k] for leg in LEGS}) for k in range(4)]
    sequence = [poses_f[k % 4] for k in range(4 * cycles_far)]  # F1 F2 F3 F4 ...
    distance = [far_m] * len(sequence)
    for k in range(near_after):
        sequence.append(poses_t[(k + 1) % 4])  # T2 T3 T4 T1 ...
        distance.append(near_m)
    # row k commands sequence[k + 1] from sequence[k]
    angles = np.array(sequence[:-1])
    command = np.array(sequence[1:])
    lift = np.array([[a[2 * i + 1] > 0.2 for i in range(6)] for a in angles])
    touch = ~lift
    t = np.arange(len(angles)) * period
    # the reading that decides each row: near from the row that leaves F4 for T2
    dist = np.array(distance[1:])
    return Demonstration(source, t, angles, command, touch, dist)


def test_the_table_played_back_is_learned_back_as_the_table():
    demo = _table_demo(cycles_far=6, near_after=12)
    learned = learn_from_demonstrations([demo], load_config().layout)
    codec = PatternCodec.from_layout(learned.layout)
    got = build_patterns(learned.gaits, codec).matrix
    want = build_patterns(load_config().gaits, PatternCodec.from_layout(load_config().layout))
    # the same 8 patterns (in some order): F1..F4 clear, T1..T4 near
    assert sorted(map(bytes, got)) == sorted(map(bytes, want.matrix))
    assert learned.resolution.by_majority == 0 and learned.resolution.overruled == 0
    assert learned.phase_s == pytest.approx(0.3)
    assert [g.name for g in learned.gaits] == ["walk", "turn"]


def test_a_rule_between_the_layouts_thresholds_grows_the_distance_code():
    # the demonstrator turns below 0.35 m: readings of 0.32 m demand T2 at F4, which the
    # paper's code (0.30, 0.10) reads as clear, like the F4 -> F1 of 0.4 m and farther
    demo = _table_demo(cycles_far=6, near_after=12, near_m=0.32, far_m=0.4)
    learned = learn_from_demonstrations([demo], load_config().layout)
    assert learned.resolution.grown_thresholds_m == [0.4]
    demo = _table_demo(cycles_far=6, near_after=12, near_m=0.32, far_m=0.36)
    learned = learn_from_demonstrations([demo], load_config().layout)
    assert learned.resolution.grown_thresholds_m == [0.35]
    seg = next(s for s in learned.layout.segments if s.kind == "distance")
    assert sorted(seg.thresholds_m) == [0.1, 0.3, 0.35]


@pytest.mark.parametrize(("low", "high", "want"), [
    (0.32, 0.36, 0.35), (0.2, 0.41, 0.4), (0.341, 0.349, 0.345), (0.3461, 0.3469, 0.3465),
    (0.5, 0.5004, 0.5002)])
def test_the_simplest_threshold_lies_between_the_readings(low, high, want):
    t = simplest_between(low, high)
    assert t == pytest.approx(want) and low < t <= high


def test_a_conflict_nothing_separates_is_settled_by_majority():
    demo = _table_demo(cycles_far=6, near_after=0)
    # at one F4 row, a different next pose (F2) under the same cue
    command = demo.command.copy()
    f4_rows = [k for k in range(len(command)) if np.allclose(command[k], demo.angles[0])]
    command[f4_rows[2]] = demo.command[0]
    odd = Demonstration("odd", demo.t, demo.angles, command, demo.touch, demo.distance_m)
    learned = learn_from_demonstrations([odd], load_config().layout, min_pose_count=1)
    r = learned.resolution
    assert r.by_majority >= 1 and r.overruled >= 1
    assert r.grown_thresholds_m == []  # one far reading against many: nothing to split at


def test_servo_stride_is_the_servos_time_between_levels():
    layout = load_config().layout  # 40 degrees of swing at 428 deg/s: 0.093 s
    fast = _table_demo(3, 0, period=0.05)
    slow = _table_demo(3, 0, period=0.3)
    assert servo_stride([fast], layout, 428.0) == 2
    assert servo_stride([slow], layout, 428.0) == 1
    assert servo_stride([fast], layout, 100.0) == 8


def test_a_pose_seen_once_is_passed_over():
    demo = _table_demo(cycles_far=6, near_after=0)
    command = demo.command.copy()
    command[5, 0] = -command[5, 0]  # one row swings L1 the other way
    blip = Demonstration("blip", demo.t, demo.angles, command, demo.touch, demo.distance_m)
    poses = {tr.next for tr in transitions_of(blip, load_config().layout)}
    assert len(poses) == 5  # the table's 4 and the blip
    learned = learn_from_demonstrations([blip], load_config().layout)
    assert learned.resolution.rare_poses == 1
    assert sum(len(g.patterns) for g in learned.gaits) == 4


def test_bad_demonstrations_are_refused_with_a_reason():
    demo = _table_demo(2, 0)
    with pytest.raises(DemonstrationError, match="at least 2"):
        Demonstration("x", demo.t[:1], demo.angles[:1], demo.command[:1], demo.touch[:1],
                      demo.distance_m[:1])
    held = np.repeat(demo.angles[:1], len(demo.t), axis=0)
    still = Demonstration("still", demo.t, held, held.copy(), demo.touch, demo.distance_m)
    with pytest.raises(DemonstrationError, match="never changes"):
        learn_from_demonstrations([still], load_config().layout)
    with pytest.raises(DemonstrationError, match="side segment"):
        learn_from_demonstrations([demo], load_config(REPO / "configs" / "irregular.yaml").layout)


# -- from recorded runs -------------------------------------------------------------------------


def _short(path: Path, steps: int):
    return with_overrides(load_config(path), {"simulation.recall_steps": steps,
                                              "randomization.in_simulate": True})


@pytest.fixture(scope="module")
def tripod_runs(tmp_path_factory):
    """Two tripod demonstrations in the basic-motion world, 40 recalls (it turns at 19)."""
    from hexgait.study.experiments.simulate import simulate

    out = tmp_path_factory.mktemp("tripod")
    cfg = _short(REPO / "configs" / "learned" / "demos" / "tripod.yaml", 40)
    return [simulate(cfg.model_copy(update={"seed": s}), out, echo=lambda _: None)
            for s in (100, 101)]


def test_the_tripod_learned_from_its_runs_commands_its_poses(tripod_runs, tmp_path):
    out, run = learn_demo(tripod_runs, tmp_path / "tripod.yaml", runs_dir=tmp_path,
                          echo=lambda _: None)
    learned = load_config(out)
    check = check_memory(learned)
    assert check.fixed_points == check.patterns and check.rank == check.patterns
    demo = _short(REPO / "configs" / "learned" / "demos" / "tripod.yaml", 40)
    # held-out seeds, the learned memory in the demonstrator's world
    result = agreement(demo, in_world_of(learned, demo), [500, 501])
    assert [r.first_difference for r in result] == [None, None]
    assert all(r.agreeing == 40 for r in result)
    # the header records the command, the inputs and the run folder
    assert rebuild_command(out).startswith("hexgait learn demo ")
    text = out.read_text()
    assert str(run) in text and "seed 100" in text and "seed 101" in text
    assert (run / "transitions.csv").read_text().count("\n") > 40


def test_learning_twice_gives_the_same_memory(tripod_runs, tmp_path):
    a, _ = learn_demo(tripod_runs, tmp_path / "a.yaml", runs_dir=tmp_path, echo=lambda _: None)
    b, _ = learn_demo(tripod_runs, tmp_path / "b.yaml", runs_dir=tmp_path, echo=lambda _: None)

    def body(p):
        return [line for line in p.read_text().splitlines() if not line.startswith("#")]

    assert body(a) == body(b)
    assert np.array_equal(GaitMemory.from_config(load_config(a)).matrix,
                          GaitMemory.from_config(load_config(b)).matrix)


def test_a_virtual_robot_session_is_learned_back(tmp_path):
    """run-robot against the virtual robot (lockstep): the memory learned from that session's
    folder walks the same session's gait in a new session."""
    from hexgait.hardware.calibration import HardwareSettings, load_calibration
    from hexgait.hardware.session import run_robot
    from hexgait.hardware.virtual.robot import Lockstep, sim_virtual_robot

    cal = load_calibration(REPO / "configs" / "calibration")

    def session(cfg, out):
        robot = sim_virtual_robot(cfg, cal)
        ls = Lockstep(robot)
        return run_robot(cfg, HardwareSettings(), cal, "lockstep", out_dir=out,
                         transport=ls.pc_end, clock=ls.clock, sleep=ls.sleep,
                         echo=lambda _: None)

    cfg = with_overrides(load_config(), {"simulation.recall_steps": 30})
    first = session(cfg, tmp_path / "a")
    out, _ = learn_demo([first], tmp_path / "session.yaml", runs_dir=tmp_path,
                        echo=lambda _: None)
    learned = in_world_of(load_config(out), cfg)
    second = session(learned, tmp_path / "b")
    a, _, _ = read_demonstration(first)
    b, _, _ = read_demonstration(second)
    codec = PatternCodec.from_layout(cfg.layout)
    # the same poses, in the same order, in the two sessions (the codes of the commands)
    assert len(a.command) == len(b.command) == 30
    assert np.array_equal(codec.encode_angles(np.nan_to_num(a.command)),
                          codec.encode_angles(np.nan_to_num(b.command)))


def test_a_cli_learns_and_refuses_bad_input(tripod_runs, tmp_path):
    out = tmp_path / "m.yaml"
    ok = subprocess.run([*HEXGAIT, "learn", "demo", str(tripod_runs[0]), "--out", str(out),
                         "--runs", str(tmp_path)], capture_output=True, text=True, cwd=REPO)
    assert ok.returncode == 0, ok.stderr
    assert "fixed points" in ok.stdout and out.is_file()
    valid = subprocess.run([*HEXGAIT, "validate", str(out)], capture_output=True, text=True)
    assert valid.returncode == 0, valid.stderr
    slow = tmp_path / "slow.yaml"
    ok = subprocess.run([*HEXGAIT, "learn", "demo", str(tripod_runs[0]), "--out", str(slow),
                         "--runs", str(tmp_path), "--stride", "2", "--touch", "sensed"],
                        capture_output=True, text=True, cwd=REPO)
    assert ok.returncode == 0, ok.stderr
    recorded = rebuild_command(slow)
    assert "--touch sensed" in recorded and "--stride 2" in recorded
    assert load_config(slow).simulation.phase_s == pytest.approx(0.6)  # 2 periods of 0.3 s
    cases = [
        (["learn", "demo", str(tripod_runs[0]), "--out", str(out)], "exists"),
        (["learn", "demo", str(tmp_path / "nowhere"), "--out", str(tmp_path / "n.yaml")],
         "no such run folder"),
        (["learn", "demo", str(tripod_runs[0]), "--out", str(tmp_path / "t.yaml"),
          "--touch", "maybe"], "--touch 'maybe'"),
    ]
    for args, message in cases:
        bad = subprocess.run([*HEXGAIT, *args], capture_output=True, text=True,
                             cwd=tmp_path)
        assert bad.returncode == 2
        lines = bad.stderr.strip().splitlines()
        assert len(lines) == 1 and message in lines[0] and "Traceback" not in bad.stderr


def test_learned_gaits_need_the_memory():
    """A baseline plays tables in phase order; a learned gait's transitions are refused."""
    from hexgait.reading import ConfigError

    path = REPO / "configs" / "learned" / "tripod_demo.yaml"
    with pytest.raises(ConfigError, match=r"gaits\[0\]\.next"):
        with_overrides(load_config(path), {"controller.kind": "tripod"})


def test_the_committed_learned_tripod_replays_the_tripod():
    """configs/learned/tripod_demo.yaml (10 demonstrations) in the basic-motion world: the
    nominal robot commands the tripod's poses at every recall (docs/learning.md has the 30
    held-out randomized seeds)."""
    demo = load_config(REPO / "configs" / "learned" / "demos" / "tripod.yaml")
    learned = in_world_of(load_config(REPO / "configs" / "learned" / "tripod_demo.yaml"), demo)
    a, b = commands(demo), commands(learned)
    assert len(a) == len(b) == 120
    assert np.allclose(a, b, equal_nan=True)


def test_null_removes_a_default_layout_variable(tmp_path):
    """A layout of other variables drops the default's with null (config.md): the learned
    CPG's two-tripods layout has no tripod_lift, and a null elsewhere is no removal."""
    cfg = load_config(REPO / "configs" / "learned" / "two_tripods_layout.yaml")
    assert "tripod_lift" not in cfg.layout.variables
    assert {"a_lift", "b_lift"} <= set(cfg.layout.variables)
    kept = tmp_path / "kept.yaml"
    kept.write_text("sensors:\n  touch_faults:\n    legs: null\n")
    assert load_config(kept).sensors.touch_faults.legs is None


def test_learn_record_makes_one_randomized_run_a_seed(tmp_path):
    ok = subprocess.run([*HEXGAIT, "learn", "record", "configs/learned/demos/tripod.yaml",
                         "--seeds", "2", "--first-seed", "7", "--out", str(tmp_path)],
                        capture_output=True, text=True, cwd=REPO)
    assert ok.returncode == 0, ok.stderr
    folders = sorted(p for p in tmp_path.iterdir() if p.is_dir())
    assert len(folders) == 2 and "seed 7:" in ok.stdout and "seed 8:" in ok.stdout
    (a, ca, ma), (b, cb, mb) = (read_demonstration(f) for f in folders)
    assert (ma["seed"], mb["seed"]) == (7, 8)
    assert ca.randomization.in_simulate and cb.randomization.in_simulate
    assert len(a.t) == 120 and not np.array_equal(a.angles, b.angles)  # two robots


def test_progress_ratio_pairs_seeds_and_brackets_the_ratio():
    from hexgait.study.experiments.learning_targets import progress_ratio

    rng = np.random.default_rng(3)
    base = rng.uniform(0.4, 0.6, 30)
    rows = [{"controller": c, "terrain": "flat", "fault": "none", "seed": str(s),
             "progress_m": str(v)}
            for s, b in enumerate(base) for c, v in (("ref", b), ("fast", 1.5 * b))]
    rows.append({"controller": "fast", "terrain": "flat", "fault": "none", "seed": "99",
                 "progress_m": "9.0"})  # no partner: left out
    r = progress_ratio(rows, "fast", "ref", "flat")
    assert r.seeds == 30 and r.ratio == pytest.approx(1.5)
    assert r.low <= 1.5 <= r.high and r.high - r.low < 1e-6  # exactly 1.5x on every seed
    with pytest.raises(ValueError, match="share 0 seed"):
        progress_ratio(rows, "fast", "ref", "slope")
