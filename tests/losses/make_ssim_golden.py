#!/usr/bin/python3
"""Regenerates the SSIM fixtures and golden values in tests/losses/data/ssim/.

Oracle: scikit-image's structural_similarity with the convention wmfc implements
(gaussian_weights=True, sigma=1.5, use_sample_covariance=False, data_range=1.0,
channel_axis=2). Needs Debian's python3-skimage; run with the system interpreter:

    /usr/bin/python3 tests/losses/make_ssim_golden.py /path/to/real-gauges

The photos are the MIT-0 real-gauge set (LICENSE and SOURCE.md are copied beside the fixtures);
they are downscaled to a few dozen pixels so the fixtures stay tiny. Every pair is stored as
8-bit RGB PNG and the golden value is computed from the PNG bytes read back, so the C++ test
and this script see exactly the same pixels.
"""
import json
import pathlib
import shutil
import sys

import numpy as np
import scipy.ndimage as ndi
import skimage
from skimage import io, transform
from skimage.metrics import structural_similarity

HERE = pathlib.Path(__file__).resolve().parent
OUT = HERE / "data" / "ssim"


def load_photo(folder, name, width, height):
    photo = io.imread(folder / name)[..., :3].astype(np.float64) / 255.0
    return transform.resize(photo, (height, width), anti_aliasing=True)


def to_u8(image):
    return np.clip(np.round(image * 255.0), 0, 255).astype(np.uint8)


def ssim(a, b):
    return float(structural_similarity(a, b, gaussian_weights=True, sigma=1.5,
                                       use_sample_covariance=False, data_range=1.0,
                                       channel_axis=2))


def centre(width, height):
    """The middle 50 % of width and height, [top, left, height, width], rounded as wmfc's
    centre_region does: sizes half up, top and left down."""
    cw, ch = int(0.5 * width + 0.5), int(0.5 * height + 0.5)
    return [(height - ch) // 2, (width - cw) // 2, ch, cw]


def main():
    photos = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "/work/shared/data/real-gauges")
    rng = np.random.RandomState(20240605)
    base = load_photo(photos, "IMG_0745.jpg", 64, 48)
    other = load_photo(photos, "IMG_0746.jpg", 64, 48)
    small = load_photo(photos, "IMG_0760.jpg", 37, 29)
    # name → (first image's file stem, first image, second image)
    pairs = {
        "noise": ("base", base, base + rng.normal(0.0, 0.05, base.shape)),
        "blur": ("base", base, ndi.gaussian_filter(base, sigma=(1.2, 1.2, 0))),
        "shift": ("base", base, np.roll(base, shift=(2, 3), axis=(0, 1))),
        "contrast": ("base", base, 0.5 * (base - 0.5) + 0.6),
        "photo": ("base", base, other),
        "odd_size_noise": ("small", small, small + rng.normal(0.0, 0.1, small.shape)),
    }
    OUT.mkdir(parents=True, exist_ok=True)
    for name in ("LICENSE", "SOURCE.md"):
        shutil.copyfile(photos / name, OUT / name)
    golden = []
    for name, (stem, a, b) in pairs.items():
        files = [f"{stem}.png", f"{name}.png"]
        io.imsave(OUT / files[0], to_u8(a), check_contrast=False)
        io.imsave(OUT / files[1], to_u8(b), check_contrast=False)
        a8 = io.imread(OUT / files[0]).astype(np.float64) / 255.0
        b8 = io.imread(OUT / files[1]).astype(np.float64) / 255.0
        height, width = a8.shape[:2]
        top, left, ch, cw = centre(width, height)
        golden.append({
            "name": name, "a": files[0], "b": files[1], "width": width, "height": height,
            "ssim": ssim(a8, b8),
            "centre": [top, left, ch, cw],
            "ssim_centre": ssim(a8[top:top + ch, left:left + cw], b8[top:top + ch, left:left + cw]),
        })
    meta = {
        "oracle": "skimage.metrics.structural_similarity(gaussian_weights=True, sigma=1.5, "
                  "use_sample_covariance=False, data_range=1.0, channel_axis=2)",
        "skimage_version": skimage.__version__,
        "pixels": "8-bit RGB PNG / 255",
        "pairs": golden,
    }
    (OUT / "golden.json").write_text(json.dumps(meta, indent=2) + "\n")
    for g in golden:
        print(f"{g['name']:>16}: ssim {g['ssim']:.6f}  centre {g['ssim_centre']:.6f}")


if __name__ == "__main__":
    main()
