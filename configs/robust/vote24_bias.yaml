# Issue 12, the paper's size (24 elements, 8 patterns, orthogonal method): the six per-foot
# touch elements become ONE tripod vote (0 on a tie); the distance segment keeps one 0.30 m
# obstacle bit, as in the default, and fills the freed elements with six 0.10 m bits, which
# the stored gaits never set: a constant (bias) that keeps the cue block at rank 8 without
# giving the distance more weight. Layout 8 + 1 + 7 + 8 = 24. docs/robustness.md.
layout:
  segments:
    - {name: current_angles, kind: angles, time: current}
    - name: touch
      kind: touch
      groups: [{L1: 1, R2: 1, L3: 1, R1: -1, L2: -1, R3: -1}]
    - {name: distance, kind: distance, thresholds_m: [0.30, 0.10, 0.10, 0.10, 0.10, 0.10, 0.10]}
    - {name: next_angles, kind: angles, time: next}
