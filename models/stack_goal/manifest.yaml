format: hypergoal-bundle
format_version: 2
variant: goal
conditioning: per_goal
opset: 17
exporter: torchscript
created_utc: '2026-12-25T00:20:55+00:00'
checkpoint:
  file: model.pt
  sha256: 450ff9abe79603b3bcea8bad7b7b3b249d88a66150a71d0c5f4191ab41903d7c
  seed: 0
  progress:
    stage: 3
    epoch: 12
    step: 3852
training:
  tasks:
  - stack
  difficulties:
  - d0
  - d1
  - d2
  demos: 600
  frames: 91257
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
  hypernet_goal:
    file: hypernet_goal.onnx
    inputs:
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
  - 0.001112833502702415
  - 0.09656870365142822
  - 0.001799965975806117
  - -2.3654074668884277
  - -0.0006151847774162889
  - 0.8948904871940613
  - 0.0008608779171481729
  - 0.8034200072288513
  std:
  - 0.14652316272258759
  - 0.2551684081554413
  - 0.0721866562962532
  - 0.10611874610185623
  - 0.036243047565221786
  - 0.20909838378429413
  - 0.3196179270744324
  - 0.22419898211956024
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
  - 0.0010648665484040976
  - 0.09728838503360748
  - 0.0019238004460930824
  - -2.365579605102539
  - -0.0006548045203089714
  - 0.8952568173408508
  - 0.0008040295797400177
  - 0.596721351146698
  std:
  - 0.14640673995018005
  - 0.2563629150390625
  - 0.07050547003746033
  - 0.105466827750206
  - 0.03275898098945618
  - 0.2098984271287918
  - 0.31951525807380676
  - 0.4905557930469513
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
  epsilon: 1.6054093837738037
  metric: euclidean
  hold_ticks: 3
  epsilon_source: held-out demos
  calibration:
    epsilon: 1.6054093837738037
    accuracy: 1.0
    recall: 1.0
    specificity: 1.0
    balanced_accuracy: 1.0
    positives: 542
    negatives: 5724
    goal_distance_median: 0.022288605570793152
    non_goal_distance_median: 4.941340446472168
    demos: 60
    rule: epsilon maximises the worst balanced accuracy of clean, standard, standard_goal (below the clean non-goal median)
    serves:
    - clean
    - standard
    - standard_goal
    epsilon_clean_only: 1.5202758312225342
    perturbed:
      standard:
        accuracy: 1.0
        recall: 1.0
        specificity: 1.0
        balanced_accuracy: 1.0
        positives: 542
        negatives: 5724
        goal_distance_median: 0.13658946752548218
        non_goal_distance_median: 4.9217119216918945
      standard_goal:
        accuracy: 1.0
        recall: 1.0
        specificity: 1.0
        balanced_accuracy: 1.0
        positives: 542
        negatives: 5724
        goal_distance_median: 0.15108521282672882
        non_goal_distance_median: 4.922919273376465
      strong:
        accuracy: 1.0
        recall: 1.0
        specificity: 1.0
        balanced_accuracy: 1.0
        positives: 542
        negatives: 5724
        goal_distance_median: 0.4609159231185913
        non_goal_distance_median: 4.89182186126709
      strong_goal:
        accuracy: 1.0
        recall: 1.0
        specificity: 1.0
        balanced_accuracy: 1.0
        positives: 542
        negatives: 5724
        goal_distance_median: 0.6877814531326294
        non_goal_distance_median: 4.866098403930664
  latent_distance_max: 18.055551528930664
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
    latent_max_abs: 2.0265579223632812e-06
    theta_max_abs: 8.344650268554688e-07
    action_norm_max_abs: 2.1457672119140625e-06
    joint_max_abs_rad: 3.4280267868780356e-07
    joint_median_abs_rad: 2.521472097782862e-08
  fp16:
    latent_max_abs: 2.0265579223632812e-06
    theta_max_abs: 0.00023758411407470703
    action_norm_max_abs: 0.0013289451599121094
    joint_max_abs_rad: 0.00014645291958004236
    joint_median_abs_rad: 1.07921323433402e-05
    limit_joint_max_abs_rad: 0.005
camera:
  source: 9150 frames of 60 held-out validation demos
  frames: 9150
  height_px: 128
  width_px: 128
  percentiles:
  - 1.0
  - 99.0
  seen:
    channel_mean:
      low:
      - 184.09133422851562
      - 159.01702270507812
      - 125.89247192382813
      high:
      - 193.7531872558594
      - 170.36313903808593
      - 139.029853515625
    channel_std:
      low:
      - 37.6315145915808
      - 31.930307434303295
      - 24.53616558290758
      high:
      - 45.6819073063809
      - 42.56174423809431
      - 43.80520429468962
    sharpness:
      low: 0.02043294419500457
      high: 0.03325362868188534
    saturated_fraction:
      low: 0.0
      high: 0.07834167480468757
  augmentation:
    brightness: 0.3
    contrast: 0.2
    pixel_noise_std: 8.0
    white_balance: 0.1
    blur_sigma_camera_px: 1.5
  accepted:
    channel_mean:
      low:
      - 113.03243078613279
      - 111.22740362548828
      - 75.4454185180664
      high:
      - 255.0
      - 221.47208074951172
      - 204.25147412109376
    channel_std:
      low:
      - 18.413143690031784
      - 16.654945061151313
      - 11.462802067694968
      high:
      - 72.85944787325906
      - 61.24492635972122
      - 60.98235276525125
    sharpness:
      low: 0.0002268092801532332
      high: 0.09046610981448891
    saturated_fraction:
      low: 0.0
      high: 0.07834167480468757
  frame_change:
    mean_abs_median: 2.143768310546875
    mean_abs_p99: 7.106484578450534
    identical_fraction: 0.0
    identical_run_max_frames: 1
