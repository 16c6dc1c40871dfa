# Baseline: the gait tables' poses in fixed order, one per phase (phase_s, as the memory's),
# turning while the distance reads below turn_below_m (docs/controllers.md). The basic-motion
# world and start of the embedded default.
controller:
  kind: tripod
