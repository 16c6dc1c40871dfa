# Learned by `hexgait learn search` (docs/learning_search.md): gait `learned` (4 patterns) stored
#   beside the gaits of configs/robust/walsh63.yaml (sha256 813f4337fbcae5bf), selected by the cue
#   learned from the sensing on steps_up_1.5x.
# Rebuild (the same command and seed give this file):
#   hexgait learn search --terrain steps_up_1.5x --budget 2000 --base configs/robust/walsh63.yaml --seed 0
# Made with hexgait 0.1.0 at commit 2b9ac3ce82b7f97dc07a760ccbf5ab9fae1b51fc, cma 4.6.0, mujoco
#   4.0.1, numba 0.68.1.
# Terrain steps_up_1.5x of configs/benchmark/default.yaml (sha256 dbcb9f28ee9097cd):
#   world.terrain.kind: steps, world.terrain.direction: up, world.terrain.rise_m: 0.04068; trained
#   with world.terrain.seed 1.
# Cue: at least 1 lifted foot mismatching, 0.0000 of 250 flat-ground recalls and 0.3760 of 250
#   steps_up_1.5x recalls of the base walking seeds 100..109; 12 mismatch bits.
# Search: CMA-ES (cma), 16 parameters from the walking start, popsize 12 (doubled at each restart
#   after 6 generations without a better best: IPOP), sigma0 0.25, cma seed of run r
#   SeedSequence([0, r]); 13 generations, 1880 of 2000 episodes (stop: budget after 1 restart(s)),
#   plus 20 for the cue.
# Training seeds 100..109: 10/10 successes; confirmation seeds 110..129: 19/20.
# Gait: L1 HB HF DF DB; L2 DF DB UB HF; L3 HB HF DF DB; R1 DF DB UB HF; R2 HB HF DF DB; R3 DF DB
#   UB HF; lift_high_deg 39.5.
# Checks: E1 100/100 poses at 100 % similarity within the recall steps (worst first step 8); basic
#   motion: passed, first turn at recall 19, clearance 0.2206 m, collision False, the torso path
#   identical to the base's.
layout:
  angles: {lift_up_deg: 25.0, lift_down_deg: 0.0, swing_front_deg: 20.0, swing_back_deg: -20.0, deadband_deg: 5.0,
    lift_high_deg: 39.5}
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
    high_l1_l3_r2:
      joint: lift_high
      legs: {L1: 1, L3: 1, R2: 1}
    high_l2_r1_r3:
      joint: lift_high
      legs: {L2: 1, R1: 1, R3: 1}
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
  - [high_l1_l3_r2]
  - [high_l2_r1_r3]
  - [high_l1_l3_r2, a_left_swing]
  - [high_l1_l3_r2, a_right_swing]
  segments:
  - {name: current_angles, kind: angles, time: current, thresholds_m: null, groups: null, at_least: null,
    feet: null, elements: null}
  - name: touch
    kind: touch
    time: current
    thresholds_m: null
    groups:
    - {L1: 1, R2: 1, L3: 1, R1: -1, L2: -1, R3: -1}
    at_least: null
    feet: null
    elements: null
  - name: distance
    kind: distance
    time: current
    thresholds_m: [0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.1, 0.1, 0.1]
    groups: null
    at_least: null
    feet: null
    elements: null
  - name: mismatch
    kind: mismatch
    time: current
    thresholds_m: null
    groups: null
    at_least: [1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1]
    feet: lifted
    elements: null
  - {name: next_angles, kind: angles, time: next, thresholds_m: null, groups: null, at_least: null, feet: null,
    elements: null}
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
  mismatch_feet: 0
  side: 0
- name: turn_left
  patterns: [T1, T2, T3, T4]
  distance_m: 0.2
  legs:
    L1: [DB, DF, UF, UB]
    R2: [DB, DB, UB, UF]
    L3: [DB, DF, UF, UB]
    R1: [UF, UF, DF, DB]
    L2: [UF, UB, DB, DF]
    R3: [UF, UF, DF, DB]
  mismatch_feet: 0
  side: 0
- name: learned
  patterns: [S1, S2, S3, S4]
  distance_m: 0.8
  legs:
    L1: [HB, HF, DF, DB]
    L2: [DF, DB, UB, HF]
    L3: [HB, HF, DF, DB]
    R1: [DF, DB, UB, HF]
    R2: [HB, HF, DF, DB]
    R3: [DF, DB, UB, HF]
  mismatch_feet: 1
  side: 0
