# The touch-trust cells of issue 22 target 3 (docs/irregular_touch.md): configs/irregular.yaml
# (walsh_high with the touch-trust stage) against walsh_high and the tuned blind tripod, on
# open ground, the corridor and the two ladder levels where touch matters, without faults
# and with two switches reversed (at a random third of the recalls, at every recall, fixed).
# `hexgait benchmark configs/benchmark/touch.yaml` (docs/benchmark.md for the format).
name: touch
seeds: 16
chunk_size: 16
duration_s: 7.5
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
  tripod: {controller.kind: tripod, simulation.phase_s: 0.25, controller.tripod.turn_below_m: 0.35}
terrains:
  flat: {world.terrain.kind: flat}
  corridor:
    world.corridor: {width_m: 0.5, start_m: -0.2, length_m: 1.2}
ladders:
  steps_up:
    terrain: {world.terrain.kind: steps, world.terrain.direction: up}
    key: world.terrain.rise_m
    anchor: clearance_m
    levels: [1.5]
  blocks:
    terrain: {world.terrain.kind: blocks}
    key: world.terrain.block_height_m
    anchor: clearance_m
    levels: [3]
faults:
  none: {}
  touch2_random:
    sensors.touch_faults.reversed: 2
    sensors.touch_faults.model: random
    sensors.touch_faults.interval_steps: 3
  touch2_every:
    sensors.touch_faults.reversed: 2
    sensors.touch_faults.model: periodic
    sensors.touch_faults.interval_steps: 1
  touch2_fixed:
    sensors.touch_faults.reversed: 2
    sensors.touch_faults.model: periodic
    sensors.touch_faults.interval_steps: 1
    sensors.touch_faults.legs: [L1, R2]
quick:
  seeds: 4
  duration_s: 6
  chunk_size: 4
  controllers: [tripod, irregular]
