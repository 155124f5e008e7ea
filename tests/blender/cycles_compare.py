"""Render one bpy scene with Cycles and with Sampling Lab and compare them within noise.

Noise comes from the renders themselves: each renderer renders K seeds; the
per-pixel variance of the K-seed average is the sample variance over seeds
divided by K, and the comparison uses the seed averages.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import bpy
import numpy as np


def configure_cycles(scene, spp, seed, bounces):
    """Cycles as the reference: CPU, box filter 1 px, no clamping, no denoising, Standard view, fixed bounces."""
    scene.render.engine = "CYCLES"
    c = scene.cycles
    c.device = "CPU"
    c.samples = spp
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.seed = seed
    c.use_animated_seed = False
    c.max_bounces = c.diffuse_bounces = c.glossy_bounces = c.transmission_bounces = bounces
    c.transparent_max_bounces = bounces
    c.volume_bounces = 0
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    c.light_sampling_threshold = 0.0
    c.pixel_filter_type = "BOX"
    c.filter_width = 1.0
    c.blur_glossy = 0.0
    c.caustics_reflective = True
    c.caustics_refractive = True
    scene.render.film_transparent = False
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    scene.render.threads_mode = "FIXED"
    scene.render.threads = max(1, min(2, os.cpu_count() or 1))


def _read(path):
    from sampling_lab.tracer import read_exr
    image, _ = read_exr(path)
    return np.asarray(image[..., :3], dtype=np.float64)


def render_cycles(scene, path, spp, seed, bounces):
    configure_cycles(scene, spp, seed, bounces)
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.filepath = str(path)
    bpy.ops.render.render(write_still=True)
    return _read(path)


def render_lab(scene, path, spp, seed, bounces, sampler="random", randomize="none"):
    """Sampling Lab through its engine; Cycles' ``bounces`` = our max_depth - 1 (scattering events)."""
    scene.render.engine = "SAMPLING_LAB"
    s = scene.sampling_lab
    s.sampler, s.randomize, s.spp, s.seed = sampler, randomize, spp, seed
    s.integrator = "nee"
    s.max_depth = bounces + 1
    s.rr_start_depth = 1
    s.exr_path = str(path)
    bpy.ops.render.render(write_still=False)
    return _read(path)


@dataclass
class Comparison:
    mean_lab: np.ndarray          # (3,) mean radiance of the image
    mean_cycles: np.ndarray
    se_mean: np.ndarray           # (3,) standard error of mean_lab - mean_cycles
    rel_diff: np.ndarray          # (3,) (lab - cycles) / cycles
    chi2_per_dof: float           # block z-scores, squared and averaged
    dof: int
    max_abs_z: float
    exact_blocks_ok: bool         # noiseless blocks (constant sky) agree exactly

    def summary(self, name):
        ch = "RGB"
        parts = [f"{ch[i]} {100 * self.rel_diff[i]:+.2f}% (se {100 * self.se_mean[i] / self.mean_cycles[i]:.2f}%)"
                 for i in range(3)]
        return (f"{name}: mean lab {np.round(self.mean_lab, 4).tolist()} cycles "
                f"{np.round(self.mean_cycles, 4).tolist()}; " + ", ".join(parts)
                + f"; block chi2/dof {self.chi2_per_dof:.2f} (dof {self.dof}), max |z| {self.max_abs_z:.2f}")


def compare(lab: list, cyc: list, block=8) -> Comparison:
    """Compare K >= 2 seeds of each renderer: image means and block means within their noise."""
    la, cy = np.stack(lab), np.stack(cyc)
    a, b = la.mean(axis=0), cy.mean(axis=0)
    var_a = la.var(axis=0, ddof=1) / len(lab)      # per-pixel variance of the K-seed average
    var_b = cy.var(axis=0, ddof=1) / len(cyc)
    n = a.shape[0] * a.shape[1]
    mean_a, mean_b = a.reshape(-1, 3).mean(0), b.reshape(-1, 3).mean(0)
    se = np.sqrt((var_a.reshape(-1, 3).sum(0) + var_b.reshape(-1, 3).sum(0))) / n
    h, w = a.shape[0] // block * block, a.shape[1] // block * block

    def blocks(x):
        return x[:h, :w].reshape(h // block, block, w // block, block, 3).sum(axis=(1, 3))
    nb = block * block
    d = (blocks(a) - blocks(b)) / nb
    v = (blocks(var_a) + blocks(var_b)) / nb ** 2
    noisy = v > 1e-12 * np.maximum(blocks(a) / nb, 1e-12) ** 2
    z = d[noisy] / np.sqrt(v[noisy])
    exact_ok = bool(np.all(np.abs(d[~noisy]) <= 1e-5 * np.maximum(np.abs(blocks(b)[~noisy] / nb), 1e-6)))
    return Comparison(mean_lab=mean_a, mean_cycles=mean_b, se_mean=se, rel_diff=(mean_a - mean_b) / mean_b,
                      chi2_per_dof=float(np.mean(z ** 2)) if z.size else 0.0, dof=int(z.size),
                      max_abs_z=float(np.max(np.abs(z))) if z.size else 0.0, exact_blocks_ok=exact_ok)
