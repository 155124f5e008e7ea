"""Blender images -> linear RGB texel arrays, as Cycles interprets them.

Blender's ``Image.pixels`` holds the values as stored: for a byte image they are
the bytes / 255 in the image's colour space, for a float image they are already
scene-linear (Blender converts float files to the scene's linear space on
load).  :func:`linear_rgb` applies the colour space the way Blender does for
the spaces the tracer models: ``sRGB`` byte images through the sRGB EOTF
(IEC 61966-2-1), ``Non-Color`` (data) and the linear spaces untouched.
"""
from __future__ import annotations

import numpy as np

# Colour spaces whose byte values are used as they are (data, or linear already).
LINEAR_SPACES = ("Non-Color", "Linear Rec.709", "Linear", "Raw", "Linear CIE-XYZ D65")
SRGB_SPACES = ("sRGB",)


def srgb_to_linear(c):
    """The sRGB EOTF (IEC 61966-2-1): c / 12.92 up to 0.04045, else ((c + 0.055) / 1.055)^2.4."""
    c = np.asarray(c, dtype=np.float32)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4).astype(np.float32)


def colour_space(image) -> str:
    """The image's colour space name ('Non-Color' for a data image)."""
    settings = getattr(image, "colorspace_settings", None)
    if settings is None:
        return "sRGB"
    if getattr(settings, "is_data", False):
        return "Non-Color"
    return settings.name


def transparent(image) -> bool:
    """Whether the image has an alpha channel with a value below 1 (alpha the tracer ignores)."""
    if int(image.channels) != 4 or getattr(image, "alpha_mode", "STRAIGHT") in ("NONE", "CHANNEL_PACKED"):
        return False
    w, h = int(image.size[0]), int(image.size[1])
    buf = np.empty(w * h * 4, dtype=np.float32)
    image.pixels.foreach_get(buf)
    return bool(np.any(buf[3::4] < 1.0))


def linear_rgb(image) -> np.ndarray:
    """The pixels of a bpy image as (h, w, 3) float32 linear RGB, row 0 = bottom row
    (Blender's order), the colour space applied as Blender interprets the image:
    sRGB byte images linearised, Non-Color and linear ones untouched, float images
    already linear.  Alpha is dropped; a grey image (one or two channels) is
    repeated into R, G and B.

    Raises
    ------
    ValueError
        The image has no pixels (a missing file), or its colour space is not one
        of sRGB, Non-Color and the linear spaces (LINEAR_SPACES).
    """
    w, h = int(image.size[0]), int(image.size[1])
    channels = int(image.channels)
    if w <= 0 or h <= 0 or channels <= 0:
        raise ValueError(f"image '{image.name}' has no pixels (file {image.filepath!r} missing or unreadable)")
    buf = np.empty(w * h * channels, dtype=np.float32)
    image.pixels.foreach_get(buf)
    px = buf.reshape(h, w, channels)
    rgb = px[:, :, :3] if channels >= 3 else np.repeat(px[:, :, :1], 3, axis=2)
    space = colour_space(image)
    if getattr(image, "is_float", False) or space in LINEAR_SPACES:
        return np.ascontiguousarray(rgb, dtype=np.float32)
    if space in SRGB_SPACES:
        return np.ascontiguousarray(srgb_to_linear(rgb))
    raise ValueError(f"image '{image.name}': colour space {space!r} is not modelled (sRGB, Non-Color and "
                     f"linear spaces are)")
