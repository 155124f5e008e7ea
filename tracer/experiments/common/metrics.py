"""Image error metrics against a reference (all channels, all pixels).

* ``rmse``   = sqrt(mean((I - R)^2))
* ``relmse`` = mean((I - R)^2 / (R^2 + eps)), eps = 1e-2 -- the relative MSE of
  pbrt's ``imgtool`` / Rousselle et al. 2011, with eps keeping black pixels finite
* ``bias``   = mean(I - R) (the mean signed error; 0 in expectation for an
  unbiased estimator and an independent reference)
"""
from __future__ import annotations

import numpy as np

RELMSE_EPS = 1e-2


def image_errors(image, reference):
    """Return dict(mse, rmse, relmse, bias) of ``image`` against ``reference``.

    Raises
    ------
    ValueError
        Shapes differ or either holds NaN/Inf.
    """
    img = np.asarray(image, np.float64)
    ref = np.asarray(reference, np.float64)
    if img.shape != ref.shape:
        raise ValueError(f"image shape {img.shape} differs from the reference's {ref.shape}")
    if not (np.all(np.isfinite(img)) and np.all(np.isfinite(ref))):
        raise ValueError("image or reference holds NaN/Inf values")
    d = img - ref
    mse = float(np.mean(d * d))
    return {"mse": mse, "rmse": float(np.sqrt(mse)), "relmse": float(np.mean(d * d / (ref * ref + RELMSE_EPS))),
            "bias": float(np.mean(d))}
