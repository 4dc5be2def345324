# As task_chunk8_sharp.yaml (the cube-locating encoder) without the latent shaping losses: the ablation
# "full without latent shaping" of the full model trained with task_chunk8_sharp.yaml. It pretrains its own encoder
# (the shaping losses act in pretraining), with the same keypoint gain and privileged weights.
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
  lambda_pred: 0.0         # no latent shaping: the ablation of the method's L_pred ...
  lambda_dist: 0.0         # ... and L_dist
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
