# A demonstration for `hexgait learn demo` (docs/learning.md): the CPG baseline
# (configs/controllers/cpg.yaml, its default settings) walking the relief of the benchmark's
# heightfield_1x level (amplitude 1 foot clearance, 27.1 mm) for 36 s, on a terrain seed of
# its own (the benchmark's is 1000).
controller:
  kind: cpg
world:
  obstacles: []
  terrain: {kind: heightfield, seed: 7, amplitude_m: 0.0271}
