format: hypergoal-bundle
format_version: 1
variant: gcbc
conditioning: none
opset: 17
exporter: torchscript
created_utc: '2026-12-14T22:09:02+00:00'
checkpoint:
  file: model.pt
  sha256: af08e035a7fafc3b2bdb434cbe95bf12f8ad3a593e56234030e9dd3070d92a66
  seed: 0
  progress:
    stage: 3
    epoch: 48
    step: 60192
training:
  tasks:
  - sweep
  difficulties:
  - d0
  - d1
  - d2
  demos: 1400
  frames: 356762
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
  - -0.011998054571449757
  - 0.19973237812519073
  - 0.008840824477374554
  - -2.337329626083374
  - -0.008855330757796764
  - 0.9628888964653015
  - -0.07571709901094437
  - 0.018905997276306152
  std:
  - 0.23512326180934906
  - 0.27964627742767334
  - 0.1412605494260788
  - 0.22459377348423004
  - 0.11149585992097855
  - 0.21251331269741058
  - 0.7946105599403381
  - 0.10688727349042892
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
  - -0.012000001035630703
  - 0.19863703846931458
  - 0.008864248171448708
  - -2.337435245513916
  - -0.008946544490754604
  - 0.9628719687461853
  - -0.07433360815048218
  - 0.0
  std:
  - 0.2356639802455902
  - 0.2823135554790497
  - 0.1418697088956833
  - 0.2252240777015686
  - 0.11144958436489105
  - 0.21315518021583557
  - 0.7953682541847229
  - 0.0010000000474974513
  ensemble_decay: 0.1
policy_input:
- latent_prev
- latent_current
- proprio_embed_prev
- proprio_embed
theta: null
goal:
  epsilon: 0.8111698627471924
  metric: euclidean
  hold_ticks: 3
  calibration:
    epsilon: 0.8111698627471924
    accuracy: 1.0
    recall: 1.0
    specificity: 1.0
    balanced_accuracy: 1.0
    positives: 620
    negatives: 8926
    goal_distance_median: 0.022628378123044968
    non_goal_distance_median: 5.715627670288086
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
    latent_max_abs: 2.294778823852539e-06
    theta_max_abs: null
    action_norm_max_abs: 6.9141387939453125e-06
    joint_max_abs_rad: 1.291858211516228e-06
    joint_median_abs_rad: 5.369760458506789e-08
  fp16:
    latent_max_abs: 2.294778823852539e-06
    theta_max_abs: null
    action_norm_max_abs: 0.001337498426437378
    joint_max_abs_rad: 0.0003812522627413273
    joint_median_abs_rad: 1.7162656149594113e-05
    limit_joint_max_abs_rad: 0.005
files:
  encoder.onnx: ec3b49f8acf5803f543a3064c56f213292d21b8f294c43da02884076e71f0aa4
  policy.onnx: 13ea321f8c0d7a4c5afc0a089f2351474b8523d1df555fc7a5b2e6c188a544a6
  proprio.onnx: c80ce595150684d8133d4222cfbd67fce0fa41fe635098422e4ba3abae411364
