# tests/test_engine_golden.py: a tiny benchmark suite, 2 x 2 x 2 cells x 2 seeds
name: golden
seeds: 2
chunk_size: 1
duration_s: 1.2
base: {world.obstacles: [], experiments.grid.goal_m: 0.05}
controllers:
  associatron: {controller.kind: associatron}
  tripod: {controller.kind: tripod}
terrains:
  flat: {world.terrain.kind: flat}
  heightfield_0.3: {world.terrain.kind: heightfield, world.terrain.difficulty: 0.3}
faults:
  none: {}
  touch2: {sensors.touch_faults.reversed: 2, sensors.touch_faults.model: random, sensors.touch_faults.interval_steps: 3}
levels:
  hf: [flat, heightfield_0.3]
