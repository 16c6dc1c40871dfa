# hexgait learned memory (hexgait learn demo; docs/learning.md)
# command: hexgait learn demo /tmp/rec/tripod10/simulate-20261222T024243Z /tmp/rec/tripod10/simulate-20261222T024247Z /tmp/rec/tripod10/simulate-20261222T024251Z /tmp/rec/tripod10/simulate-20261222T024255Z /tmp/rec/tripod10/simulate-20261222T024258Z /tmp/rec/tripod10/simulate-20261222T024302Z /tmp/rec/tripod10/simulate-20261222T024306Z /tmp/rec/tripod10/simulate-20261222T024309Z /tmp/rec/tripod10/simulate-20261222T024313Z /tmp/rec/tripod10/simulate-20261222T024316Z --out configs/learned/tripod_demo.yaml
# input: /tmp/rec/tripod10/simulate-20261222T024243Z (seed 100; made by: learn record configs/learned/demos/tripod.yaml --seeds 10 --first-seed 100 --out /tmp/rec/tripod10) joints.csv sha256 8f8d528383afab23
# input: /tmp/rec/tripod10/simulate-20261222T024247Z (seed 101; made by: learn record configs/learned/demos/tripod.yaml --seeds 10 --first-seed 100 --out /tmp/rec/tripod10) joints.csv sha256 dee283e549440848
# input: /tmp/rec/tripod10/simulate-20261222T024251Z (seed 102; made by: learn record configs/learned/demos/tripod.yaml --seeds 10 --first-seed 100 --out /tmp/rec/tripod10) joints.csv sha256 87c346d4ead2ace4
# input: /tmp/rec/tripod10/simulate-20261222T024255Z (seed 103; made by: learn record configs/learned/demos/tripod.yaml --seeds 10 --first-seed 100 --out /tmp/rec/tripod10) joints.csv sha256 7568f6144cfaa966
# input: /tmp/rec/tripod10/simulate-20261222T024258Z (seed 104; made by: learn record configs/learned/demos/tripod.yaml --seeds 10 --first-seed 100 --out /tmp/rec/tripod10) joints.csv sha256 8402a5456567819f
# input: /tmp/rec/tripod10/simulate-20261222T024302Z (seed 105; made by: learn record configs/learned/demos/tripod.yaml --seeds 10 --first-seed 100 --out /tmp/rec/tripod10) joints.csv sha256 40b868eb7ef952f5
# input: /tmp/rec/tripod10/simulate-20261222T024306Z (seed 106; made by: learn record configs/learned/demos/tripod.yaml --seeds 10 --first-seed 100 --out /tmp/rec/tripod10) joints.csv sha256 a2d3d5e447842a79
# input: /tmp/rec/tripod10/simulate-20261222T024309Z (seed 107; made by: learn record configs/learned/demos/tripod.yaml --seeds 10 --first-seed 100 --out /tmp/rec/tripod10) joints.csv sha256 b0b8849130c9d9aa
# input: /tmp/rec/tripod10/simulate-20261222T024313Z (seed 108; made by: learn record configs/learned/demos/tripod.yaml --seeds 10 --first-seed 100 --out /tmp/rec/tripod10) joints.csv sha256 ecd36ac62185b96f
# input: /tmp/rec/tripod10/simulate-20261222T024316Z (seed 109; made by: learn record configs/learned/demos/tripod.yaml --seeds 10 --first-seed 100 --out /tmp/rec/tripod10) joints.csv sha256 e81a0143540d55bb
# run folder: /tmp/learnruns/learn-demo-20261222T024324Z
# 1200 transitions in 9 cues
# consistent: 9; split by touch: 0; by majority: 0 (0 transitions overruled)
# distance thresholds grown: 0.350 m; dead ends dropped: 0; rare poses passed over: 0
# angle elements grown: 0
# memory: 9 patterns, N = 25, rank 9, 9 fixed points; phase 0.3 s (1 of the demonstrations' control periods: --stride)
# Laid over the embedded default; use it as any config (simulate, benchmark config_file, run-robot).
memory: {learning: orthogonal, recall: iterated}
layout:
  angles: {lift_up_deg: 25.0, lift_down_deg: 0.0, swing_front_deg: 20.0, swing_back_deg: -20.0, deadband_deg: 5.0}
  variables:
    tripod_lift:
      joint: lift
      legs: {L1: 1, R2: 1, L3: 1, R1: -1, L2: -1, R3: -1}
    a_left_swing:
      joint: swing
      legs: {L1: 1, L3: 1}
    a_right_swing:
      joint: swing
      legs: {R2: 1}
    b_left_swing:
      joint: swing
      legs: {L2: 1}
    b_right_swing:
      joint: swing
      legs: {R1: 1, R3: 1}
  angle_code:
  - [tripod_lift]
  - [a_left_swing]
  - [a_right_swing]
  - [b_left_swing]
  - [b_right_swing]
  - [tripod_lift, a_left_swing]
  - [a_left_swing, a_right_swing]
  - [tripod_lift, a_left_swing, a_right_swing]
  segments:
  - {name: current_angles, kind: angles, time: current}
  - {name: touch, kind: touch, time: current}
  - name: distance
    kind: distance
    time: current
    thresholds_m: [0.35, 0.3, 0.1]
  - {name: next_angles, kind: angles, time: next}
gaits:
- name: walk
  patterns: [walk1, walk2, walk3, walk4]
  distance_m: 0.572
  legs:
    L1: [UB, UF, DF, DB]
    L2: [DF, DB, UB, UF]
    L3: [UB, UF, DF, DB]
    R1: [DF, DB, UB, UF]
    R2: [UB, UF, DF, DB]
    R3: [DF, DB, UB, UF]
  mismatch_feet: 0
  side: 0
  next: [walk2, walk3, walk4, walk1]
- name: turn
  patterns: [turn1, turn2, turn3, turn4]
  distance_m: 0.32
  legs:
    L1: [DB, DF, UF, UB]
    L2: [UF, UB, DB, DF]
    L3: [DB, DF, UF, UB]
    R1: [UF, UF, DF, DB]
    R2: [DB, DB, UB, UF]
    R3: [UF, UF, DF, DB]
  mismatch_feet: 0
  side: 0
  next: [turn2, turn3, turn4, turn1]
- name: turn_2
  patterns: [turn_21]
  distance_m: 0.29991348181212774
  legs:
    L1: [DB]
    L2: [UF]
    L3: [DB]
    R1: [UF]
    R2: [DB]
    R3: [UF]
  mismatch_feet: 0
  side: 0
  next: [turn2]
start: {pose: walk1}
simulation: {phase_s: 0.3, recall_steps: 120}
