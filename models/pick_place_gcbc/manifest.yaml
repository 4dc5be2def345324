format: hypergoal-bundle
format_version: 1
variant: gcbc
conditioning: none
opset: 17
exporter: torchscript
created_utc: '2026-12-14T21:12:26+00:00'
checkpoint:
  file: model.pt
  sha256: 29d1d1348eb6ee1d8c6bc1c5d1fa226db4cf428535d1d4f54b41a7ab1d8090e0
  seed: 0
  progress:
    stage: 3
    epoch: 48
    step: 56352
training:
  tasks:
  - pick_place
  difficulties:
  - d0
  - d1
  - d2
  demos: 2200
  frames: 350601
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
  - 0.002761628944426775
  - 0.12943561375141144
  - 0.00156737572979182
  - -2.375232458114624
  - -3.188642585882917e-05
  - 0.936326265335083
  - 0.0047604539431631565
  - 0.8050742745399475
  std:
  - 0.1849946826696396
  - 0.26308223605155945
  - 0.09012120962142944
  - 0.12458659708499908
  - 0.045679282397031784
  - 0.21933819353580475
  - 0.3901398479938507
  - 0.22473114728927612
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
  - 0.0026786986272782087
  - 0.1266065090894699
  - 0.001576983486302197
  - -2.375920057296753
  - -7.704128074692562e-05
  - 0.9345563054084778
  - 0.0047309682704508305
  - 0.6130325198173523
  std:
  - 0.18532395362854004
  - 0.26689672470092773
  - 0.09043010324239731
  - 0.12442941218614578
  - 0.044409170746803284
  - 0.2213989794254303
  - 0.38969799876213074
  - 0.48705610632896423
  ensemble_decay: 0.1
policy_input:
- latent_prev
- latent_current
- proprio_embed_prev
- proprio_embed
theta: null
goal:
  epsilon: 0.6299691796302795
  metric: euclidean
  hold_ticks: 3
  calibration:
    epsilon: 0.6299691796302795
    accuracy: 1.0
    recall: 1.0
    specificity: 1.0
    balanced_accuracy: 1.0
    positives: 655
    negatives: 5833
    goal_distance_median: 0.024014554917812347
    non_goal_distance_median: 6.578543663024902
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
    latent_max_abs: 2.7418136596679688e-06
    theta_max_abs: null
    action_norm_max_abs: 8.344650268554688e-06
    joint_max_abs_rad: 6.503786948997003e-07
    joint_median_abs_rad: 4.9486526876307835e-08
  fp16:
    latent_max_abs: 2.7418136596679688e-06
    theta_max_abs: null
    action_norm_max_abs: 0.0011796355247497559
    joint_max_abs_rad: 0.0001624553115107119
    joint_median_abs_rad: 1.4155063581711147e-05
    limit_joint_max_abs_rad: 0.005
files:
  encoder.onnx: 174a84478bb7f12571e89655b91aae85850b505eb5ccf3c4aeeeb29cebaccca5
  policy.onnx: a0301ab9c55848ca9aac7fd1ba245e0e42e9966ac3298bbd40b5cab96480ec3f
  proprio.onnx: 696251773afd9736790b2d53cacd17c6c76ba09640d4bb9a3b1a73597dcb6173
