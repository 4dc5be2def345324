# As task.yaml with a chunk of k = 8 actions blended by temporal ensembling. In hypergoal-eval's closed loop, which
# runs until the runtime's own goal detection fires (the arm must also go home), the k = 1 model of task.yaml placed
# the cube and then re-grasped it instead of going home, while the d0-only k = 8 model did go home; this config
# tests k = 8 on task.yaml's data and budget.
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
threads: 1                 # the other core collects demos or runs rollouts meanwhile
val_batches: 8
