# Learned memories beside the hand-written ones (issue 23, docs/learning.md): `hexgait
# benchmark configs/benchmark/learning.yaml`. Held-out seeds 500..529 (the demonstrations
# used 100..109 and terrain seed 7), the benchmark's terrain seed 1000.
name: learning
seeds: 30
first_seed: 500
chunk_size: 30
duration_s: 7.5             # a whole number of every controller's periods (0.3, 0.25, 0.1, 0.05 s)
pass_rate: 0.8
reference: cpg_default      # the learned CPG memory's demonstrator
base:
  world.obstacles: []
  experiments.grid.goal_m: 0.35
  world.terrain.seed: 1000
  experiments.grid.fault_reference: false
controllers:
  # the demonstrators: the CPG with its default settings (configs/controllers/cpg.yaml) and
  # the tripod at the paper's phase (configs/controllers/tripod.yaml)
  cpg_default: {controller.kind: cpg}
  tripod_default: {controller.kind: tripod}
  # what was learned from them (`hexgait learn demo`; each file's header says how)
  learned_cpg: {config_file: ../learned/cpg_demo.yaml}
  learned_tripod: {config_file: ../learned/tripod_demo.yaml}
  # the hand-written memory and the tuned baselines of the default suite
  associatron: {controller.kind: associatron}
  tripod: {controller.kind: tripod, simulation.phase_s: 0.25, controller.tripod.turn_below_m: 0.35}
  cpg: {controller.kind: cpg, controller.cpg.min_support: 2, controller.cpg.period_s: 0.45,
        controller.cpg.duty: 0.5}
terrains:
  flat: {world.terrain.kind: flat}
ladders:
  heightfield:              # the demonstrations' rough terrain is level 1 (on seed 7)
    terrain: {world.terrain.kind: heightfield}
    key: world.terrain.amplitude_m
    anchor: clearance_m
    levels: [1, 2]
faults:
  none: {}
