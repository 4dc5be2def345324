# task_chunk8_sharp_aug.yaml with the view consistency term in encoder pretraining (losses.consistency_weight,
# training/losses.py consistency_loss): two independent augmentations of the same frame are pulled together relative
# to the latent distance between different frames, so the goal scene under another exposure stays near its goal
# image. Its effect is read against task_chunk8_sharp_aug.yaml on the same data and seed: the checkpoints'
# goal_calibration (clean / standard / strong detection accuracy, docs/export.md).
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
  consistency_weight: 1.0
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
