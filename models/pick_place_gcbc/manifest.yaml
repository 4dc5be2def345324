format: hypergoal-bundle
format_version: 2
variant: gcbc
conditioning: none
opset: 17
exporter: torchscript
created_utc: '2026-12-15T02:38:15+00:00'
checkpoint:
  file: model.pt
  sha256: c20468fb109cae13b9afb418f667a4d6ca5d213d97a6c2253080538f8bbb5bda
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
  epsilon: 2.467
  metric: euclidean
  hold_ticks: 3
  epsilon_source: --epsilon
  calibration:
    epsilon: 1.5917965173721313
    accuracy: 1.0
    recall: 1.0
    specificity: 1.0
    balanced_accuracy: 1.0
    positives: 655
    negatives: 5833
    goal_distance_median: 0.03511865437030792
    non_goal_distance_median: 6.264566421508789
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
    theta_max_abs: null
    action_norm_max_abs: 5.0067901611328125e-06
    joint_max_abs_rad: 1.0220236390523496e-06
    joint_median_abs_rad: 3.7280820208707155e-08
  fp16:
    latent_max_abs: 1.9073486328125e-06
    theta_max_abs: null
    action_norm_max_abs: 0.0038270950317382812
    joint_max_abs_rad: 0.0001878244656836614
    joint_median_abs_rad: 1.1768293916247785e-05
    limit_joint_max_abs_rad: 0.005
camera:
  source: '4 expert demos rendered by the simulator (pick_place: 2 d0, 1 d1, 1 d2)'
  frames: 596
  height_px: 128
  width_px: 128
  percentiles:
  - 1.0
  - 99.0
  seen:
    channel_mean:
      low:
      - 182.5721649169922
      - 158.76717834472657
      - 125.96652526855469
      high:
      - 193.61841735839843
      - 169.9449493408203
      - 138.7338409423828
    channel_std:
      low:
      - 40.728659786711354
      - 33.4102312468254
      - 30.286255936105427
      high:
      - 47.06197306731935
      - 43.93900094836303
      - 49.227476731247236
    sharpness:
      low: 0.025831842627195973
      high: 0.03901621843041222
    saturated_fraction:
      low: 0.00018310546875
      high: 0.08880615234375
  augmentation:
    brightness: 0.0
    contrast: 0.0
    pixel_noise_std: 0.0
  accepted:
    channel_mean:
      low:
      - 182.5721649169922
      - 158.76717834472657
      - 125.96652526855469
      high:
      - 193.61841735839843
      - 169.9449493408203
      - 138.7338409423828
    channel_std:
      low:
      - 40.728659786711354
      - 33.4102312468254
      - 30.286255936105427
      high:
      - 47.06197306731935
      - 43.93900094836303
      - 49.227476731247236
    sharpness:
      low: 0.025831842627195973
      high: 0.03901621843041222
    saturated_fraction:
      low: 0.00018310546875
      high: 0.08880615234375
  frame_change:
    mean_abs_median: 1.6115315755208335
    mean_abs_p99: 4.585287068684901
    identical_fraction: 0.0
    identical_run_max_frames: 1
