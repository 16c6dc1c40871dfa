# hexgait embedded default experiment config: the paper's basic motion (Sakai et al., Fig. 6).
# Print it with `hexgait config`, edit a copy, check it with `hexgait validate FILE`.
# A config file is laid over this one: keys it leaves out keep these values; lists are replaced.
# Every number must be finite and inside its range; docs/config.md lists the ranges and the
# reading limits (at most 1 MiB, 32 levels of nesting, no duplicate keys).
seed: 0

memory:
  learning: orthogonal        # orthogonal (projector onto the stored patterns) | correlation
  zero_diagonal: false        # zero the self-connections (with orthogonal, M is then no projector)
  tolerance: 1.0e-9           # |field| <= tolerance quantises to 0 ("no information")
  max_recall_steps: 20        # cap on synchronous updates per completion (1: one-step recall)
  recall: iterated            # iterated (the paper's) | clamped (sensed elements held) |
                              # nearest (the ideal memory: nearest stored cue, for comparison)

layout:
  # Joint angle <-> sign. A joint reads +1 (up / front) above the midpoint plus the dead band,
  # -1 below the midpoint minus it, 0 ("unknown") inside it.
  angles:
    lift_up_deg: 25.0
    lift_down_deg: 0.0
    swing_front_deg: 20.0
    swing_back_deg: -20.0
    deadband_deg: 5.0
  # Pose variables: each is the signed majority of its legs' joint signs (0 on a tie).
  variables:
    tripod_lift:  {joint: lift,  legs: {L1: 1, R2: 1, L3: 1, R1: -1, L2: -1, R3: -1}}
    a_left_swing:  {joint: swing, legs: {L1: 1, L3: 1}}
    a_right_swing: {joint: swing, legs: {R2: 1}}
    b_left_swing:  {joint: swing, legs: {L2: 1}}
    b_right_swing: {joint: swing, legs: {R1: 1, R3: 1}}
  # The angle code: one element per entry, the product of the listed variables. Single
  # variables carry the pose; the products are phase features that keep the 8 patterns
  # linearly independent (docs/patterns.md explains why a tripod gait needs them).
  angle_code:
    - [tripod_lift]
    - [a_left_swing]
    - [a_right_swing]
    - [b_left_swing]
    - [b_right_swing]
    - [tripod_lift, a_left_swing]
    - [a_left_swing, a_right_swing]
    - [tripod_lift, a_left_swing, a_right_swing]
  # Pattern order. Current information (angles, touch, distance), then the next angles.
  segments:
    - {name: current_angles, kind: angles, time: current}
    - {name: touch, kind: touch}
    # Thermometer code: element i is +1 when the distance is below thresholds_m[i].
    - {name: distance, kind: distance, thresholds_m: [0.30, 0.10]}
    - {name: next_angles, kind: angles, time: next}

# Gait tables: per leg, its state at each phase (U/D lift, F/B swing). Pattern k stores
# phase k as the current pose and phase k+1 (cyclically) as the next pose.
gaits:
  - name: forward
    patterns: [F1, F2, F3, F4]
    distance_m: 0.80          # the reading stored with this gait ("clear")
    legs:
      L1: [UB, UF, DF, DB]
      R2: [UB, UF, DF, DB]
      L3: [UB, UF, DF, DB]
      R1: [DF, DB, UB, UF]
      L2: [DF, DB, UB, UF]
      R3: [DF, DB, UB, UF]
  - name: turn_left
    patterns: [T1, T2, T3, T4]
    distance_m: 0.20          # "obstacle ahead"
    # T1 starts from the pose F3 reaches (the F4 pose): the switch happens at a pose both
    # gaits share and the distance decides which next pose follows (paper section 3.3).
    # Left legs push forward on the ground, right legs backward: the robot turns in place.
    legs:
      L1: [DB, DF, UF, UB]
      R2: [DB, DB, UB, UF]
      L3: [DB, DF, UF, UB]
      R1: [UF, UF, DF, DB]
      L2: [UF, UB, DB, DF]
      R3: [UF, UF, DF, DB]

world:
  obstacles:
    - center: [-1.1, 0.2]     # m, world x y
      size: [0.22, 0.95]      # m, extent along x and along y
      yaw_deg: 0
  terrain:                    # the ground (docs/terrain.md): flat | heightfield | steps | slope |
    kind: flat                # blocks | gapped | file; feature sizes follow difficulty (0..1)
start:
  position: [0.0, 0.0]        # m
  heading_deg: 180            # facing the minus x direction
  pose: F1                    # home (the model's keyframe) or a stored pattern's current pose

sensors:
  touch:                      # foot switch from the contact force, with hysteresis
    on_n: 0.5                 # N: switches on above this
    off_n: 0.2                # N: switches off below this
  distance:                   # Sharp GP2Y0A21YK (REFERENCE section 4)
    noise_v: 0.02             # V, standard deviation of the output noise
    period_s: 0.038           # a new measurement every 38 ms
    window_m: [0.10, 0.80]    # readings are trusted inside this window
    hold_s: 1.5               # report the nearest reading of the last 1.5 s (one turning
                              # cycle): the narrow beam loses a box at its edge too early
  touch_faults:               # the paper's reversed touch sensors (section 4.3)
    model: periodic           # periodic: every n-th recall, from a random phase per episode;
                              # random: each recall with probability 1/n; burst: n faulty
                              # recalls, then n clean; stuck: hold the last reading n, then n free
    reversed: 0               # how many sensors a fault hits (they read the opposite)
    interval_steps: 1         # the model's n
    legs: null                # null: drawn at random each time; or a fixed list, e.g. [L1, R2]
  distance_faults:            # off by default
    dropout_rate: 0.0         # probability per recall that the reading is lost (reads nothing)
    spurious_rate: 0.0        # probability per recall of a spurious near reading ...
    spurious_m: 0.15          # ... at this distance

simulation:
  recall_steps: 120           # closed-loop recalls per run
  phase_s: 0.3                # s the servos get to reach each recalled pose
  timestep_s: 0.002           # physics step
  control_substeps: 5         # servo targets, touch switches and checks update every 5 steps
  servo_speed_deg_s: 428.0    # KRS-784 assumption: 0.14 s per 60 degrees
  settle_s: 0.5               # s standing at the start pose before the first recall
  fall_tilt_deg: 45.0         # torso tilt that counts as a fall
  obstacle_height_m: 0.4      # height of the obstacle boxes
  path_every_s: 0.02          # torso path sampling for plots and clearance

randomization:               # what differs between episodes besides sensor noise (sd)
  in_experiments: true        # recall and sweep-sensor-errors episodes
  in_simulate: false          # hexgait simulate: the nominal robot
  start_position_m: 0.02      # start x and y
  start_heading_deg: 3.0
  joint_angle_deg: 2.0        # each start joint angle
  servo_speed_spread: 0.05    # relative, per servo
  servo_gain_spread: 0.10     # relative, per servo (position loop kp)
  friction_spread: 0.10       # relative, the feet's sliding friction
  touch_threshold_spread: 0.10  # relative, each foot switch's on/off thresholds

experiments:
  threads: 0                  # threads for mujoco.batch (0: the machine's cores)
  recall:                     # `hexgait recall`: paper E1, Fig. 5
    poses: 100                # random initial poses (joint angles uniform within the limits)
    steps: 30                 # closed-loop recalls from each
    within_steps: 10          # the claim: every pose reaches 100 % similarity by this step
    drop_m: 0.05              # m, dropped onto the floor from this much above standing
    with_obstacles: false     # section 4.1 has no obstacle; true: the config's world
    batch_poses: 100          # poses per lockstep batch (each a chunk; resumable, any executor)
  sweep:                      # `hexgait sweep-sensor-errors`: paper E3 (Fig. 7), E4 (Fig. 8)
    fault_models: [periodic, random, burst, stuck]  # each swept, side by side
    counts: [0, 1, 2, 3, 4, 5, 6]    # (a) E3: k sensors faulty ...
    count_interval: 1                #     ... with the model's n = 1 (every recall)
    intervals: [1, 2, 3, 5, 10, 20]  # (b) E4: interval_count sensors with n = each of these
    interval_count: 2
    seeds: 30                 # episodes per condition (each its own randomization)
    fixed_legs: null          # null: reversed sensors drawn at random each time; or e.g.
                              # [L1, R2, L3, R1, L2, R3]: the first k are reversed
    min_rank_correlation: 0.7 # the claims' threshold on |Spearman rho|
    batch_episodes: 60        # episodes per lockstep batch (finished batches are saved)
  grid:                       # `hexgait benchmark` (docs/benchmark.md)
    goal_m: 1.0               # m along the start heading: success, if no fall or collision

controller:                  # what chooses the next joint targets (docs/controllers.md)
  kind: associatron           # associatron (the memory) | tripod | cpg (baselines)
  # turn_below_m, period_s, duty, coupling_per_s: tuned once on the basic-motion world
  # (scripts/tune_baselines.py) and frozen; the rest chosen by hand
  tripod:                     # the gait tables in fixed order, one pose a phase
    turn_below_m: 0.35        # turn (the turning gait) while the distance reads below this
  cpg:                        # phase oscillators with touch reflexes
    control_period_s: 0.05    # s between commands; kind cpg makes simulation.phase_s this
    turn_below_m: 0.35
    period_s: 0.45            # s, one step cycle
    duty: 0.5                 # stance share of the cycle
    coupling_per_s: 8.0       # oscillator coupling K
    lower_fraction: 0.2       # share of the swing spent lowering the foot
    pep_margin_deg: 4.0       # stance ends within this of the posterior extreme ...
    min_support: 3            # ... when at least this many other feet touch
    search_deg_s: 60.0        # a swing that finds no ground extends the leg this fast ...
    search_limit_deg: -20.0   # ... down to this lift angle
    substeps: 10              # oscillator integration steps per control period
