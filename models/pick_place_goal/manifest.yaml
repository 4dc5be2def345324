format: hypergoal-bundle
format_version: 2
variant: goal
conditioning: per_goal
opset: 17
exporter: torchscript
created_utc: '2026-12-25T03:35:22+00:00'
checkpoint:
  file: model.pt
  sha256: 1782571afb2295eae0a3e7cf6c8b589d180da368287ac1765692c1fd2223f0ef
  seed: 0
  progress:
    stage: 3
    epoch: 12
    step: 3780
training:
  tasks:
  - pick_place
  difficulties:
  - d0
  - d1
  - d2
  demos: 600
  frames: 89425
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
  - -0.0005256483564153314
  - 0.11695019900798798
  - 0.0018242310034111142
  - -2.37620210647583
  - -0.0007193920901045203
  - 0.9266136884689331
  - -0.009525042027235031
  - 0.805573582649231
  std:
  - 0.1868257075548172
  - 0.26515012979507446
  - 0.08776519447565079
  - 0.10719587653875351
  - 0.04334408789873123
  - 0.22177408635616302
  - 0.3694685101509094
  - 0.2237030416727066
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
  - -0.0005973764345981181
  - 0.1186259463429451
  - 0.001853153225965798
  - -2.3763372898101807
  - -0.0007214347715489566
  - 0.9271290898323059
  - -0.009453278966248035
  - 0.6015059947967529
  std:
  - 0.18697866797447205
  - 0.2667401432991028
  - 0.08647014200687408
  - 0.10687325149774551
  - 0.0409831777215004
  - 0.2228623926639557
  - 0.36902302503585815
  - 0.4895881116390228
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
  epsilon: 1.2515627145767212
  metric: euclidean
  hold_ticks: 3
  epsilon_source: held-out demos
  calibration:
    epsilon: 1.2515627145767212
    accuracy: 1.0
    recall: 1.0
    specificity: 1.0
    balanced_accuracy: 1.0
    positives: 540
    negatives: 5472
    goal_distance_median: 0.016641682013869286
    non_goal_distance_median: 3.7021713256835938
    demos: 60
    rule: epsilon maximises the worst balanced accuracy of clean, standard, standard_goal (below the clean non-goal median)
    serves:
    - clean
    - standard
    - standard_goal
    epsilon_clean_only: 1.095423936843872
    perturbed:
      standard:
        accuracy: 1.0
        recall: 1.0
        specificity: 1.0
        balanced_accuracy: 1.0
        positives: 540
        negatives: 5472
        goal_distance_median: 0.13057126104831696
        non_goal_distance_median: 3.686765193939209
      standard_goal:
        accuracy: 1.0
        recall: 1.0
        specificity: 1.0
        balanced_accuracy: 1.0
        positives: 540
        negatives: 5472
        goal_distance_median: 0.10460048913955688
        non_goal_distance_median: 3.7186288833618164
      strong:
        accuracy: 0.999001996007984
        recall: 0.9888888888888889
        specificity: 1.0
        balanced_accuracy: 0.9944444444444445
        positives: 540
        negatives: 5472
        goal_distance_median: 0.48516011238098145
        non_goal_distance_median: 3.634671688079834
      strong_goal:
        accuracy: 0.9998336660013307
        recall: 0.9981481481481481
        specificity: 1.0
        balanced_accuracy: 0.999074074074074
        positives: 540
        negatives: 5472
        goal_distance_median: 0.5839901566505432
        non_goal_distance_median: 3.6907765865325928
  latent_distance_max: 18.52638816833496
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
    latent_max_abs: 1.7881393432617188e-06
    theta_max_abs: 3.5762786865234375e-07
    action_norm_max_abs: 2.384185791015625e-06
    joint_max_abs_rad: 3.519277811392385e-07
    joint_median_abs_rad: 2.5480568766056422e-08
  fp16:
    latent_max_abs: 1.7881393432617188e-06
    theta_max_abs: 0.00033777952194213867
    action_norm_max_abs: 0.0012645721435546875
    joint_max_abs_rad: 0.00019016735313925892
    joint_median_abs_rad: 1.324370259681018e-05
    limit_joint_max_abs_rad: 0.005
camera:
  source: 8947 frames of 60 held-out validation demos (pick_place)
  frames: 8947
  height_px: 128
  width_px: 128
  percentiles:
  - 1.0
  - 99.0
  seen:
    channel_mean:
      low:
      - 182.9414990234375
      - 158.86783813476563
      - 126.03177001953125
      high:
      - 194.4900256347656
      - 171.28920166015624
      - 139.50345458984376
    channel_std:
      low:
      - 40.15761724202055
      - 32.93847493506978
      - 30.106683820018166
      high:
      - 47.989006528198786
      - 43.59442084184353
      - 47.671833957251515
    sharpness:
      low: 0.027010687723241653
      high: 0.04177639277155161
    saturated_fraction:
      low: 0.0
      high: 0.08206420898437494
  augmentation:
    brightness: 0.3
    contrast: 0.2
    pixel_noise_std: 8.0
    white_balance: 0.1
    blur_sigma_camera_px: 1.5
  accepted:
    channel_mean:
      low:
      - 112.56955108642578
      - 111.05554046630859
      - 75.49549560546875
      high:
      - 255.0
      - 222.6759621582031
      - 205.10699615478515
    channel_std:
      low:
      - 19.284243693690836
      - 17.08781101417313
      - 14.237860140665207
      high:
      - 75.54854149430773
      - 62.31019815358529
      - 66.39556406194886
    sharpness:
      low: 0.00023823028083029852
      high: 0.10141686976163772
    saturated_fraction:
      low: 0.0
      high: 0.08206420898437494
  frame_change:
    mean_abs_median: 1.82598876953125
    mean_abs_p99: 6.557097167968742
    identical_fraction: 0.0
    identical_run_max_frames: 1
