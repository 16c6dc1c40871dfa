# A demonstration for `hexgait learn demo` (docs/learning.md): the CPG baseline
# (configs/controllers/cpg.yaml, its default settings) walking open flat ground for 36 s.
controller:
  kind: cpg
world:
  obstacles: []
