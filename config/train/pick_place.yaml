# pick_place's recipe, what hypergoal-train uses for pick_place demos without --config: the camera-augmented
# cube-locating recipe as it is (its privileged weights are pick_place's: the cube's x and y weighted five times).
extends: task_chunk8_sharp_aug.yaml
