format: hypergoal-bundle
format_version: 1
variant: gcbc
conditioning: none
opset: 17
exporter: torchscript
created_utc: '2026-12-14T21:12:11+00:00'
checkpoint:
  file: model.pt
  sha256: 5c79f698269d9f04241c989c8fcacadd44a3c9f9e012340a9e004cbb856151eb
  seed: 0
  progress:
    stage: 3
    epoch: 48
    step: 56160
training:
  tasks:
  - stack
  difficulties:
  - d0
  - d1
  - d2
  demos: 2200
  frames: 332487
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
  - -0.00033459364203736186
  - 0.09590781480073929
  - 0.0003495774290058762
  - -2.3614120483398438
  - -6.726971605530707e-06
  - 0.8894546031951904
  - -0.0017624296015128493
  - 0.8052777647972107
  std:
  - 0.14966073632240295
  - 0.2556101679801941
  - 0.07455063611268997
  - 0.11727946996688843
  - 0.03784551844000816
  - 0.20819079875946045
  - 0.3497399091720581
  - 0.22407189011573792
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
  - -0.0003721355169545859
  - 0.09558776021003723
  - 0.000368382636224851
  - -2.3615283966064453
  - -7.278239354491234e-05
  - 0.8894224762916565
  - -0.0017703078920021653
  - 0.6013845205307007
  std:
  - 0.15012705326080322
  - 0.25878793001174927
  - 0.07482142001390457
  - 0.11766141653060913
  - 0.03610967472195625
  - 0.20959332585334778
  - 0.3500172793865204
  - 0.48961329460144043
  ensemble_decay: 0.1
policy_input:
- latent_prev
- latent_current
- proprio_embed_prev
- proprio_embed
theta: null
goal:
  epsilon: 0.3011062741279602
  metric: euclidean
  hold_ticks: 3
  calibration:
    epsilon: 0.3011062741279602
    accuracy: 1.0
    recall: 1.0
    specificity: 1.0
    balanced_accuracy: 1.0
    positives: 655
    negatives: 5604
    goal_distance_median: 0.013834038749337196
    non_goal_distance_median: 7.536683082580566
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
    latent_max_abs: 2.86102294921875e-06
    theta_max_abs: null
    action_norm_max_abs: 2.2232532501220703e-05
    joint_max_abs_rad: 3.000155174959218e-06
    joint_median_abs_rad: 8.345062241232881e-08
  fp16:
    latent_max_abs: 2.86102294921875e-06
    theta_max_abs: null
    action_norm_max_abs: 0.0019538402557373047
    joint_max_abs_rad: 0.0001931881852215156
    joint_median_abs_rad: 1.1836193152703345e-05
    limit_joint_max_abs_rad: 0.005
files:
  encoder.onnx: f28ce07fe8a11c6878a1c0558852215ad15fa34114f12d191a56e1519914c99c
  policy.onnx: 3247620aa3562abeb8a81054e3cfa47192f109a649f493e574fc3310990d0297
  proprio.onnx: eed22e801a9ed82198c5e5fb672cb5a096c8ecbfff4a4d58f205fa2b3717494d
