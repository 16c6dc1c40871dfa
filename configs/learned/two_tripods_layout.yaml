# A layout for learning from a continuous controller (`hexgait learn demo --layout`,
# docs/learning.md): the two tripods' lifts as two variables, so a pose with both tripods
# down (the CPG's double support) has a code of its own (the paper's tripod_lift reads it
# as 0, unknown); each swing variable as in the default; every pair of variables as a
# product element, which keeps the patterns of a gait cycle linearly independent
# (docs/patterns.md). 21 angle elements; N = 21 + 6 + 2 + 21 = 50.
layout:
  variables:
    tripod_lift: null      # the default's: both tripods' lifts in one variable
    a_lift: {joint: lift, legs: {L1: 1, R2: 1, L3: 1}}
    b_lift: {joint: lift, legs: {R1: 1, L2: 1, R3: 1}}
    a_left_swing: {joint: swing, legs: {L1: 1, L3: 1}}
    a_right_swing: {joint: swing, legs: {R2: 1}}
    b_left_swing: {joint: swing, legs: {L2: 1}}
    b_right_swing: {joint: swing, legs: {R1: 1, R3: 1}}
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
