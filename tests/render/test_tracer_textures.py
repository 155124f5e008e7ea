"""Textured renders against closed forms: a diffuse quad of texture albedo rho(u, v)
filling the frame of a camera parallel to it, under a uniform sky B, shows
rho(u, v) B at every film point, so its image mean is B times the texture's mean
over the unit square (for the repeat extension: the mean of the texels, for
closest, linear and cubic B-spline interpolation alike, as their weights sum to 1
over a period); the checker's pixels are Cycles' formula; a texture of constant
texels renders bit-identically to the constant."""
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tracer_scenes import textured_quad_scene  # noqa: E402

import tracer  # noqa: E402
from tracer.scene.model import Component, Texture  # noqa: E402

SKY = 1.5
NO_RR = 64          # Russian roulette from this bounce on: never here (paths end after one bounce)


def _mean_and_se(result):
    """Image mean (RGB) and its standard error from the per-pixel sample moments."""
    m = result.moments
    n = result.spp
    s, s2 = m["sum"], m["sum_sq"]
    var = np.maximum(s2 - s * s / n, 0.0) / (n - 1)      # per-pixel sample variance
    p = s.shape[0] * s.shape[1]
    return (s / n).mean(axis=(0, 1)), np.sqrt(var.sum(axis=(0, 1)) / n) / p


@pytest.mark.parametrize("interpolation", ["closest", "linear", "cubic"])
def test_image_textured_quad_mean_is_the_texel_mean(interpolation):
    texels = np.random.default_rng(5).uniform(0.05, 0.95, (6, 8, 3)).astype(np.float32)
    scene = textured_quad_scene(Texture("image", texels=texels, interpolation=interpolation, extension="repeat"),
                                sky=SKY, size=20)             # 2.5 x 3.33 pixels per texel: pixels straddle texels
    r = tracer.render(scene, sampler="random", spp=32, seed=3, rr_start_depth=NO_RR, moments=True)
    mean, se = _mean_and_se(r)
    want = SKY * texels.astype(np.float64).reshape(-1, 3).mean(axis=0)
    assert np.all(se > 0) and np.all(se < 0.01 * want)        # noisy, but precise enough to fail
    assert np.all(np.abs(mean - want) < 4 * se), (mean, want, se)


def _cycles_checker(x, y):
    """Cycles' svm_checker at (x, y, 0) in float32 (src/kernel/svm/checker.h)."""
    f = np.float32
    xi, yi = (abs(int(np.floor((f(c) + f(0.000001)) * f(0.999999)))) for c in (x, y))
    return (xi % 2 == yi % 2) == (0 != 0)


def test_checker_quad_pixels_follow_cycles_formula_and_mean():
    c1, c2, scale, size = (0.9, 0.6, 0.3), (0.1, 0.2, 0.4), 4.0, 16
    scene = textured_quad_scene(Texture("checker", color1=c1, color2=c2, scale=scale), sky=SKY, size=size)
    img = tracer.render(scene, sampler="random", spp=8, rr_start_depth=NO_RR).image.astype(np.float64)
    # Each cell is 4 x 4 pixels; pixel (x, y) (row 0 at the top, v = 1) is in one cell.
    for y in range(size):
        for x in range(size):
            u, v = (x + 0.5) / size, 1.0 - (y + 0.5) / size
            want = c1 if _cycles_checker(u * scale, v * scale) else c2
            np.testing.assert_allclose(img[y, x], SKY * np.array(want), rtol=1e-6)
    np.testing.assert_allclose(img.mean(axis=(0, 1)), SKY * (np.array(c1) + np.array(c2)) / 2, rtol=1e-6)


@pytest.mark.parametrize("component,value", [("diffuse", 0.5), ("conductor", 0.25), ("dielectric", 0.75)])
def test_constant_texture_renders_bit_identically_to_the_constant(component, value):
    """A 1 x 1 texture of texels `value` (exact in float32) bound to the colour (and,
    but for the diffuse lobe, the roughness) gives the same lobe table at every hit
    as the constants: the same image, bit for bit (sampler, integrator with NEE)."""
    tex = Texture("image", texels=np.full((1, 1, 3), value, np.float32), interpolation="closest")
    textured = textured_quad_scene(tex, sky=SKY, size=12, component=component,
                                   roughness_texture=None if component == "diffuse" else 0)
    rough = component != "diffuse"
    textured.materials[0].components[0].color = (0.9, 0.1, 0.3)       # overridden by the texture
    if rough:
        textured.materials[0].components[0].roughness = 0.9
    plain = textured_quad_scene(None, sky=SKY, size=12, component=component)
    plain.materials[0].components = [Component(component, (value,) * 3, roughness=value if rough else None)]
    kw = dict(sampler="sobol", spp=4, integrator="nee", seed=1)
    a = tracer.render(textured, **kw).image
    b = tracer.render(plain, **kw).image
    np.testing.assert_array_equal(a, b)
