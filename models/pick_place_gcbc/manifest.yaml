format: hypergoal-bundle
format_version: 1
variant: gcbc
conditioning: none
opset: 17
exporter: torchscript
created_utc: '2026-12-15T00:34:02+00:00'
checkpoint:
  file: model.pt
  sha256: 1e95bb09d0277386e87185668a53095db3b3adf557514789a639f152007a0065
  seed: 0
  progress:
    stage: 3
    epoch: 12
    step: 5634
training:
  tasks:
  - pick_place
  difficulties:
  - d0
  - d1
  - d2
  demos: 600
  frames: 88874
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
  - -0.0023773799184709787
  - 0.11535564064979553
  - 0.0005878230440430343
  - -2.3771562576293945
  - -0.00011906465806532651
  - 0.9249480366706848
  - -0.009599713608622551
  - 0.8069928884506226
  std:
  - 0.1844932734966278
  - 0.2630908489227295
  - 0.08605903387069702
  - 0.10643863677978516
  - 0.04176971688866615
  - 0.2212129682302475
  - 0.3689585030078888
  - 0.22358620166778564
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
  - -0.002387844491750002
  - 0.11543098092079163
  - 0.0006750153843313456
  - -2.3772857189178467
  - -0.00015791502664797008
  - 0.9249230027198792
  - -0.009526803158223629
  - 0.605213463306427
  std:
  - 0.18489307165145874
  - 0.26621213555336
  - 0.08652029186487198
  - 0.10685934126377106
  - 0.04046110436320305
  - 0.2228112816810608
  - 0.36894792318344116
  - 0.48880478739738464
  ensemble_decay: 0.1
policy_input:
- latent_prev
- latent_current
- proprio_embed_prev
- proprio_embed
theta: null
goal:
  epsilon: 1.8882237672805786
  metric: euclidean
  hold_ticks: 3
  calibration:
    epsilon: 1.8882237672805786
    accuracy: 1.0
    recall: 1.0
    specificity: 1.0
    balanced_accuracy: 1.0
    positives: 659
    negatives: 5462
    goal_distance_median: 0.02886660024523735
    non_goal_distance_median: 6.317159652709961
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
    latent_max_abs: 2.0265579223632812e-06
    theta_max_abs: null
    action_norm_max_abs: 2.8014183044433594e-06
    joint_max_abs_rad: 5.39494294571341e-07
    joint_median_abs_rad: 3.3061457571648134e-08
  fp16:
    latent_max_abs: 2.0265579223632812e-06
    theta_max_abs: null
    action_norm_max_abs: 0.0007345676422119141
    joint_max_abs_rad: 9.025110193761066e-05
    joint_median_abs_rad: 9.769188181962818e-06
    limit_joint_max_abs_rad: 0.005
files:
  encoder.onnx: c66b2f665d7feada1ecfa5f53ac7a09900aa4b99109e9df0bbf50b9203395c3f
  policy.onnx: 5bed5c505258439734dcaec7f813a35739d65ce9a2bd9e6375b93ff4c91069cd
  proprio.onnx: 1634ba59bc07c69e901e80a66bc2d02eab6643d1ebdcd93228f7637255ac4e9c
