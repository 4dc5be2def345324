# As default.yaml but the paper's single-step form: the target MLP predicts one action (chunk k = 1).
data:
  image_size_px: 64
  chunk: 1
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
  # The paper's lambda = 1 stalled the privileged regression of encoder pretraining at the mean-prediction level
  # (standardised MSE 0.61 after 600 steps vs 0.45-0.48 with 0 or 0.1); 0.1 keeps the shaping without the stall.
  lambda_pred: 0.1
  lambda_dist: 0.1
  dist_margin: 0.0
  lambda_privileged: 1.0
  shaping_fraction: 0.25  # in pretraining, L_pred and L_dist use a quarter of each batch (3x cheaper steps)
stages:
  pretrain_epochs: 16     # (a) encoder: privileged-state regression + shaping losses
  policy_epochs: 40       # (b) encoder frozen, latents cached: hypernetwork + policy + dynamics
  finetune_epochs: 0      # (c) optional end-to-end fine-tuning; keep only if closed-loop success says so
augment_pad_px: 0        # random-shift augmentation [px]; the camera is fixed and absolute positions must stay readable
threads: 2
val_batches: 8
