# A demonstration for `hexgait learn demo` (docs/learning.md): the tripod baseline
# (configs/controllers/tripod.yaml) in the paper's basic-motion world: it walks the forward
# table, turns with the turning table while the distance reads below 0.35 m, walks on.
controller:
  kind: tripod
