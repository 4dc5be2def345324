# stack_strong.yaml with half of the samples' goals set to their demo's last frame (data.final_goal_fraction):
# the goal a run-time goal image shows (the cubes stacked, the arm home) seen at every frame of the way there. Read
# against stack_strong.yaml on the same encoder (--encoder-from) and seed: closed-loop success and detection recall.
extends: stack_strong.yaml
data:
  final_goal_fraction: 0.5
