format: hypergoal-bundle
format_version: 2
variant: full
conditioning: per_step
opset: 17
exporter: torchscript
created_utc: '2026-12-15T06:31:58+00:00'
checkpoint:
  file: model.pt
  sha256: c9b425e6adb3cc424de94a989ba183b82bf7a0fa460460ee3fee0cabe3d1430d
  seed: 1
  progress:
    stage: 3
    epoch: 12
    step: 6084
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
  hypernet:
    file: hypernet.onnx
    inputs:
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
    outputs:
      theta:
        shape:
        - batch
        - Concattheta_dim_1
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
theta:
  dims:
  - 160
  - 256
  - 256
  - 64
  activation: silu
  size: 123456
  layers:
  - in: 160
    out: 256
    weight_offset: 0
    bias_offset: 40960
  - in: 256
    out: 256
    weight_offset: 41216
    bias_offset: 106752
  - in: 256
    out: 64
    weight_offset: 107008
    bias_offset: 123392
goal:
  epsilon: 1.2219765186309814
  metric: euclidean
  hold_ticks: 3
  epsilon_source: held-out demos
  calibration:
    epsilon: 1.2219765186309814
    accuracy: 1.0
    recall: 1.0
    specificity: 1.0
    balanced_accuracy: 1.0
    positives: 627
    negatives: 7566
    goal_distance_median: 0.01668999157845974
    non_goal_distance_median: 4.433770656585693
    demos: 60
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
  samples: 64 frames of 60 held-out demos
  fp32:
    latent_max_abs: 1.9073486328125e-06
    theta_max_abs: 2.7418136596679688e-06
    action_norm_max_abs: 3.0994415283203125e-06
    joint_max_abs_rad: 1.7062758388419752e-06
    joint_median_abs_rad: 5.0538957907519944e-08
  fp16:
    latent_max_abs: 1.9073486328125e-06
    theta_max_abs: 0.00032198429107666016
    action_norm_max_abs: 0.0007278919219970703
    joint_max_abs_rad: 0.00031566101824864745
    joint_median_abs_rad: 1.370844529446913e-05
    limit_joint_max_abs_rad: 0.005
camera:
  source: '3 expert demos rendered by the simulator (sweep: 1 d0, 1 d1, 1 d2)'
  frames: 738
  height_px: 128
  width_px: 128
  percentiles:
  - 1.0
  - 99.0
  seen:
    channel_mean:
      low:
      - 184.29954956054686
      - 159.92977661132812
      - 125.93978088378907
      high:
      - 193.81530700683595
      - 171.79303955078126
      - 143.66858093261717
    channel_std:
      low:
      - 40.797858309091716
      - 33.154784754564496
      - 29.389149367577318
      high:
      - 47.16600488351005
      - 43.08984596551764
      - 49.888562125811305
    sharpness:
      low: 0.01762790149840766
      high: 0.03149448859186091
    saturated_fraction:
      low: 0.00018310546875
      high: 0.10586669921875
  augmentation:
    brightness: 0.0
    contrast: 0.0
    pixel_noise_std: 0.0
  accepted:
    channel_mean:
      low:
      - 184.29954956054686
      - 159.92977661132812
      - 125.93978088378907
      high:
      - 193.81530700683595
      - 171.79303955078126
      - 143.66858093261717
    channel_std:
      low:
      - 40.797858309091716
      - 33.154784754564496
      - 29.389149367577318
      high:
      - 47.16600488351005
      - 43.08984596551764
      - 49.888562125811305
    sharpness:
      low: 0.01762790149840766
      high: 0.03149448859186091
    saturated_fraction:
      low: 0.00018310546875
      high: 0.10586669921875
  frame_change:
    mean_abs_median: 1.5376993815104167
    mean_abs_p99: 3.971319173177078
    identical_fraction: 0.0
    identical_run_max_frames: 1
