"""Tracer images in the layout Blender's render passes and GPU textures take."""
from __future__ import annotations

import numpy as np


def rgba_rows(image: np.ndarray) -> np.ndarray:
    """(H, W, 3) top-down linear RGB -> (H*W, 4) bottom-up RGBA float32 (alpha 1)."""
    h, w, _ = image.shape
    out = np.ones((h, w, 4), dtype=np.float32)
    out[..., :3] = image[::-1]
    return out.reshape(h * w, 4)
