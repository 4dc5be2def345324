# As task_chunk8.yaml, with the camera's photometric degradations as augmentation of every image the encoder sees
# while pretraining: a gain per frame from 1 +- 0.15 and Gaussian pixel noise of 4 (0-255 units) -- what
# `hypergoal-eval --perturb camera` applies. Under that perturbation brightness alone broke the shipped pick_place
# model (bench/eval_camera.py, d0: 0.05 with brightness only, 0.45 with noise only, 0.20 with the camera pose jitter
# only, 0.00 with all three; docs/results.md). The pose jitter (~1-2 px at 64 px) is not augmented
# here: a random shift also blurs the absolute positions the privileged regression reads (augment_pad_px).
data:
  image_size_px: 64
  chunk: 8
  valid_fraction: 0.1
model:
  variant: full
  latent_dim: 64
  policy_hidden: [256, 256]
  blocks: 8
optim:
  lr: 0.001
  batch_size: 256
  grad_clip: 1.0
losses:
  lambda_pred: 0.1         # 1 stalled the privileged regression of encoder pretraining (see default.yaml)
  lambda_dist: 0.1
  dist_margin: 0.0
  lambda_privileged: 1.0
  shaping_fraction: 0.25
stages:
  pretrain_epochs: 6       # (a) encoder: privileged-state regression + shaping losses
  policy_epochs: 12        # (b) encoder frozen, latents cached
  finetune_epochs: 0
augment_pad_px: 0
augment_brightness: 0.15
augment_pixel_noise_std: 4.0
threads: 1                 # the other core collects demos or runs rollouts meanwhile
val_batches: 8
