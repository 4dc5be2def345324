# Default Hyper-GoalNet training (DESIGN §2 staged schedule), sized for 2 CPU cores.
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
  lr: 0.0005
  batch_size: 256
  grad_clip: 1.0
losses:
  lambda_pred: 1.0
  lambda_dist: 1.0
  dist_margin: 0.0
  lambda_privileged: 1.0
stages:
  pretrain_epochs: 8      # (a) encoder: privileged-state regression + shaping losses, random-shift augmentation
  policy_epochs: 60       # (b) encoder frozen, latents cached: hypernetwork + policy + dynamics
  finetune_epochs: 0      # (c) optional end-to-end fine-tuning; keep only if closed-loop success says so
augment_pad_px: 4
threads: 2
val_batches: 8
