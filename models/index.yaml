# Shipped bundles: task -> variant -> folder under models/. hypergoal-run and hypergoal-eval use a task's first entry
# when neither --bundle nor --variant is given. Each folder is a hypergoal-export bundle; its manifest.yaml says what
# it was trained on; why each was chosen: docs/results.md (reports in docs/results/).
pick_place:
  # Hyper-GoalNet's G-variant (weights once per goal) of the strong camera augmentation
  # (config/train/task_chunk8_sharp_aug_strong.yaml, 600 demos, one training seed) is the default: 1.00 / 0.98 / 0.72,
  # 0.96 at d0 under --perturb camera and 0.86 under camera:strong. The GCBC below leads it at d2 with clean frames
  # (0.90 against 0.72; 12 : 3 rollouts, p = 0.035), but with one training seed of each, on other data (2200 demos,
  # 48 policy epochs, no camera augmentation), so the lead is not shown to be more than seed noise; under
  # --perturb camera at d0 that GCBC solves 0.36 (docs/results.md)
  goal: pick_place_goal
  gcbc: pick_place_gcbc  # cube-locating encoder, 2200 demos, clean frames only: 0.98 / 0.96 / 0.90
  full: pick_place_full  # Hyper-GoalNet full, the milder camera augmentation (task_chunk8_sharp_aug.yaml): 1.00 / 0.88 / 0.64
stack:
  # Hyper-GoalNet's G-variant (weights once per goal) on the strong camera augmentation's encoder is the default:
  # over two training seeds each it is level with the GCBC (0.84 against 0.86 pooled over d0-d2, p = 0.42;
  # bench/seed_table.py), so the GCBC's lead is not more than seed noise. 1.00 / 0.90 / 0.64, and 0.98 at d0 under
  # --perturb camera, where the stack GCBC shipped before, trained without it, solved 0.05 (docs/results.md)
  goal: stack_goal
  # the GCBC of the same recipe and encoder (config/train/stack_strong.yaml): clean 1.00 / 0.98 / 0.74
  gcbc: stack_gcbc
  full: stack_full       # Hyper-GoalNet full, cube-locating encoder without camera augmentation (clean frames only)
drawer:
  gcbc: drawer_gcbc
sweep:
  # the GCBC stays the default: its lead at d0 is more than seed noise (over two full and three GCBC training seeds
  # of the cube-locating recipe, 0.91 against 0.99 pooled, p = 0.004, every GCBC seed above every full seed;
  # bench/seed_table.py, docs/results.md "Over training seeds"); at d1 and d2 the two are not told apart
  gcbc: sweep_gcbc
  full: sweep_full       # Hyper-GoalNet (training seed 1), ahead of the GCBC at d1 (hypergoal-run --variant full)
