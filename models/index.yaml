# Shipped bundles: task -> variant -> folder under models/ (hypergoal-run and hypergoal-eval use these when no
# --bundle is given). Each folder is a hypergoal-export bundle; its manifest.yaml says what it was trained on.
pick_place:
  full: pick_place_full
