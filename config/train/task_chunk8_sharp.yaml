# As task_chunk8.yaml, with an encoder pretrained to locate the cube: a learned gain on the keypoint logits
# (starting at 10: a sharper spatial softmax puts keypoints on single objects) and the cube's x and y weighted
# five times in the privileged regression. Why: the same GCBC head on the simulator's true state instead of
# the latent scores 1.00 / 1.00 / 0.98 on pick_place d0-d2 (bench/oracle_policy.py), the image model 1.00 / 0.78 /
# 0.32 -- the encoder, which located the resting cube to 2-2.5 cm, is the limit. Privileged regression alone on
# 160 d2 demos, 1,200 steps (bench/encoder_variants.py): plain softmax 31 / 35 mm (x / y, cube at rest), gain 10:
# 24 / 31 mm, gain 10 and cube weight 5: 13.5 / 18.3 mm (weight 20: 20.7 / 23.1 mm).
data:
  image_size_px: 64
  chunk: 8
  valid_fraction: 0.1
model:
  variant: full
  latent_dim: 64
  policy_hidden: [256, 256]
  blocks: 8
  encoder_keypoint_temperature: 10.0
optim:
  lr: 0.001
  batch_size: 256
  grad_clip: 1.0
losses:
  lambda_pred: 0.1
  lambda_dist: 0.1
  dist_margin: 0.0
  lambda_privileged: 1.0
  shaping_fraction: 0.25
  # hand xyz, cube xyz, plate_a xyz, plate_b xyz, grasp (pick_place's privileged state)
  privileged_weights: [1, 1, 1, 5, 5, 1, 1, 1, 1, 1, 1, 1, 1]
stages:
  pretrain_epochs: 6
  policy_epochs: 12
  finetune_epochs: 0
augment_pad_px: 0
threads: 1
val_batches: 8
