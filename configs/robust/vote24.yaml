# Issue 12, the paper's size (24 elements, 8 patterns, orthogonal method): the six per-foot
# touch elements (all copies of -tripod_lift on flat ground) become ONE tripod vote (0 on a
# tie), and the distance segment takes the freed elements: 4 copies of the 0.30 m obstacle
# bit and 3 of the 0.10 m bit (never set by the stored gaits: a constant that keeps the
# cue block at rank 8). Layout 8 + 1 + 7 + 8 = 24. docs/robustness.md.
layout:
  segments:
    - {name: current_angles, kind: angles, time: current}
    - name: touch
      kind: touch
      groups: [{L1: 1, R2: 1, L3: 1, R1: -1, L2: -1, R3: -1}]
    - {name: distance, kind: distance, thresholds_m: [0.30, 0.30, 0.30, 0.30, 0.10, 0.10, 0.10]}
    - {name: next_angles, kind: angles, time: next}
