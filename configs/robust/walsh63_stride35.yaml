# Issue 12, target 3: walsh63 (configs/robust/walsh63.yaml) with a longer stride: the swing
# set-points at +-35 degrees instead of +-20 (the joints allow +-45; models/README.md). The
# memory, its 63 elements and its 8 patterns are walsh63's; only the angles the code stands
# for change, so every step, forward and turning, is longer. From the T2, T3 and T4 poses the
# turn the robot finishes then ends far enough left of the box's near corner to pass it
# (docs/robustness.md, "Target 3").
layout:
  angles:
    lift_up_deg: 25.0
    lift_down_deg: 0.0
    swing_front_deg: 35.0
    swing_back_deg: -35.0
    deadband_deg: 5.0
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
