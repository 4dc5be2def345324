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
  # trained with the strong camera augmentation (config/train/stack_strong.yaml): clean 1.00 / 0.98 / 0.74, and 0.98
  # at d0 under --perturb camera, where the GCBC shipped before it solved 0.05 (docs/results.md, "Robustness")
  gcbc: stack_gcbc
  full: stack_full       # Hyper-GoalNet, as good as the GCBC on stack (hypergoal-run --variant full)
  # G-variant (weights once per goal) on the GCBC's strong-augmentation encoder: 1.00 / 0.90 / 0.64; over two
  # training seeds each, level with the GCBC (0.84 against 0.86 pooled, p = 0.42; bench/seed_table.py)
  goal: stack_goal
drawer:
  gcbc: drawer_gcbc
sweep:
  gcbc: sweep_gcbc
  full: sweep_full       # Hyper-GoalNet (training seed 1), ahead of the GCBC at d1 (hypergoal-run --variant full)
