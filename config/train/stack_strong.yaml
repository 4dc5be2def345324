# stack's recipe (stack.yaml: the camera-augmented cube-locating recipe, both cubes' x and y weighted five times)
# with the camera augmentation widened to cover the `strong` level of config/eval/perturbations.yaml, the same
# amounts as task_chunk8_sharp_aug_strong.yaml (whose comments say where each number comes from).
extends: stack.yaml
augment_pad_px: 5              # [px at 64 px] the strong pose jitter moves the scene by up to about 5 px
augment_brightness: 0.3        # image gain 1 +- 0.3
augment_pixel_noise_std: 8     # [0-255 units]; also stands in for the strong level's JPEG (not augmented)
augment_contrast: 0.2          # spread about each frame's mean scaled by 1 +- 0.2
augment_white_balance: 0.1     # red gain 1 + w, blue 1 - w, w in +-0.1
augment_blur_sigma_px: 0.75    # [px at 64 px] sigma drawn from [0, 0.75]: 0-1.5 px at the camera's 128 px
