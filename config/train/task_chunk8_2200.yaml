# For the 2200-demo sets (200 d0 + 1000 d1 + 1000 d2): task_chunk8.yaml's model and losses, with the budget that made
# GCBC good there (48 policy epochs) and, run with --pretrain-from on the 600-demo encoder, one more pretraining epoch
# over all 2200 demos (3.7x an epoch of 600 demos: the encoder sees 1.6x the samples it had; ~40 min on a shared core).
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
  pretrain_epochs: 1       # (a) encoder: privileged-state regression + shaping losses
  policy_epochs: 48        # (b) encoder frozen, latents cached
  finetune_epochs: 0
augment_pad_px: 0
threads: 1                 # the other core collects demos or runs rollouts meanwhile
val_batches: 8
