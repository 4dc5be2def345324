# sweep's recipe, what hypergoal-train uses for sweep demos without --config: the camera-augmented cube-locating
# recipe; sweep's privileged state has pick_place's layout (hand xyz, cube xyz, zone_a xyz, zone_b xyz, grasp), so
# the same weights apply: the cube's x and y five times.
extends: task_chunk8_sharp_aug.yaml
