# A demonstration for `hexgait learn demo` (docs/learning.md): the benchmark's tuned CPG
# (configs/benchmark/default.yaml) walking open flat ground for 36 s.
controller:
  kind: cpg
  cpg: {min_support: 2, period_s: 0.45, duty: 0.5}
world:
  obstacles: []
