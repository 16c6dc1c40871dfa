# Baseline: coupled phase oscillators with Walknet-style touch reflexes and the same distance
# rule (docs/controllers.md). The CPG commands every control period, so phase_s is its control
# period: 0.05 s, and 720 steps keep the default's 36 s episode. The basic-motion world and
# start of the embedded default.
controller:
  kind: cpg
simulation:
  phase_s: 0.05
  recall_steps: 720
