# Issue 12, a larger memory (63 elements, 8 patterns, orthogonal method): the angle code is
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
