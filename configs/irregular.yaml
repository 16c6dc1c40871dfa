# Issue 22, sensing that pays (docs/irregular.md): the memory laid over the default for
# irregular ground and obstacle fields. Built on walsh_high (configs/rough/walsh_high.yaml:
# the degree-3 Walsh angle code, a tripod-vote touch element, 12 distance bits, 8 mismatch
# bits, gaits forward / turn_left / rough, orthogonal method), with the sensing front end
# (`sensing`, hexgait/gait/sensing.py) that reads the touch switches against the contact the
# memory expects and chooses the turn's side and length from the distance readings.
layout:
  angles:
    lift_high_deg: 40.0
  variables:
    a_high: {joint: lift_high, legs: {L1: 1, L3: 1, R2: 1}}
    b_high: {joint: lift_high, legs: {L2: 1, R1: 1, R3: 1}}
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
    - [a_high]
    - [b_high]
    - [a_high, tripod_lift]
    - [b_high, tripod_lift]
    - [a_high, a_left_swing]
    - [b_high, b_left_swing]
  segments:
    - {kind: angles, name: current_angles, time: current}
    - {groups: [{L1: 1, L2: -1, L3: 1, R1: -1, R2: 1, R3: -1}], kind: touch, name: touch}
    - {kind: distance, name: distance, thresholds_m: [0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.1, 0.1, 0.1]}
    - {at_least: [1, 1, 1, 1, 1, 1, 1, 1], feet: lifted, kind: mismatch, name: mismatch}
    # the turn's side (+1 left, -1 right, 0 none) times the angle code: sensing.turn writes
    # it, each gait stores its own
    - {elements: 31, kind: side, name: side}
    - {kind: angles, name: next_angles, time: next}
gaits:
  - name: forward
    patterns: [F1, F2, F3, F4]
    distance_m: 0.8
    legs:
      L1: [UB, UF, DF, DB]
      R2: [UB, UF, DF, DB]
      L3: [UB, UF, DF, DB]
      R1: [DF, DB, UB, UF]
      L2: [DF, DB, UB, UF]
      R3: [DF, DB, UB, UF]
  - name: turn_left
    patterns: [T1, T2, T3, T4]
    distance_m: 0.2
    side: 1
    legs:
      L1: [DB, DF, UF, UB]
      R2: [DB, DB, UB, UF]
      L3: [DB, DF, UF, UB]
      R1: [UF, UF, DF, DB]
      L2: [UF, UB, DB, DF]
      R3: [UF, UF, DF, DB]
  - name: turn_right
    # the mirror of turn_left (each leg takes its mirror leg's states): T1R starts from the
    # F2 pose (the mirror of F4), which the forward gait shares
    patterns: [T1R, T2R, T3R, T4R]
    distance_m: 0.2
    side: -1
    legs:
      R1: [DB, DF, UF, UB]
      L2: [DB, DB, UB, UF]
      R3: [DB, DF, UF, UB]
      L1: [UF, UF, DF, DB]
      R2: [UF, UB, DB, DF]
      L3: [UF, UF, DF, DB]
  - name: rough
    patterns: [R1, R2, R3, R4]
    distance_m: 0.8
    mismatch_feet: 1   # one lifted foot touching: the commonest rough reading
    legs:
      L1: [HB, HF, DF, DB]
      R2: [HB, HF, DF, DB]
      L3: [HB, HF, DF, DB]
      R1: [DF, DB, HB, HF]
      L2: [DF, DB, HB, HF]
      R3: [DF, DB, HB, HF]
sensors:
  distance:
    hold_s: 0.0   # the turn stage holds the turn (sensing.turn), not the sensor
sensing:
  touch:                    # touch trust (hexgait/gait/touch_trust.py, docs/irregular_touch.md)
    enabled: true
    lifted_max: 1           # two lifted feet touching at once: two reversed switches, mostly
    confirm_count: 3        # of the last 6 recalls (docs/irregular_touch.md: a random third
    confirm_window: 6       # of reversals confirms spuriously at 2 of 4, in the corridor too)
    stance_free_max: 0      # evidence only with every standing foot down: on a slope a lifted
                            # foot touches with a standing one free, and the high step there
                            # tips the robot over backwards (docs/irregular.md, "Slopes")
    strong_count: 7         # off (7 feet can never disagree): on a slope two reversed switches
                            # make the 4 disagreements that confirmed alone, and the high step
                            # tipped the robot over (docs/irregular.md, "Slopes")
  turn:
    enabled: true   # the scan (hexgait/gait/turn_sense.py, docs/irregular_turn.md)
    # 8: sweep the one beam beside the path at the start and every 8 walking recalls
    # (measured, docs/irregular_turn.md: 53 -> 1 collisions of 270 on the target-4 fields,
    # 17/17 start poses in the basic-motion world; but 60 % turning recalls and a third of
    # the progress on open ground); 0: no sweep (the turning share stays 0 on open ground)
    sweep_every: 0
