# Issue 12, turning right; a larger memory (63 elements, 8 patterns, orthogonal method): the angle code is
# every product of at most three of the five pose variables (5 + 10 + 10 = 25 elements: a
# Walsh code in which distinct poses differ in about half the elements), touch is one tripod
# vote, distance 9 copies of the 0.30 m bit and 3 of the 0.10 m bit. 25 + 1 + 12 + 25 = 63.
# docs/robustness.md.
layout:
  angle_code:
    - [tripod_lift]
    - [a_left_swing]
    - [a_right_swing]
    - [b_left_swing]
    - [b_right_swing]
    - [tripod_lift, a_left_swing]
    - [tripod_lift, a_right_swing]
    - [tripod_lift, b_left_swing]
    - [tripod_lift, b_right_swing]
    - [a_left_swing, a_right_swing]
    - [a_left_swing, b_left_swing]
    - [a_left_swing, b_right_swing]
    - [a_right_swing, b_left_swing]
    - [a_right_swing, b_right_swing]
    - [b_left_swing, b_right_swing]
    - [tripod_lift, a_left_swing, a_right_swing]
    - [tripod_lift, a_left_swing, b_left_swing]
    - [tripod_lift, a_left_swing, b_right_swing]
    - [tripod_lift, a_right_swing, b_left_swing]
    - [tripod_lift, a_right_swing, b_right_swing]
    - [tripod_lift, b_left_swing, b_right_swing]
    - [a_left_swing, a_right_swing, b_left_swing]
    - [a_left_swing, a_right_swing, b_right_swing]
    - [a_left_swing, b_left_swing, b_right_swing]
    - [a_right_swing, b_left_swing, b_right_swing]
  segments:
    - {name: current_angles, kind: angles, time: current}
    - name: touch
      kind: touch
      groups: [{L1: 1, R2: 1, L3: 1, R1: -1, L2: -1, R3: -1}]
    - name: distance
      kind: distance
      thresholds_m: [0.30, 0.30, 0.30, 0.30, 0.30, 0.30, 0.30, 0.30, 0.30, 0.10, 0.10, 0.10]
    - {name: next_angles, kind: angles, time: next}
# The same memory with the turning gait mirrored (turns right, clockwise). The box reaches
# 0.675 m to the robot's right (+y) of the start line but only 0.275 m to its left (-y): a
# robot that starts mid-turn (T2, T3 poses) and finishes the turn now veers toward the long
# side, where the narrow PSD beam still finds the box, not toward the short side's corner.
# Measured: the T2, T3 starts pass, most others now collide (docs/robustness.md).
gaits:
  - name: forward
    patterns: [F1, F2, F3, F4]
    distance_m: 0.80
    legs:
      L1: [UB, UF, DF, DB]
      R2: [UB, UF, DF, DB]
      L3: [UB, UF, DF, DB]
      R1: [DF, DB, UB, UF]
      L2: [DF, DB, UB, UF]
      R3: [DF, DB, UB, UF]
  - name: turn_right
    patterns: [T1, T2, T3, T4]
    distance_m: 0.20
    # T1 is the F4 pose, as in the default; right legs push forward on the ground, left legs
    # backward (the default's turn_left with the two sides' roles swapped).
    legs:
      L1: [DB, DB, UB, UF]
      R2: [DB, DF, UF, UB]
      L3: [DB, DB, UB, UF]
      R1: [UF, UB, DB, DF]
      L2: [UF, UF, DF, DB]
      R3: [UF, UB, DB, DF]
