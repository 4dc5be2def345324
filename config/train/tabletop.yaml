# tabletop's recipe, what hypergoal-train uses for tabletop demos without --config: the camera-augmented
# cube-locating recipe, with the tabletop's privileged state (28 values), whose two cubes' x and y are weighted
# five times as the single cube's are for pick_place.
extends: task_chunk8_sharp_aug.yaml
losses:
  # hand xyz, cube_a xyz, cube_b xyz, plate_a xyz, plate_b xyz, zone_a xyz, zone_b xyz, drawer_a_handle xyz,
  # drawer_b_handle xyz, grasp (the tabletop's keypoint_names in order)
  privileged_weights: [1, 1, 1, 5, 5, 1, 5, 5, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1]
