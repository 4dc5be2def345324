format: hypergoal-bundle
format_version: 1
variant: full
conditioning: per_step
opset: 17
exporter: torchscript
created_utc: '2026-12-14T09:46:52+00:00'
checkpoint:
  file: pick_place_d0_full.pt
  sha256: 57ce8e5bb269a26cc2eeca5e698f4133ffa1bb14ba996eb22d76b27d7acc20ed
  seed: 0
  progress:
    stage: 3
    epoch: 40
    step: 5824
training:
  tasks:
  - pick_place
  difficulties:
  - d0
  demos: 200
  frames: 29382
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
  - 0.004120166413486004
  - 0.11281183362007141
  - 0.0019514210289344192
  - -2.3834264278411865
  - -0.00032736247521825135
  - 0.9290168285369873
  - 0.006734057795256376
  - 0.8063417077064514
  std:
  - 0.1749921292066574
  - 0.2556627690792084
  - 0.07796832919120789
  - 0.05645495280623436
  - 0.029973506927490234
  - 0.21948477625846863
  - 0.2660158574581146
  - 0.2237260937690735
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
  - 0.00408748397603631
  - 0.11289571225643158
  - 0.0020390362478792667
  - -2.383568525314331
  - -0.00033271245774812996
  - 0.9289809465408325
  - 0.006718697026371956
  - 0.6040831804275513
  std:
  - 0.17540229856967926
  - 0.2587626874446869
  - 0.07808256894350052
  - 0.05658610537648201
  - 0.027833251282572746
  - 0.22107668220996857
  - 0.2665277123451233
  - 0.48904672265052795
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
  epsilon: 1.5754705667495728
  metric: euclidean
  hold_ticks: 3
  calibration:
    epsilon: 1.5754705667495728
    accuracy: 1.0
    recall: 1.0
    specificity: 1.0
    balanced_accuracy: 1.0
    positives: 282
    negatives: 1792
    goal_distance_median: 0.04344281926751137
    non_goal_distance_median: 9.299795150756836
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
    latent_max_abs: 6.020069122314453e-06
    theta_max_abs: 3.039836883544922e-06
    action_norm_max_abs: 1.0371208190917969e-05
    joint_max_abs_rad: 2.2401234218705213e-06
    joint_median_abs_rad: 3.136437598527664e-08
files:
  encoder.onnx: c9cee9ea4f29feb62016aad5335439b7417b7eb70a4fca4913b28ed834165323
  hypernet.onnx: d03b0b2a0905ddcc33ff08e09e9d776e731897f22ab3e343b0bf690d87560bdc
  proprio.onnx: 84725c83b52a2ed15e837b92449b571a53c702cffbe3ddf7d9ea37f730705153
