# Issue 22's benchmark (docs/irregular.md): the memory of configs/irregular.yaml against the
# blind gaits of the default suite (the tripod at the paper's lift and at 41 degrees, the CPG;
# their tuned settings, configs/benchmark/tuned.yaml), on the default suite's worlds and the
# ladder levels where the controllers part, under no faults and 1 or 2 reversed touch sensors
# at a random third of the steps and at every step. 30 seeds held out from the study that chose
# the memory (it used seeds below 100): 500..529.
name: irregular
seeds: 30
first_seed: 500
chunk_size: 30
duration_s: 7.5             # a whole number of every controller's periods (0.3, 0.25, 0.05 s)
pass_rate: 0.8
reference: tripod
base:
  world.obstacles: []
  experiments.grid.goal_m: 0.35
  world.terrain.seed: 1000
  experiments.grid.fault_reference: false
controllers:
  irregular: {config_file: ../irregular.yaml}
  walsh_high: {config_file: ../rough/walsh_high.yaml}
  # the blind baselines, as in configs/benchmark/default.yaml (tuned, frozen). The tripods
  # read no touch sensor: under touch faults they walk the same episodes (docs/irregular.md)
  tripod: {controller.kind: tripod, simulation.phase_s: 0.25, controller.tripod.turn_below_m: 0.35}
  tripod_high: {controller.kind: tripod, layout.angles.lift_up_deg: 41, simulation.phase_s: 0.3}
  cpg: {controller.kind: cpg, controller.cpg.min_support: 2, controller.cpg.period_s: 0.45,
        controller.cpg.duty: 0.5}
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
  obstacle_field:
    world.obstacle_field: {count: 5, seed: 1000, along_m: [0.3, 1.0], across_m: [-0.4, 0.4],
                           clear_start_m: 0.3, clear_goal_m: 0.15}
  corridor:
    world.corridor: {width_m: 0.5, start_m: -0.2, length_m: 1.2}
ladders:                    # the default suite's ladders, at the levels where they part
  steps_up:
    terrain: {world.terrain.kind: steps, world.terrain.direction: up}
    key: world.terrain.rise_m
    anchor: clearance_m
    levels: [1, 1.5, 2]
  blocks:
    terrain: {world.terrain.kind: blocks}
    key: world.terrain.block_height_m
    anchor: clearance_m
    levels: [3, 3.5, 4]
  gapped:
    terrain: {world.terrain.kind: gapped}
    key: world.terrain.gap_m
    anchor: stride_m
    levels: [0.5, 0.75, 1]
  heightfield:
    terrain: {world.terrain.kind: heightfield}
    key: world.terrain.amplitude_m
    anchor: clearance_m
    levels: [2, 3, 4]
  slope:
    terrain: {world.terrain.kind: slope}
    key: world.terrain.slope_deg
    anchor: friction_cone_deg
    levels: [0.2, 0.3, 0.35]
faults:
  none: {}
  touch2_random:            # 2 touch sensors reversed at a random third of the steps
    sensors.touch_faults.reversed: 2
    sensors.touch_faults.model: random
    sensors.touch_faults.interval_steps: 3
  touch2_every:             # 2 touch sensors reversed at every step (legs drawn each step)
    sensors.touch_faults.reversed: 2
    sensors.touch_faults.model: periodic
    sensors.touch_faults.interval_steps: 1
  touch1_random:            # 1 touch sensor reversed at a random third of the steps
    sensors.touch_faults.reversed: 1
    sensors.touch_faults.model: random
    sensors.touch_faults.interval_steps: 3
  touch1_every:             # 1 touch sensor reversed at every step
    sensors.touch_faults.reversed: 1
    sensors.touch_faults.model: periodic
    sensors.touch_faults.interval_steps: 1
quick:
  seeds: 4
  duration_s: 6
  chunk_size: 4
  controllers: [tripod, irregular]
  terrains: [flat, steps_up_1.5x]
  base: {experiments.grid.goal_m: 0.25}
