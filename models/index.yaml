# Shipped bundles: task -> variant -> folder under models/. hypergoal-run and hypergoal-eval use a task's first entry
# when neither --bundle nor --variant is given. Each folder is a hypergoal-export bundle; its manifest.yaml says what
# it was trained on; why each was chosen: README, "Closed-loop results" (reports in docs/results/).
pick_place:
  gcbc: pick_place_gcbc
stack:
  gcbc: stack_gcbc
  full: stack_full       # Hyper-GoalNet, as good as the GCBC on stack (hypergoal-run --variant full)
drawer:
  gcbc: drawer_gcbc
sweep:
  gcbc: sweep_gcbc
  full: sweep_full       # Hyper-GoalNet (training seed 1), ahead of the GCBC at d1 (hypergoal-run --variant full)
