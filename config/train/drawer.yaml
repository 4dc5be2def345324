# drawer's recipe, what hypergoal-train uses for drawer demos without --config: the camera-augmented recipe; the
# privileged state is hand xyz, drawer_a handle xyz, drawer_b handle xyz, grasp, every dimension weighed alike.
extends: task_chunk8_sharp_aug.yaml
losses:
  privileged_weights: null
