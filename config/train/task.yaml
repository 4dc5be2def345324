# One model per task on demos of all three difficulties (~600 demos, ~90k frames), sized for 2 shared CPU cores.
# Single-step actions (chunk k = 1): at the same budget k = 1 reached 19/20 closed loop vs 12/20 for k = 8 (docs/results.md).
# With 3x the demos of default.yaml each epoch is 3x longer, so fewer epochs give as many optimiser steps.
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
threads: 1                 # the other core collects demos or runs rollouts meanwhile
val_batches: 8
