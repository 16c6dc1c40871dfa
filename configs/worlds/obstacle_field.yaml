# An obstacle field (docs/terrain.md, "Generated obstacles"): 12 seeded boxes ahead of the
# start (facing minus x), none within 0.35 m of the start or 0.2 m of the goal 1.5 m ahead,
# a wall across the path at 2 m with a 0.5 m opening, and side walls along the first 2 m.
seed: 0
world:
  obstacles: []
  obstacle_field:
    count: 12
    seed: 3                  # the field's own draws
    along_m: [0.4, 1.8]      # m along the start heading
    across_m: [-0.6, 0.6]    # m across it (to the left)
    size_m: [0.05, 0.15]     # each side uniform in
    yaw_deg: [-90, 90]
    clear_start_m: 0.35
    clear_goal_m: 0.2
  walls:
    - {from_m: [2.0, -0.8], to_m: [2.0, 0.8], opening_m: 0.5}
  corridor:
    width_m: 1.6
    start_m: -0.3
    length_m: 2.3
experiments:
  grid:
    goal_m: 1.5
