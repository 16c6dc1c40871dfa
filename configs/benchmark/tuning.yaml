# The tuning of the baselines for the benchmark (`hexgait tune-baseline`, docs/controllers.md,
# "Tuning for the benchmark"). One tuner for all: every combination of each baseline's grid,
# exactly `sets` of them per baseline, each run on every training terrain x terrain seed x
# episode seed, so every baseline gets the same budget of episodes. The training seeds are
# not the benchmark's (episode seeds 0..29; terrain seed held out); the best set is frozen in
# configs/benchmark/tuned.yaml. Keys are dotted config keys laid over the embedded default
# plus `base` (later wins: base < baseline overrides < set < terrain).
name: benchmark-training
tuner: grid
sets: 12                    # parameter sets per baseline: each grid has exactly this many
duration_s: 8               # each episode: recall_steps = duration_s / phase_s
progress_weight: 0.1        # score = mean(success + 0.1 x progress m), progress 0 on a failure
base:                       # open ground, no box, success at 0.4 m along the start heading
  world.obstacles: []
  experiments.grid.goal_m: 0.4
terrain_seeds: [1]          # world.terrain.seed of each terrain but flat (it draws nothing)
seeds: [100, 101, 102]      # episode seeds (randomized robots)
terrains:
  flat: {world.terrain.kind: flat}
  steps_up: {world.terrain.kind: steps, world.terrain.direction: up, world.terrain.rise_m: 0.03}
  heightfield_0.6: {world.terrain.kind: heightfield, world.terrain.difficulty: 0.6}
  blocks_0.6: {world.terrain.kind: blocks, world.terrain.difficulty: 0.6}
baselines:
  tripod:                   # the paper's lift (25 deg): its pose period and its distance rule
    overrides: {controller.kind: tripod}
    grid:
      simulation.phase_s: [0.2, 0.25, 0.3, 0.35, 0.4, 0.5]
      controller.tripod.turn_below_m: [0.35, 0.25]
  tripod_high:              # the same tables lifted higher (the model's lift reaches 45 deg)
    overrides: {controller.kind: tripod}
    grid:
      layout.angles.lift_up_deg: [25, 29, 33, 37, 41, 45]
      simulation.phase_s: [0.3, 0.4]
  cpg:                      # rhythm and load cue; coupling and the rule fixed at their defaults
    overrides: {controller.kind: cpg}
    grid:
      controller.cpg.min_support: [2, 3, 4]
      controller.cpg.period_s: [0.35, 0.45]
      controller.cpg.duty: [0.5, 0.6]
