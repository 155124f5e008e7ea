"""Pixel forensics: why is this pixel noisy?

:func:`pixel_forensics` renders a scene with the given settings and records one
pixel: the values its paths consumed (labelled by the dimension layout), its
sample indices and randomization, its value, and its estimated error by the
three estimators of :mod:`tracer.experiments.analysis.error_estimates` (iid s^2/n and
the half split from the render itself; the replicate estimate from
``replicates`` renders with seeds seed .. seed + R - 1, whole images, so it
costs R renders).  The Blender panel (``addon/experiments/forensics.py``) and
``python -m tracer view --scene --pixel`` show the same data.
"""
from __future__ import annotations

import numpy as np

from ...base.labels import sampler_label
from .error_estimates import half_split_variance, iid_variance, replicate_variance


def pixel_sample_indices(sampler, randomize, mapping, seed, spp, width, height, pixel, **options):
    """Sampler-wide indices of the pixel's samples 0..spp-1 (``pixel_sample_index``) and its 64-bit key."""
    from ... import sampling
    from ...sampling.kernel import pixel_sample_index, randomization_key
    ctx = sampling.make_context(sampler, randomize, mapping=mapping, seed=seed, n=spp, width=width, height=height,
                                **options)
    x, y = (int(v) for v in pixel)
    idx = [int(pixel_sample_index(ctx.ip, ctx.tu, ctx.tf, x, y, j)) for j in range(int(spp))]
    return idx, int(randomization_key(ctx.ip, x, y))


def pixel_forensics(scene, pixel, *, replicates=3, sampler="sobol", randomize=None, spp=16, seed=0,
                    mapping="per-pixel", **render_kwargs):
    """Everything about one pixel of a render.

    Parameters
    ----------
    scene : Scene
    pixel : (x, y)
        Column and row (row 0 at the top, as in the EXR).
    replicates : int
        Renders for the replicate estimate (>= 2; 0 or 1 skips it).
    sampler, randomize, spp, seed, mapping, **render_kwargs :
        The render settings (:func:`tracer.render`).

    Returns
    -------
    dict
        ``value`` (RGB), ``recorded`` (spp, D) consumed values (NaN = not reached),
        ``dimension_names``, ``indices`` (sample indices), ``key`` (the pixel's
        randomization key), ``seed``, ``spp``, ``sigma`` {iid, half, replicate}:
        estimated standard error of the pixel (mean over channels of the
        variance estimates, square-rooted), ``variance`` (per channel),
        ``replicate_values`` (R, 3).
    """
    from ... import render
    w, h = scene.camera.width, scene.camera.height
    x, y = (int(v) for v in pixel)
    if not (0 <= x < w and 0 <= y < h):
        raise ValueError(f"pixel {x},{y} is outside the {w}x{h} image")
    if replicates < 0:
        raise ValueError(f"replicates must be >= 0, got {replicates}")
    kw = dict(render_kwargs, sampler=sampler, randomize=randomize, spp=int(spp), mapping=mapping)
    res = render(scene, seed=int(seed), record_pixel=(x, y), moments=True, **kw)
    n = res.spp
    mom = res.moments
    mean = mom["sum"][y, x] / n
    var = {"iid": iid_variance(mean, mom["sum_sq"][y, x], n),
           "half": half_split_variance(mean, mom["half"][y, x], n) if mom["half"] is not None
           else np.full(3, np.nan)}
    values = [mean]
    for r in range(1, int(replicates)):
        values.append(np.asarray(render(scene, seed=int(seed) + r, **kw).image[y, x], np.float64))
    values = np.asarray(values)
    var["replicate"] = replicate_variance(values) if len(values) >= 2 else np.full(3, np.nan)
    indices, key = pixel_sample_indices(sampler, res.params["randomize"], mapping, int(seed), n, w, h, (x, y),
                                        **(render_kwargs.get("sampler_options") or {}))
    return {"pixel": (x, y), "value": mean, "spp": n, "seed": int(seed), "sampler": res.params["sampler"],
            "randomize": res.params["randomize"], "options": res.params["sampler_options"],
            "label": res.params["sampler_label"], "recorded": res.recorded,
            "dimension_names": list(res.dimension_names), "indices": indices, "key": key,
            "variance": var, "sigma": {k: float(np.sqrt(np.mean(v))) for k, v in var.items()},
            "replicate_values": values}


def summary_lines(report):
    """Short text lines for a panel or a terminal."""
    x, y = report["pixel"]
    v = report["value"]
    idx = report["indices"]
    shown = ", ".join(str(i) for i in idx[:6]) + (", ..." if len(idx) > 6 else "")
    s = report["sigma"]
    lines = [f"pixel {x},{y}: RGB {v[0]:.4g} {v[1]:.4g} {v[2]:.4g}",
             f"{report.get('label') or sampler_label(report['sampler'], report['randomize'])}  seed {report['seed']}  "
             f"{report['spp']} spp  "
             f"key {report['key']:#018x}",
             f"sample indices {shown}",
             f"dimensions used {len(report['dimension_names'])}",
             f"std. error  iid {s['iid']:.3g}  half {s['half']:.3g}  replicates {s['replicate']:.3g} "
             f"(R={len(report['replicate_values'])})"]
    return lines
