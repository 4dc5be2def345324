format: hypergoal-bundle
format_version: 2
variant: full
conditioning: per_step
opset: 17
exporter: torchscript
created_utc: '2026-12-15T03:22:40+00:00'
checkpoint:
  file: model.pt
  sha256: a32ad8aa9232728794ca438ce145259aa1f36218ec1ee6226e1f9478ac546af5
  seed: 0
  progress:
    stage: 3
    epoch: 12
    step: 3816
training:
  tasks:
  - stack
  difficulties:
  - d0
  - d1
  - d2
  demos: 600
  frames: 90397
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
  - 0.001955649582669139
  - 0.09391383081674576
  - 0.0011581068392843008
  - -2.3651468753814697
  - -0.00010486401151865721
  - 0.8914157748222351
  - 0.005296421702951193
  - 0.8055847883224487
  std:
  - 0.14567843079566956
  - 0.2531886696815491
  - 0.07066690921783447
  - 0.10664329677820206
  - 0.03450586274266243
  - 0.20853187143802643
  - 0.31984183192253113
  - 0.22400355339050293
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
  - 0.0019302633590996265
  - 0.09372729808092117
  - 0.0012904058676213026
  - -2.3652491569519043
  - -0.00016210743342526257
  - 0.891400158405304
  - 0.005359785631299019
  - 0.6021084189414978
  std:
  - 0.1460064947605133
  - 0.25622275471687317
  - 0.07082568109035492
  - 0.1068124920129776
  - 0.03254805877804756
  - 0.20989538729190826
  - 0.32012438774108887
  - 0.48946285247802734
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
  epsilon: 1.9309990406036377
  metric: euclidean
  hold_ticks: 3
  epsilon_source: held-out demos
  calibration:
    epsilon: 1.9309990406036377
    accuracy: 1.0
    recall: 1.0
    specificity: 1.0
    balanced_accuracy: 1.0
    positives: 645
    negatives: 5590
    goal_distance_median: 0.03317182511091232
    non_goal_distance_median: 6.367097854614258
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
    latent_max_abs: 2.2649765014648438e-06
    theta_max_abs: 1.4901161193847656e-06
    action_norm_max_abs: 7.584691047668457e-06
    joint_max_abs_rad: 6.869124149488925e-07
    joint_median_abs_rad: 3.0544132556542536e-08
  fp16:
    latent_max_abs: 2.2649765014648438e-06
    theta_max_abs: 0.0002325214445590973
    action_norm_max_abs: 0.0009602606296539307
    joint_max_abs_rad: 0.0001740941370371729
    joint_median_abs_rad: 8.341227839991916e-06
    limit_joint_max_abs_rad: 0.005
camera:
  source: '3 expert demos rendered by the simulator (stack: 1 d0, 1 d1, 1 d2)'
  frames: 449
  height_px: 128
  width_px: 128
  percentiles:
  - 1.0
  - 99.0
  seen:
    channel_mean:
      low:
      - 183.76530029296876
      - 158.85282958984374
      - 126.06883544921875
      high:
      - 192.5901513671875
      - 168.5188525390625
      - 136.9188037109375
    channel_std:
      low:
      - 38.76859004176946
      - 31.998445570470217
      - 24.606592947695106
      high:
      - 45.68314424581943
      - 41.924666645049
      - 42.25655818519987
    sharpness:
      low: 0.020975312812720755
      high: 0.0334356216674297
    saturated_fraction:
      low: 0.00018310546875
      high: 0.0713818359375
  augmentation:
    brightness: 0.0
    contrast: 0.0
    pixel_noise_std: 0.0
  accepted:
    channel_mean:
      low:
      - 183.76530029296876
      - 158.85282958984374
      - 126.06883544921875
      high:
      - 192.5901513671875
      - 168.5188525390625
      - 136.9188037109375
    channel_std:
      low:
      - 38.76859004176946
      - 31.998445570470217
      - 24.606592947695106
      high:
      - 45.68314424581943
      - 41.924666645049
      - 42.25655818519987
    sharpness:
      low: 0.020975312812720755
      high: 0.0334356216674297
    saturated_fraction:
      low: 0.00018310546875
      high: 0.0713818359375
  frame_change:
    mean_abs_median: 1.8136393229166665
    mean_abs_p99: 4.845212809244794
    identical_fraction: 0.0
    identical_run_max_frames: 1
