# Baseline: coupled phase oscillators with Walknet-style touch reflexes and the same distance
# rule (docs/controllers.md). The CPG owns its control period, controller.cpg.control_period_s
# (0.05 s): the kind alone makes simulation.phase_s 0.05 s and scales recall_steps to 720, so
# the episode keeps the default's 36 s. The basic-motion world and start of the embedded
# default.
controller:
  kind: cpg
