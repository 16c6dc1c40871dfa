# The default benchmark suite of `hexgait benchmark` (docs/benchmark.md): controllers x
# terrains x sensor faults x seeds. Each axis entry is a mapping of dotted config keys laid
# over the embedded default plus `base` (later axes win: base < controller < terrain < fault).
# `hexgait benchmark FILE` runs another suite written the same way.
name: default
seeds: 16                   # episodes per cell: seeds 0..15 (held out: tuning used 100..)
chunk_size: 16              # episodes per chunk (one lockstep batch of one model)
duration_s: 7.5             # each episode's time limit, a whole number of every controller's periods (0.3, 0.25, 0.05 s)
pass_rate: 0.8              # a ladder level is passed at this success rate or above
reference: tripod           # every controller is compared with it, seed by seed
base:                       # every episode: no box but the world's, success at 0.35 m
  world.obstacles: []
  experiments.grid.goal_m: 0.35
  world.terrain.seed: 1000  # held out: the tuning's terrains used seeds 0 and 1
  experiments.grid.fault_reference: false   # compared seed by seed instead (no deviation_m)
controllers:
  # the paper's 24-element memory, the robust 63-element one (docs/robustness.md) and the
  # rough-ground one that reads a lifted foot's touch (docs/rough.md)
  associatron: {controller.kind: associatron}
  walsh63: {config_file: ../robust/walsh63.yaml}
  walsh_high: {config_file: ../rough/walsh_high.yaml}
  # the blind baselines, their free parameters tuned with equal budgets and frozen
  # (configs/benchmark/tuned.yaml, `hexgait tune-baseline`; tests/test_tuning.py checks that
  # these entries are the record's)
  tripod: {controller.kind: tripod, simulation.phase_s: 0.25, controller.tripod.turn_below_m: 0.35}
  tripod_high: {controller.kind: tripod, layout.angles.lift_up_deg: 41, simulation.phase_s: 0.3}
  cpg: {controller.kind: cpg, controller.cpg.min_support: 2, controller.cpg.period_s: 0.45,
        controller.cpg.duty: 0.5}
terrains:
  flat: {world.terrain.kind: flat}
  mixed:                    # patches along the path, each at its own level (docs/terrain.md)
    world.terrain.kind: mixed
    world.terrain.patches:
      - {kind: flat, length_m: 0.1}
      - {kind: blocks, difficulty: 0.3, length_m: 0.15}
      - {kind: heightfield, difficulty: 0.4, length_m: 0.2}
      - {kind: steps, direction: up, rise_m: 0.015, run_m: 0.1, count: 2, length_m: 0.2}
      - {kind: gapped, difficulty: 0.3, length_m: 0.4}
  obstacle_field:           # 5 seeded boxes on the way, none by the start or the goal
    world.obstacle_field: {count: 5, seed: 1000, along_m: [0.3, 1.0], across_m: [-0.4, 0.4],
                           clear_start_m: 0.3, clear_goal_m: 0.15}
  corridor:                 # walk straight between walls 0.5 m apart (the body is 0.23 m wide)
    world.corridor: {width_m: 0.5, start_m: -0.2, length_m: 1.2}
ladders:                    # levels = multiples of a limit measured on the model (sim/anchors)
  steps_up:                 # step rise against the paper gait's 27 mm foot clearance; the
    terrain: {world.terrain.kind: steps, world.terrain.direction: up}   # lift limit is 2.17x
    key: world.terrain.rise_m
    anchor: clearance_m
    levels: [0.5, 1, 1.5, 2, 2.5]
  blocks:                   # random block heights up to a multiple of the foot clearance
    terrain: {world.terrain.kind: blocks}
    key: world.terrain.block_height_m
    anchor: clearance_m
    levels: [0.5, 1, 2, 3, 4]
  gapped:                   # gap width against a foot's 37 mm travel per step
    terrain: {world.terrain.kind: gapped}
    key: world.terrain.gap_m
    anchor: stride_m
    levels: [0.5, 1, 2, 4]
  heightfield:              # relief amplitude against the foot clearance
    terrain: {world.terrain.kind: heightfield}
    key: world.terrain.amplitude_m
    anchor: clearance_m
    levels: [0.5, 1, 2, 4]
  slope:                    # incline against the feet's 45-degree friction cone
    terrain: {world.terrain.kind: slope}
    key: world.terrain.slope_deg
    anchor: friction_cone_deg
    levels: [0.1, 0.2, 0.3, 0.4]
faults:
  none: {}
  touch2_random:            # 2 touch sensors reversed, at a random third of the control steps
    sensors.touch_faults.reversed: 2
    sensors.touch_faults.model: random
    sensors.touch_faults.interval_steps: 3
quick:                      # --quick: a tiny suite for CI (these keys replace the above;
  seeds: 4                  # an axis given as a list keeps only those entries; base is
  duration_s: 6             # laid over the base above). It keeps a cell where two
  chunk_size: 4             # controllers differ beyond their paired intervals.
  controllers: [tripod, associatron, cpg]
  terrains: [flat, steps_up_0.5x]
  base: {experiments.grid.goal_m: 0.25}
