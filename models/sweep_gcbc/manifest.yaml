format: hypergoal-bundle
format_version: 1
variant: gcbc
conditioning: none
opset: 17
exporter: torchscript
created_utc: '2026-12-14T19:00:11+00:00'
checkpoint:
  file: model.pt
  sha256: 16f996f95799949a983cfde603d44001d560838d44263e421561526cd48f29b4
  seed: 0
  progress:
    stage: 3
    epoch: 48
    step: 24336
training:
  tasks:
  - sweep
  difficulties:
  - d0
  - d1
  - d2
  demos: 600
  frames: 143271
graphs:
  encoder:
    file: encoder.onnx
    inputs:
      image:
        shape:
        - batch
        - 128
        - 128
        - 3
        dtype: uint8
    outputs:
      latent:
        shape:
        - batch
        - 64
        dtype: float32
    int8: false
    fp16_weights: false
  proprio:
    file: proprio.onnx
    inputs:
      proprio_norm:
        shape:
        - batch
        - 8
        dtype: float32
    outputs:
      proprio_embed:
        shape:
        - batch
        - 16
        dtype: float32
    int8: false
    fp16_weights: false
  policy:
    file: policy.onnx
    inputs:
      latent_prev:
        shape:
        - batch
        - 64
        dtype: float32
      latent_current:
        shape:
        - batch
        - 64
        dtype: float32
      latent_goal:
        shape:
        - batch
        - 64
        dtype: float32
      proprio_embed_prev:
        shape:
        - batch
        - 16
        dtype: float32
      proprio_embed:
        shape:
        - batch
        - 16
        dtype: float32
    outputs:
      action_norm:
        shape:
        - batch
        - 64
        dtype: float32
    int8: false
    fp16_weights: true
image:
  height_px: 128
  width_px: 128
  channels: 3
  dtype: uint8
  layout: HWC RGB
  crop_px: null
  size_px: 64
  resize: block mean rounded half up
  scale: 1/255
latent_dim: 64
proprio:
  dim: 8
  names:
  - joint1
  - joint2
  - joint3
  - joint4
  - joint5
  - joint6
  - joint7
  - gripper
  mean:
  - -0.03032902255654335
  - 0.1939951628446579
  - 0.020845726132392883
  - -2.3372459411621094
  - -0.018268495798110962
  - 0.956926703453064
  - -0.16658706963062286
  - 0.019978558644652367
  std:
  - 0.23372028768062592
  - 0.27999424934387207
  - 0.1418495774269104
  - 0.20846505463123322
  - 0.11368309706449509
  - 0.21233731508255005
  - 0.7940592169761658
  - 0.1100277379155159
  embed_dim: 16
action:
  dim: 8
  chunk: 8
  names:
  - joint1
  - joint2
  - joint3
  - joint4
  - joint5
  - joint6
  - joint7
  - gripper
  units: joint targets [rad], gripper opening [0, 1]
  mean:
  - -0.030342359095811844
  - 0.19292812049388885
  - 0.020914703607559204
  - -2.337369203567505
  - -0.018316548317670822
  - 0.9568766951560974
  - -0.16338859498500824
  - 0.0
  std:
  - 0.2342212200164795
  - 0.28263434767723083
  - 0.14244799315929413
  - 0.20911575853824615
  - 0.1136346235871315
  - 0.21295328438282013
  - 0.7951821684837341
  - 0.0010000000474974513
  ensemble_decay: 0.1
policy_input:
- latent_prev
- latent_current
- proprio_embed_prev
- proprio_embed
theta: null
goal:
  epsilon: 1.280235767364502
  metric: euclidean
  hold_ticks: 3
  calibration:
    epsilon: 1.280235767364502
    accuracy: 1.0
    recall: 1.0
    specificity: 1.0
    balanced_accuracy: 1.0
    positives: 274
    negatives: 1610
    goal_distance_median: 0.05335504561662674
    non_goal_distance_median: 5.417133331298828
    demos: 20
robot:
  name: panda
  joint_names:
  - joint1
  - joint2
  - joint3
  - joint4
  - joint5
  - joint6
  - joint7
  joint_lower_rad:
  - -2.8973
  - -1.7628
  - -2.8973
  - -3.0718
  - -2.8973
  - -1.6573
  - -2.8973
  joint_upper_rad:
  - 2.8973
  - 1.7628
  - 2.8973
  - -0.0698
  - 2.8973
  - 2.1127
  - 2.8973
  joint_velocity_max_rad_s:
  - 2.175
  - 2.175
  - 2.175
  - 2.175
  - 2.61
  - 2.61
  - 2.61
  gripper_range:
  - 0.0
  - 1.0
control:
  rate_hz: 20.0
parity:
  samples: 64 frames of 20 held-out demos
  fp32:
    latent_max_abs: 2.5033950805664062e-06
    theta_max_abs: null
    action_norm_max_abs: 2.1457672119140625e-06
    joint_max_abs_rad: 1.0782715662571718e-06
    joint_median_abs_rad: 4.739655068419779e-08
  fp16:
    latent_max_abs: 2.5033950805664062e-06
    theta_max_abs: null
    action_norm_max_abs: 0.0005595684051513672
    joint_max_abs_rad: 0.0002885501889977604
    joint_median_abs_rad: 1.3573922842624597e-05
    limit_joint_max_abs_rad: 0.005
files:
  encoder.onnx: c0954a7ab45fd98afc7d89bffe131647ce19a97db447c6c29ffcf98d7444aa8e
  policy.onnx: 9b966ec56281b4ba12d5980a700ec7c3b48d5b0ba3154e61670441ff4875bc17
  proprio.onnx: 8b0be4c1cfb131b91f7849fb551cd2a500cfd7fcf981cefb7521e581c6a1ce47
