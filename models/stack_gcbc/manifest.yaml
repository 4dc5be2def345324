format: hypergoal-bundle
format_version: 2
variant: gcbc
conditioning: none
opset: 17
exporter: torchscript
created_utc: '2026-12-25T00:03:03+00:00'
checkpoint:
  file: model.pt
  sha256: 31bd6d68772f093eaf52ae703b4d573d921c6d333a0f3d73c478be457414af03
  seed: 0
  progress:
    stage: 3
    epoch: 12
    step: 5778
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
theta: null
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
    theta_max_abs: null
    action_norm_max_abs: 2.2351741790771484e-06
    joint_max_abs_rad: 3.808918620507029e-07
    joint_median_abs_rad: 2.856689107488819e-08
  fp16:
    latent_max_abs: 2.0265579223632812e-06
    theta_max_abs: null
    action_norm_max_abs: 0.0007987022399902344
    joint_max_abs_rad: 0.0001416917802998796
    joint_median_abs_rad: 7.981650924193673e-06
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
