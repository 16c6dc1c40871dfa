# Issue 12, the paper's size (24 elements, 8 patterns, orthogonal method): the 24-element
# layout with the largest basins found by the random search of docs/robustness.md (single
# flips 0.867, double 0.564, against 0.719 / 0.426 for the default). Touch: one element per
# tripod (the majority of its three feet); distance: 4 obstacle bits (0.30 m) and 2 bias bits
# (0.10 m); phase features a_right*b_left, lift*b_right, lift*a_left*b_right; a quantiser
# tolerance of 0.05 (weak fields read "unknown"). 8 + 2 + 6 + 8 = 24.
memory:
  tolerance: 0.05
layout:
  angle_code:
    - [tripod_lift]
    - [a_left_swing]
    - [a_right_swing]
    - [b_left_swing]
    - [b_right_swing]
    - [a_right_swing, b_left_swing]
    - [tripod_lift, b_right_swing]
    - [tripod_lift, a_left_swing, b_right_swing]
  segments:
    - {name: current_angles, kind: angles, time: current}
    - name: touch
      kind: touch
      groups: [{L1: 1, R2: 1, L3: 1}, {R1: 1, L2: 1, R3: 1}]
    - {name: distance, kind: distance, thresholds_m: [0.30, 0.30, 0.30, 0.30, 0.10, 0.10]}
    - {name: next_angles, kind: angles, time: next}
