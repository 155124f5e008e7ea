"""Image files: linear float32 RGB OpenEXR (with the render parameters as header
attributes) and an 8-bit sRGB PNG preview."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

_STANDARD_KEYS = {"channels", "compression", "dataWindow", "displayWindow", "lineOrder", "pixelAspectRatio",
                  "screenWindowCenter", "screenWindowWidth", "type"}


def write_exr(path, image, params=None):
    """Write ``image`` (H, W, 3) as a float32 RGB OpenEXR file (ZIP compressed).

    ``params`` (dict) are stored as header attributes: strings, ints and floats
    as they are, anything else as its ``str``.  Written atomically.
    """
    import OpenEXR
    img = np.ascontiguousarray(np.asarray(image, dtype=np.float32))
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"write_exr: expected an (H, W, 3) image, got shape {img.shape}")
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    for key, value in (params or {}).items():
        if value is None:
            value = "none"
        if isinstance(value, (bool, np.bool_)):
            value = str(bool(value)).lower()
        elif isinstance(value, (np.integer,)):
            value = int(value)
        elif isinstance(value, (np.floating,)):
            value = float(value)
        elif not isinstance(value, (str, int, float)):
            value = str(value)
        if isinstance(value, int) and not -2**31 <= value < 2**31:
            value = str(value)
        header[str(key)] = value
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.exr")
    with OpenEXR.File(header, {"RGB": img}) as f:
        f.write(str(tmp))
    os.replace(tmp, path)
    return path


def read_exr(path):
    """Read an RGB OpenEXR file.  Returns (image (H, W, 3) float32, header attributes dict)."""
    import OpenEXR
    path = str(path)
    if not os.path.exists(path):
        raise OSError(f"{path}: no such file")
    try:
        with OpenEXR.File(path) as f:
            header = dict(f.header())
            channels = f.channels()
            if "RGB" in channels:
                img = np.asarray(channels["RGB"].pixels, dtype=np.float32)
            elif all(k in channels for k in "RGB"):
                img = np.stack([np.asarray(channels[k].pixels, dtype=np.float32) for k in "RGB"], axis=-1)
            elif "RGBA" in channels:
                img = np.asarray(channels["RGBA"].pixels, dtype=np.float32)[..., :3]
            else:
                raise OSError(f"{path}: no R, G, B channels (has {sorted(channels)})")
    except RuntimeError as exc:
        raise OSError(f"{path}: not a readable OpenEXR file ({exc})") from None
    extra = {k: v for k, v in header.items() if k not in _STANDARD_KEYS}
    return np.ascontiguousarray(img), extra


def linear_to_srgb(x):
    """The sRGB transfer function (IEC 61966-2-1) on linear values, clamped to [0, 1]."""
    x = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)


def write_png(path, image, exposure=1.0):
    """Write an 8-bit sRGB PNG preview of a linear image (values clipped to [0, 1])."""
    from matplotlib.image import imsave
    img = np.asarray(image, dtype=np.float64) * exposure
    rgb8 = np.round(linear_to_srgb(np.nan_to_num(img, nan=0.0)) * 255.0).astype(np.uint8)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    imsave(str(path), rgb8)
    return path
