# The held-out check of the gait learned by `hexgait learn search` (docs/learning_search.md):
# the learned memory (configs/learned/steps_up_1.5x_search.yaml: walsh63 plus the learned gait)
# against its base walsh63, the hand-designed rough-ground memory walsh_high (the same idea by
# hand, docs/rough.md) and the blind tripod, on flat ground, the default suite's worlds and the
# ladder levels around the one it was learned for, with and without reversed touch sensors. 30
# seeds held out from the search (it trained on 100..109 and confirmed on 110..129): 500..529;
# the terrains are drawn with the benchmark's seed 1000 (the search trained with 1).
name: learned
seeds: 30
first_seed: 500
chunk_size: 30
duration_s: 7.5             # a whole number of every controller's periods (0.3, 0.25 s)
pass_rate: 0.8
reference: walsh63          # the base: every cell of the learned memory paired with its own
base:
  world.obstacles: []
  experiments.grid.goal_m: 0.35
  world.terrain.seed: 1000
  experiments.grid.fault_reference: false
controllers:
  walsh63: {config_file: ../robust/walsh63.yaml}
  learned: {config_file: ../learned/steps_up_1.5x_search.yaml}
  walsh_high: {config_file: ../rough/walsh_high.yaml}
  tripod: {controller.kind: tripod, simulation.phase_s: 0.25, controller.tripod.turn_below_m: 0.35}
terrains:
  flat: {world.terrain.kind: flat}
  mixed:                    # the default suite's course
    world.terrain.kind: mixed
    world.terrain.patches:
      - {kind: flat, length_m: 0.1}
      - {kind: blocks, difficulty: 0.3, length_m: 0.15}
      - {kind: heightfield, difficulty: 0.4, length_m: 0.2}
      - {kind: steps, direction: up, rise_m: 0.015, run_m: 0.1, count: 2, length_m: 0.2}
      - {kind: gapped, difficulty: 0.3, length_m: 0.4}
  corridor:
    world.corridor: {width_m: 0.5, start_m: -0.2, length_m: 1.2}
ladders:                    # the default suite's ladders, near the levels where they part
  steps_up:
    terrain: {world.terrain.kind: steps, world.terrain.direction: up}
    key: world.terrain.rise_m
    anchor: clearance_m
    levels: [1, 1.5, 2]
  blocks:
    terrain: {world.terrain.kind: blocks}
    key: world.terrain.block_height_m
    anchor: clearance_m
    levels: [2, 3]
  gapped:
    terrain: {world.terrain.kind: gapped}
    key: world.terrain.gap_m
    anchor: stride_m
    levels: [0.5, 1]
  heightfield:
    terrain: {world.terrain.kind: heightfield}
    key: world.terrain.amplitude_m
    anchor: clearance_m
    levels: [2, 3]
  slope:
    terrain: {world.terrain.kind: slope}
    key: world.terrain.slope_deg
    anchor: friction_cone_deg
    levels: [0.2, 0.3]
faults:
  none: {}
  touch2_random:            # 2 touch sensors reversed at a random third of the steps
    sensors.touch_faults.reversed: 2
    sensors.touch_faults.model: random
    sensors.touch_faults.interval_steps: 3
quick:
  seeds: 4
  duration_s: 6
  chunk_size: 4
  controllers: [walsh63, learned]
  terrains: [flat, steps_up_1.5x]
  base: {experiments.grid.goal_m: 0.25}
