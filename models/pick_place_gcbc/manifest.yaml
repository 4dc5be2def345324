format: hypergoal-bundle
format_version: 1
variant: gcbc
conditioning: none
opset: 17
exporter: torchscript
created_utc: '2026-12-14T17:42:56+00:00'
checkpoint:
  file: model.pt
  sha256: 5231573c237e564fee9e7a921c4fa93518fa37bbe6a9fc5ed4e777ebf0d3951f
  seed: 0
  progress:
    stage: 3
    epoch: 48
    step: 55200
training:
  tasks:
  - pick_place
  difficulties:
  - d0
  - d1
  - d2
  demos: 2200
  frames: 326720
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
  - 0.0024515653494745493
  - 0.11328048259019852
  - 0.0015041056321933866
  - -2.379589319229126
  - 2.942840183095541e-05
  - 0.9251753687858582
  - 0.004210128914564848
  - 0.8069135546684265
  std:
  - 0.1860538125038147
  - 0.26478320360183716
  - 0.09020306169986725
  - 0.1186293438076973
  - 0.0447307713329792
  - 0.22222280502319336
  - 0.3873324990272522
  - 0.22361095249652863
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
  - 0.0024090593215078115
  - 0.1132977083325386
  - 0.0015221836511045694
  - -2.3796963691711426
  - -4.200586408842355e-05
  - 0.9251129031181335
  - 0.004217813257128
  - 0.6049409508705139
  std:
  - 0.18648460507392883
  - 0.267903208732605
  - 0.09061909466981888
  - 0.11904557794332504
  - 0.043572574853897095
  - 0.22389240562915802
  - 0.38730403780937195
  - 0.48886337876319885
  ensemble_decay: 0.1
policy_input:
- latent_prev
- latent_current
- proprio_embed_prev
- proprio_embed
theta: null
goal:
  epsilon: 1.065618634223938
  metric: euclidean
  hold_ticks: 3
  calibration:
    epsilon: 1.065618634223938
    accuracy: 1.0
    recall: 1.0
    specificity: 1.0
    balanced_accuracy: 1.0
    positives: 280
    negatives: 1802
    goal_distance_median: 0.06805486232042313
    non_goal_distance_median: 6.81491756439209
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
    latent_max_abs: 3.4570693969726562e-06
    theta_max_abs: null
    action_norm_max_abs: 9.655952453613281e-06
    joint_max_abs_rad: 7.848940413168748e-07
    joint_median_abs_rad: 4.168255784975372e-08
files:
  encoder.onnx: 1ed46aaf4295181a9c088ac5319899590300f6e604c50bae0b15cafcbe5db097
  policy.onnx: a5c02b6be7058f1ad5a1ebea1ceef70cf8cb5d4fb81ed54eafefebc44d13af40
  proprio.onnx: 38804f446050c3ba46f5b95bec2d026cb3e232e6605ff925e2bd137454a9aee9
