# The baselines frozen for the benchmark: the record of the one run of `hexgait tune-baseline`
# on configs/benchmark/tuning.yaml (its sha256 below), docs/controllers.md "Tuning for the
# benchmark". Each baseline's `overrides` are dotted config keys laid over the embedded
# default, as a benchmark suite's controller entry; `budget_episodes` is what its tuning
# spent (the same for every baseline). Written by the run (its folder's tuned.yaml), with
# the command's spec path shown relative to the checkout; tests/test_tuning.py checks it
# against the spec. Do not edit: rerun the command and replace the file.
spec_sha256: 957f9f8fb43deb9e4997bb184338310160ec15d1b5e4d7c3843c3360a37b796b
date: '2026-12-16'
command: hexgait tune-baseline --spec configs/benchmark/tuning.yaml
wall_s: 525.0
load_average: [2.34, 2.33, 1.85]
tuner: grid
sets: 12
seeds: [100, 101, 102]
terrain_seeds: [1]
baselines:
  tripod:
    overrides:
      controller.kind: tripod
      simulation.phase_s: 0.25
      controller.tripod.turn_below_m: 0.35
    budget_episodes: 144
    score: 1.0744
  tripod_high:
    overrides:
      controller.kind: tripod
      layout.angles.lift_up_deg: 41
      simulation.phase_s: 0.3
    budget_episodes: 144
    score: 1.0797
  cpg:
    overrides:
      controller.kind: cpg
      controller.cpg.min_support: 2
      controller.cpg.period_s: 0.45
      controller.cpg.duty: 0.5
    budget_episodes: 144
    score: 0.8983
