# A mixed course (docs/terrain.md, "Mixed courses"): flat ground, blocks, relief, a stair up and
# a gapped stretch, laid along the start heading (minus x) from the start; no obstacle box.
# Everything else is the embedded default (`hexgait config` prints it).
seed: 0
world:
  obstacles: []
  terrain:
    kind: mixed
    seed: 7                  # the course's own draws; the episodes keep `seed`
    patches:
      - {kind: flat, length_m: 0.3}
      - {kind: blocks, difficulty: 0.5, length_m: 0.5}
      - {kind: heightfield, difficulty: 0.6, length_m: 0.6}
      - {kind: steps, direction: up, difficulty: 0.4, length_m: 0.6}
      - {kind: gapped, difficulty: 0.4, length_m: 0.6}
simulation:
  recall_steps: 40
experiments:
  grid:
    goal_m: 1.0
    goal_radius_m: 0.15
