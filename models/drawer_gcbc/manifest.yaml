format: hypergoal-bundle
format_version: 2
variant: gcbc
conditioning: none
opset: 17
exporter: torchscript
created_utc: '2026-12-14T21:38:07+00:00'
checkpoint:
  file: model.pt
  sha256: 513702483f4542769f49ddd1f36eeb5673aaf9f57de0c41faafef33f74593bba
  seed: 0
  progress:
    stage: 3
    epoch: 12
    step: 3576
training:
  tasks:
  - drawer
  difficulties:
  - d0
  - d1
  - d2
  demos: 600
  frames: 84519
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
  - -0.023273956030607224
  - -0.04562412574887276
  - 0.013747524470090866
  - -2.553561210632324
  - -0.028016021475195885
  - 0.9387557506561279
  - -0.3118981420993805
  - 0.6972602009773254
  std:
  - 0.20140592753887177
  - 0.2921380400657654
  - 0.1972230225801468
  - 0.20184485614299774
  - 0.125601127743721
  - 0.2703862488269806
  - 1.0311161279678345
  - 0.32041844725608826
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
  - -0.02307022549211979
  - -0.04582856968045235
  - 0.01350767444819212
  - -2.5536863803863525
  - -0.028062796220183372
  - 0.938185453414917
  - -0.3137858808040619
  - 0.6426990032196045
  std:
  - 0.20318150520324707
  - 0.29506686329841614
  - 0.1995224952697754
  - 0.2029803842306137
  - 0.12573540210723877
  - 0.2711227238178253
  - 1.0390493869781494
  - 0.4208715558052063
  ensemble_decay: 0.1
policy_input:
- latent_prev
- latent_current
- proprio_embed_prev
- proprio_embed
theta: null
goal:
  epsilon: 1.8226126432418823
  metric: euclidean
  hold_ticks: 3
  calibration:
    epsilon: 1.8226126432418823
    accuracy: 1.0
    recall: 1.0
    specificity: 1.0
    balanced_accuracy: 1.0
    positives: 681
    negatives: 3521
    goal_distance_median: 0.01449638232588768
    non_goal_distance_median: 9.3818998336792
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
    latent_max_abs: 3.5762786865234375e-06
    theta_max_abs: null
    action_norm_max_abs: 7.927417755126953e-06
    joint_max_abs_rad: 1.6102363815662102e-06
    joint_median_abs_rad: 6.464069457479127e-08
  fp16:
    latent_max_abs: 3.5762786865234375e-06
    theta_max_abs: null
    action_norm_max_abs: 0.0005756616592407227
    joint_max_abs_rad: 0.0004766299680341035
    joint_median_abs_rad: 1.743413849908393e-05
    limit_joint_max_abs_rad: 0.005
camera:
  source: '3 expert demos rendered by the simulator (drawer: 1 d0, 1 d1, 1 d2)'
  frames: 428
  height_px: 128
  width_px: 128
  percentiles:
  - 1.0
  - 99.0
  seen:
    channel_mean:
      low:
      - 173.70122009277344
      - 146.70402954101561
      - 113.31736267089843
      high:
      - 186.17880737304688
      - 159.16263732910156
      - 130.74872802734376
    channel_std:
      low:
      - 41.5684671940601
      - 36.284843908413116
      - 30.052776001248333
      high:
      - 50.29765354810209
      - 45.632014032499
      - 48.39699760165701
    sharpness:
      low: 0.0394122357593907
      high: 0.06259524696523507
    saturated_fraction:
      low: 0.0050823974609375
      high: 0.0795733642578125
  augmentation:
    brightness: 0.0
    contrast: 0.0
    pixel_noise_std: 0.0
  accepted:
    channel_mean:
      low:
      - 173.70122009277344
      - 146.70402954101561
      - 113.31736267089843
      high:
      - 186.17880737304688
      - 159.16263732910156
      - 130.74872802734376
    channel_std:
      low:
      - 41.5684671940601
      - 36.284843908413116
      - 30.052776001248333
      high:
      - 50.29765354810209
      - 45.632014032499
      - 48.39699760165701
    sharpness:
      low: 0.0394122357593907
      high: 0.06259524696523507
    saturated_fraction:
      low: 0.0050823974609375
      high: 0.0795733642578125
  frame_change:
    mean_abs_median: 1.05877685546875
    mean_abs_p99: 3.3663256835937494
    identical_fraction: 0.0
    identical_run_max_frames: 1
