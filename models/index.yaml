# Shipped bundles: task -> variant -> folder under models/. hypergoal-run and hypergoal-eval use a task's first entry
# when neither --bundle nor --variant is given. Each folder is a hypergoal-export bundle; its manifest.yaml says what
# it was trained on; why each was chosen: docs/results.md (reports in docs/results/).
pick_place:
  gcbc: pick_place_gcbc
  # Hyper-GoalNet on the camera-augmented recipe (600 demos, one training seed). The GCBC above stays the default:
  # it leads at d2 (0.90 against 0.64 / 0.60), a gap about as large as one training seed can move a full model (0.28
  # on sweep), so whether the lead is more than seed noise is not established
  full: pick_place_full  # 1.00 / 0.88 / 0.64
  goal: pick_place_goal  # G-variant (weights once per goal): 1.00 / 0.96 / 0.60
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
