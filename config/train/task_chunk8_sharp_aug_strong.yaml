# task_chunk8_sharp_aug.yaml with the camera augmentation widened to cover the `strong` level of
# config/eval/perturbations.yaml (brightness +-30 %, pixel noise sigma 8, pose +-2 cm / +-0.04 rad, contrast
# +-20 %, white balance +-0.1, blur sigma 0-1.5 px at the camera's 128 px, JPEG 30-90). The eval degrades the
# 128 px camera frame; the augmentation works on the 64 px image the encoder sees. Every draw is per frame.
extends: task_chunk8_sharp_aug.yaml
# random shift of up to +-5 px at 64 px: the strong pose jitter moves the scene by a median 1.5 px, 90th
# percentile 3.9 px, at most 5.9 px at 64 px (phase correlation of 40 pick_place d0 scenes rendered clean and
# with the strong pose, sim_arm.SimArm); 5 px covers all but the far tail
augment_pad_px: 5
augment_brightness: 0.3        # image gain 1 +- 0.3: the strong level's brightness
augment_pixel_noise_std: 8     # [0-255 units] the strong level's noise, also standing in for its JPEG (not augmented)
augment_contrast: 0.2          # spread about each frame's mean scaled by 1 +- 0.2: the strong level's contrast
augment_white_balance: 0.1     # red gain 1 + w, blue 1 - w, w in +-0.1: the strong level's white balance
augment_blur_sigma_px: 0.75    # [px at 64 px] sigma drawn from [0, 0.75]: the strong level's 0-1.5 px at 128 px
