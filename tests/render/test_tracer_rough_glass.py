"""Rough glass in whole renders: next-event estimation through a transmitting
surface (lights on both sides, chosen by power, MIS with the BSDF strategy) and
BSDF sampling alone are two unbiased estimators of the same image, so their
means must agree within their standard errors; roughness 0 is the smooth
dielectric exactly; and the component dimension a rough dielectric needs."""
import math

import numpy as np
import pytest

import tracer
from tracer.scene.model import Camera, Component, Material, Scene
from tracer.scene.scenes import look_at, quads_to_mesh
from tracer_scenes import cube_quads


def rough_glass_scene(roughness=0.4, size=20):
    """A rough glass cube on a diffuse floor under a small one-sided area light (the floor
    under the cube is lit only through the glass), a dim sky."""
    floor = quads_to_mesh("floor", [[[-3, -3, 0], [3, -3, 0], [3, 3, 0], [-3, 3, 0]]], 0)
    cube = quads_to_mesh("cube", cube_quads(0.3, (0.0, 0.0, 0.31)), 1)
    a, h = 0.25, 1.4
    light = quads_to_mesh("light", [[[-a, -a, h], [-a, a, h], [a, a, h], [a, -a, h]]], 2)
    mats = [Material("floor", [Component("diffuse", (0.6, 0.6, 0.6))]),
            Material("glass", [Component("dielectric", (1.0, 0.9, 0.8), roughness=roughness, ior=1.5)]),
            Material("light", [], emission=(15.0, 15.0, 15.0), emission_two_sided=False)]
    cam = Camera(to_world=look_at([1.2, -1.4, 1.3], [0, 0, 0.25], [0, 0, 1]), width=size, height=size,
                 film_rect=(-0.45, 0.45, -0.45, 0.45))
    return Scene(camera=cam, materials=mats, meshes=[floor, cube, light], background=(0.05, 0.05, 0.05),
                 source="<rough-glass>")


def _mean_and_se(scene, integrator, spp, seed):
    r = tracer.render(scene, sampler="random", spp=spp, seed=seed, integrator=integrator, moments=True)
    m = r.moments
    n = r.spp
    mean = m["sum"] / n
    var = np.maximum(m["sum_sq"] / n - mean * mean, 0.0) / (n - 1)      # per pixel, of its mean
    npx = mean.shape[0] * mean.shape[1]
    img = mean.reshape(-1, 3)
    return img.mean(axis=0), np.sqrt(var.reshape(-1, 3).sum(axis=0)) / npx, r


def test_nee_through_rough_glass_agrees_with_bsdf_sampling():
    s = rough_glass_scene()
    mn, se_n, rn = _mean_and_se(s, "nee", 256, 1)
    mp, se_p, _ = _mean_and_se(s, "path", 1024, 2)
    assert rn.nonfinite == 0 and rn.truncated_paths == 0
    se = np.hypot(se_n, se_p)
    assert np.all(se < 0.02 * mn), (mn, se)          # precise enough for the comparison to mean something
    assert np.all(np.abs(mn - mp) < 4 * se), (mn, mp, se)
    # NEE helps: its error at a quarter of the samples is smaller.
    assert np.all(se_n < se_p), (se_n, se_p)


def test_roughness_zero_is_the_smooth_dielectric():
    smooth = rough_glass_scene(size=12)
    smooth.materials[1] = Material("glass", [Component("dielectric", (1.0, 0.9, 0.8), ior=1.5)])
    zero = rough_glass_scene(roughness=0.0, size=12)
    a = tracer.render(smooth, sampler="sobol", spp=16, seed=3, integrator="nee")
    b = tracer.render(zero, sampler="sobol", spp=16, seed=3, integrator="nee")
    assert np.array_equal(a.image, b.image)
    assert "bounce1.component" not in a.dimension_names      # a smooth dielectric needs no component number


@pytest.mark.parametrize("integrator", ["path", "nee"])
def test_rough_dielectric_takes_the_component_dimension(integrator):
    r = tracer.render(rough_glass_scene(size=8), sampler="sobol", spp=4, integrator=integrator)
    assert "bounce1.component" in r.layout.names(1)
    assert np.all(np.isfinite(r.image)) and r.image.max() > 0
