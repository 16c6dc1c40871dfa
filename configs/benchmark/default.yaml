# The default benchmark suite of `hexgait benchmark` (docs/benchmark.md): controllers x
# terrains x sensor faults x seeds. Each axis entry is a mapping of dotted config keys laid
# over the embedded default plus `base` (later axes win: base < controller < terrain < fault).
# `hexgait benchmark FILE` runs another suite written the same way.
name: default
seeds: 30                   # episodes per cell: seeds 0..29, each its own randomization
chunk_size: 30              # episodes per chunk (one lockstep batch of one model)
duration_s: 12              # each episode's time limit: recall_steps = duration_s / phase_s
pass_rate: 0.8              # a difficulty level is passed at this success rate or above
base:                       # every episode: open ground, no box, success at 0.6 m
  world.obstacles: []
  experiments.grid.goal_m: 0.6
controllers:
  associatron: {controller.kind: associatron}
  tripod: {controller.kind: tripod}
  cpg: {controller.kind: cpg, simulation.phase_s: 0.05}   # its control period (configs/controllers/cpg.yaml)
terrains:
  flat: {world.terrain.kind: flat}
  heightfield_0.3: {world.terrain.kind: heightfield, world.terrain.difficulty: 0.3}
  heightfield_0.6: {world.terrain.kind: heightfield, world.terrain.difficulty: 0.6}
  heightfield_0.9: {world.terrain.kind: heightfield, world.terrain.difficulty: 0.9}
  steps_up: {world.terrain.kind: steps, world.terrain.direction: up, world.terrain.difficulty: 0.5}
  steps_down: {world.terrain.kind: steps, world.terrain.direction: down, world.terrain.difficulty: 0.5}
  slope: {world.terrain.kind: slope, world.terrain.difficulty: 0.5}
  blocks: {world.terrain.kind: blocks, world.terrain.difficulty: 0.5}
  gapped: {world.terrain.kind: gapped, world.terrain.difficulty: 0.5}
faults:
  none: {}
  touch2_random:            # 2 touch sensors reversed, at a random third of the control steps
    sensors.touch_faults.reversed: 2
    sensors.touch_faults.model: random
    sensors.touch_faults.interval_steps: 3
levels:                     # terrains that are difficulty levels of one kind, easiest first
  heightfield: [heightfield_0.3, heightfield_0.6, heightfield_0.9]
quick:                      # --quick: a tiny suite for CI (these keys replace the above;
  seeds: 2                  # an axis given as a list keeps only those entries; base is
  duration_s: 1.5           # laid over the base above)
  chunk_size: 2
  terrains: [flat, heightfield_0.3]
  base: {experiments.grid.goal_m: 0.1}
