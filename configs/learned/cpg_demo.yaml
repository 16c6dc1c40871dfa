# hexgait learned memory (hexgait learn demo; docs/learning.md)
# command: hexgait learn demo /tmp/rec/cpg_flat/simulate-20261222T022802Z /tmp/rec/cpg_flat/simulate-20261222T022808Z /tmp/rec/cpg_flat/simulate-20261222T022813Z /tmp/rec/cpg_heightfield/simulate-20261222T022822Z /tmp/rec/cpg_heightfield/simulate-20261222T022830Z /tmp/rec/cpg_heightfield/simulate-20261222T022839Z --out configs/learned/cpg_demo.yaml --layout configs/learned/two_tripods_layout.yaml
# input: /tmp/rec/cpg_flat/simulate-20261222T022802Z (seed 100; made by: learn record configs/learned/demos/cpg_flat.yaml --seeds 3 --first-seed 100 --out /tmp/rec/cpg_flat) joints.csv sha256 d9c2d86c23c5d05d
# input: /tmp/rec/cpg_flat/simulate-20261222T022808Z (seed 101; made by: learn record configs/learned/demos/cpg_flat.yaml --seeds 3 --first-seed 100 --out /tmp/rec/cpg_flat) joints.csv sha256 3812e3b1375511bf
# input: /tmp/rec/cpg_flat/simulate-20261222T022813Z (seed 102; made by: learn record configs/learned/demos/cpg_flat.yaml --seeds 3 --first-seed 100 --out /tmp/rec/cpg_flat) joints.csv sha256 eb75be1a01515fbf
# input: /tmp/rec/cpg_heightfield/simulate-20261222T022822Z (seed 100; made by: learn record configs/learned/demos/cpg_heightfield.yaml --seeds 3 --first-seed 100 --out /tmp/rec/cpg_heightfield) joints.csv sha256 cb6aef7a82cbe7a2
# input: /tmp/rec/cpg_heightfield/simulate-20261222T022830Z (seed 101; made by: learn record configs/learned/demos/cpg_heightfield.yaml --seeds 3 --first-seed 100 --out /tmp/rec/cpg_heightfield) joints.csv sha256 9bfe46ccdec61875
# input: /tmp/rec/cpg_heightfield/simulate-20261222T022839Z (seed 102; made by: learn record configs/learned/demos/cpg_heightfield.yaml --seeds 3 --first-seed 100 --out /tmp/rec/cpg_heightfield) joints.csv sha256 ca708143ca589a5c
# run folder: /tmp/learnruns/learn-demo-20261222T041850Z
# 1219 transitions in 8 cues
# consistent: 2; split by touch: 0; by majority: 6 (144 transitions overruled)
# distance thresholds grown: none m; dead ends dropped: 0; rare poses passed over: 297
# angle elements grown: 3; a_left_swing*a_right_swing*b_left_swing; a_right_swing*b_left_swing*b_right_swing; a_left_swing*b_right_swing*a_lift
# memory: 8 patterns, N = 56, rank 8, 6 fixed points; phase 0.05 s (1 of the demonstrations' control periods: --stride)
# Laid over the embedded default; use it as any config (simulate, benchmark config_file, run-robot).
memory: {learning: orthogonal, recall: iterated}
layout:
  angles: {lift_up_deg: 25.0, lift_down_deg: 0.0, swing_front_deg: 20.0, swing_back_deg: -20.0, deadband_deg: 5.0}
  variables:
    tripod_lift: null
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
    a_lift:
      joint: lift
      legs: {L1: 1, R2: 1, L3: 1}
    b_lift:
      joint: lift
      legs: {R1: 1, L2: 1, R3: 1}
  angle_code:
  - [a_lift]
  - [b_lift]
  - [a_left_swing]
  - [a_right_swing]
  - [b_left_swing]
  - [b_right_swing]
  - [a_lift, b_lift]
  - [a_lift, a_left_swing]
  - [a_lift, a_right_swing]
  - [a_lift, b_left_swing]
  - [a_lift, b_right_swing]
  - [b_lift, a_left_swing]
  - [b_lift, a_right_swing]
  - [b_lift, b_left_swing]
  - [b_lift, b_right_swing]
  - [a_left_swing, a_right_swing]
  - [a_left_swing, b_left_swing]
  - [a_left_swing, b_right_swing]
  - [a_right_swing, b_left_swing]
  - [a_right_swing, b_right_swing]
  - [b_left_swing, b_right_swing]
  - [a_left_swing, a_right_swing, b_left_swing]
  - [a_right_swing, b_left_swing, b_right_swing]
  - [a_left_swing, b_right_swing, a_lift]
  segments:
  - {name: current_angles, kind: angles, time: current}
  - {name: touch, kind: touch, time: current}
  - name: distance
    kind: distance
    time: current
    thresholds_m: [0.3, 0.1]
  - {name: next_angles, kind: angles, time: next}
gaits:
- name: walk
  patterns: [walk1, walk2, walk3, walk4, walk5, walk6, walk7, walk8]
  distance_m: 0.72
  legs:
    L1: [UB, UF, DF, DF, DB, DB, UF, DB]
    L2: [DF, DB, DB, UB, UF, DF, DB, UF]
    L3: [UB, UF, DF, DF, DB, DB, UF, DF]
    R1: [DF, DB, DB, UB, UF, DF, DB, UF]
    R2: [UB, UF, DF, DF, DB, DB, UF, DB]
    R3: [DF, DB, DB, UB, UF, DF, DF, UF]
  mismatch_feet: 0
  side: 0
  next: [walk2, walk3, walk4, walk5, walk6, walk1, walk2, walk5]
start: {pose: walk1}
simulation: {phase_s: 0.05, recall_steps: 720}
