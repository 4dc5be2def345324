# Scene randomisation per difficulty (as MimicGen's D0/D1/D2: each level widens the ranges).
# Every object's nominal position is jittered uniformly by +-position_jitter_m in x and y and its yaw by
# +-yaw_jitter_rad; at mirror_layout the left/right arrangement of the two candidates is also drawn.
difficulties:
  d0: {position_jitter_m: 0.02, yaw_jitter_rad: 0.0, mirror_layout: false}
  d1: {position_jitter_m: 0.05, yaw_jitter_rad: 0.4, mirror_layout: false}
  d2: {position_jitter_m: 0.08, yaw_jitter_rad: 0.8, mirror_layout: true}
# Minimal distance between object centres after jitter [m]; resampled until it holds.
min_separation_m: 0.11
# tabletop: one scene with every task's objects; each seed draws a goal kind with these relative weights, then the
# goal's objects uniformly (sim_bridge/tasks/tabletop.py).
tabletop:
  goal_mixture: {pick_place: 1.0, stack: 1.0, sweep: 1.0, drawer: 1.0}
