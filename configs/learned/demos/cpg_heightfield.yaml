# A demonstration for `hexgait learn demo` (docs/learning.md): the benchmark's tuned CPG
# (configs/benchmark/default.yaml) walking the heightfield of its ladder's first level
# (heightfield_1x) for 36 s, on a terrain seed of its own (the benchmark's is 1000).
controller:
  kind: cpg
  cpg: {min_support: 2, period_s: 0.45, duty: 0.5}
world:
  obstacles: []
  terrain: {kind: heightfield, seed: 7, amplitude_m: 0.0271}  # 1x clearance_m
