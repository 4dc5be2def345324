# task_chunk8_sharp.yaml (the cube-locating encoder) with the trainer's camera augmentation on every frame the
# encoder sees: a random shift of up to 3 px, a gain per frame from 1 +- 0.2 and pixel noise of 4 (0-255 units).
# On pick_place (600 demos, GCBC) it held 1.00 / 1.00 / 0.95 at d0-d2 under `--perturb camera` where the
# unaugmented model fell to 0.30 at d0 (issue 18's trial); the random shift did not blur what the privileged
# regression reads.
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
augment_pad_px: 3
augment_brightness: 0.2
augment_pixel_noise_std: 4
threads: 1
val_batches: 8
