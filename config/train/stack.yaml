# stack's recipe, what hypergoal-train uses for stack demos without --config: the camera-augmented cube-locating
# recipe, with stack's privileged state, which holds two cubes: both cubes' x and y weighted five times.
extends: task_chunk8_sharp_aug.yaml
losses:
  # hand xyz, cube_a xyz, cube_b xyz, grasp
  privileged_weights: [1, 1, 1, 5, 5, 1, 5, 5, 1, 1]
