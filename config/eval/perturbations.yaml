# Camera perturbation levels of hypergoal-eval --perturb camera[:LEVEL]
# (schema: docs/schemas/perturbations.schema.json; documented in docs/results.md, "Camera perturbations").
#
# Per episode (one draw per rollout, seeded by the rollout's seed): the camera pose offset, the image gain
# (brightness), contrast, white balance, blur sigma and JPEG quality. Per frame: the pixel noise and the JPEG
# compression at the episode's quality. Every value is a bound of a uniform draw; 0 (or no jpeg_quality) is off.
#
#   brightness        image gain drawn from [1 - b, 1 + b]
#   contrast          spread about the frame's mean scaled by a factor drawn from [1 - c, 1 + c]
#   white_balance     colour temperature as a warm/cool shift w drawn from [-W, W]: red gain 1 + w, blue gain 1 - w
#                     (0.1 is roughly the red/blue ratio between blackbody white points 5500 K and 7500 K, i.e.
#                     about +-1000 K around 6500 K)
#   blur_sigma_px     Gaussian blur sigma drawn from [low, high] [px]; [0, 0] is off
#   jpeg_quality      JPEG compression of every frame at a quality drawn from [low, high] (1-100); absent is off
#   pixel_noise_std   Gaussian noise on pixel values, drawn anew each frame [0-255 units]
#   pose_jitter_m     camera offset, uniform per axis in +- this [m]
#   pose_jitter_rad   camera rotation, uniform per axis-angle component in +- this [rad]
levels:
  mild:
    brightness: 0.05
    pixel_noise_std: 2.0
    pose_jitter_m: 0.005
    pose_jitter_rad: 0.01
  standard:   # what --perturb camera applies
    brightness: 0.15
    pixel_noise_std: 4.0
    pose_jitter_m: 0.01
    pose_jitter_rad: 0.02
  strong:
    brightness: 0.30
    pixel_noise_std: 8.0
    pose_jitter_m: 0.02
    pose_jitter_rad: 0.04
    contrast: 0.20
    white_balance: 0.10
    blur_sigma_px: [0.0, 1.5]
    jpeg_quality: [30, 90]
