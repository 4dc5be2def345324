format: hypergoal-bundle
format_version: 2
variant: goal
conditioning: per_goal
opset: 17
exporter: torchscript
created_utc: '2026-12-15T14:46:02+00:00'
checkpoint:
  file: model.pt
  sha256: f62b2d846432689034a3c8dc5bd56ee0515b7c75b4526c2e47cce222af2bed2d
  seed: 0
  progress:
    stage: 3
    epoch: 12
    step: 3756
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
  epsilon: 1.5045843124389648
  metric: euclidean
  hold_ticks: 3
  epsilon_source: held-out demos
  calibration:
    epsilon: 1.5045843124389648
    accuracy: 1.0
    recall: 1.0
    specificity: 1.0
    balanced_accuracy: 1.0
    positives: 659
    negatives: 5462
    goal_distance_median: 0.017116889357566833
    non_goal_distance_median: 5.911555767059326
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
    theta_max_abs: 7.152557373046875e-07
    action_norm_max_abs: 3.635883331298828e-06
    joint_max_abs_rad: 5.277842092255014e-07
    joint_median_abs_rad: 3.184656449661816e-08
  fp16:
    latent_max_abs: 1.9073486328125e-06
    theta_max_abs: 0.0002925395965576172
    action_norm_max_abs: 0.0009658634662628174
    joint_max_abs_rad: 0.00013296947872731835
    joint_median_abs_rad: 1.274340320378542e-05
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
    brightness: 0.2
    contrast: 0.0
    pixel_noise_std: 4.0
  accepted:
    channel_mean:
      low:
      - 146.05773193359377
      - 127.01374267578126
      - 100.77322021484376
      high:
      - 232.3421008300781
      - 203.93393920898436
      - 166.48060913085936
    channel_std:
      low:
      - 32.58292782936908
      - 26.728184997460318
      - 24.229004748884343
      high:
      - 56.615847648377496
      - 52.87830895792674
      - 59.20824292333545
    sharpness:
      low: 0.025831842627195973
      high: 0.04751651706732285
    saturated_fraction:
      low: 0.00018310546875
      high: 0.08880615234375
  frame_change:
    mean_abs_median: 1.6115315755208335
    mean_abs_p99: 4.585287068684901
    identical_fraction: 0.0
    identical_run_max_frames: 1
