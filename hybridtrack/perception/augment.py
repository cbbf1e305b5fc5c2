"""The paper's eleven augmentation families, through albumentations (training only).

All are photometric, so the lanes stay where the labels put them ("without spatial information
damage", paper section III-B): rain, fog, snow, sun flare (weather); brightness and contrast,
gamma, hue and saturation (light); shadows (occlusion); downscaling and JPEG compression
(resolution); noise; motion blur.
"""

from __future__ import annotations

FAMILIES = ("rain", "fog", "snow", "sun_flare", "brightness_contrast", "gamma", "hue_saturation", "shadow",
            "downscale", "jpeg", "noise_blur")


def make_augment(seed: int, p: float = 0.15):
    """An albumentations pipeline (seeded) applying each family with probability ``p``."""
    import albumentations as A  # noqa: N812 - the usual name
    import cv2

    transforms = [
        A.RandomRain(blur_value=3, brightness_coefficient=0.8, drop_length=8, p=p),
        A.RandomFog(fog_coef_range=(0.1, 0.35), alpha_coef=0.08, p=p),
        A.RandomSnow(snow_point_range=(0.05, 0.15), brightness_coeff=1.5, p=p / 2),
        A.RandomSunFlare(flare_roi=(0.0, 0.0, 1.0, 0.4), src_radius=60, num_flare_circles_range=(2, 5), p=p / 2),
        A.RandomBrightnessContrast(brightness_limit=0.3, contrast_limit=0.3, p=2 * p),
        A.RandomGamma(gamma_limit=(70, 140), p=p),
        A.HueSaturationValue(hue_shift_limit=10, sat_shift_limit=25, val_shift_limit=20, p=p),
        A.RandomShadow(shadow_roi=(0.0, 0.45, 1.0, 1.0), num_shadows_limit=(1, 3), p=p),
        A.Downscale(scale_range=(0.5, 0.8), interpolation_pair={"downscale": cv2.INTER_AREA,
                                                                "upscale": cv2.INTER_LINEAR}, p=p),
        A.ImageCompression(quality_range=(30, 80), p=p),
        A.OneOf([A.GaussNoise(std_range=(0.02, 0.08)), A.MotionBlur(blur_limit=(3, 5))], p=p),
    ]
    assert len(transforms) == len(FAMILIES)
    return A.Compose(transforms, seed=seed)
