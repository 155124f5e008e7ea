"""The estimators against analytic values: furnaces, sky, a small light, path vs nee."""
import math

import numpy as np
import pytest

import tracer
from tracer_scenes import furnace_scene, rectangle_irradiance, sky_scene, small_light_scene


def mean_and_se(image):
    """Mean over pixels and its standard error (pixels are independent with `random`)."""
    v = image[..., 0].astype(np.float64).ravel()
    return v.mean(), v.std(ddof=1) / math.sqrt(v.size)


@pytest.mark.parametrize("integrator", ["path", "nee"])
def test_closed_furnace_with_russian_roulette(integrator):
    a, le = 0.5, 1.0
    r = tracer.render(furnace_scene(a, le), sampler="random", spp=64, seed=3, integrator=integrator)
    m, se = mean_and_se(r.image)
    assert se > 0
    assert abs(m - le / (1 - a)) < 4 * se, (m, se)
    assert r.nonfinite == 0 and r.truncated_paths == 0


@pytest.mark.parametrize("depth", [0, 1, 3, 7])
def test_closed_furnace_fixed_depth_is_exact_for_path(depth):
    # Cosine sampling of a Lambertian wall has weight = albedo exactly, so every
    # path returns sum_{k<=D} a^k Le: zero variance.
    a, le = 0.75, 2.0
    r = tracer.render(furnace_scene(a, le), sampler="random", spp=4, integrator="path", max_depth=depth,
                      rr_start_depth=0)
    expected = le * (1 - a ** (depth + 1)) / (1 - a)
    np.testing.assert_allclose(r.image, expected, rtol=2e-7)


@pytest.mark.parametrize("depth", [1, 4])
def test_closed_furnace_fixed_depth_nee(depth):
    a, le = 0.75, 2.0
    r = tracer.render(furnace_scene(a, le), sampler="random", spp=16, seed=1, integrator="nee",
                      max_depth=depth, rr_start_depth=0)
    m, se = mean_and_se(r.image)
    expected = le * (1 - a ** (depth + 1)) / (1 - a)
    assert abs(m - expected) < 4 * se + 1e-6, (m, se, expected)


@pytest.mark.parametrize("integrator", ["path", "nee"])
@pytest.mark.parametrize("kind", ["cube", "plane"])
def test_convex_object_under_uniform_sky(integrator, kind):
    a, sky = 0.6, 2.0
    r = tracer.render(sky_scene(a, sky, kind=kind), sampler="random", spp=8, integrator=integrator,
                      max_depth=4, rr_start_depth=0)
    # A convex object sees only sky: one bounce gives a * sky, exactly.
    # Silhouette pixels mix object and sky, so every pixel lies in [a*sky, sky]
    # and the pixels fully on the object are exactly a*sky.
    v = r.image[..., 0]
    assert np.all((v >= a * sky * (1 - 1e-6)) & (v <= sky * (1 + 1e-6)))
    on_object = np.isclose(v, a * sky, rtol=1e-6)
    assert on_object.mean() > 0.2


@pytest.mark.parametrize("integrator", ["path", "nee"])
@pytest.mark.parametrize("two_sided", [False, True])
def test_small_emitter_matches_analytic_irradiance(integrator, two_sided):
    half, h, le, albedo = 0.05, 1.0, 100.0, 0.5
    expected = albedo / math.pi * le * 4 * rectangle_irradiance(half, half, h)
    spp = 4096 if integrator == "path" else 64
    r = tracer.render(small_light_scene(half, h, le, albedo, two_sided, size=8), sampler="random", spp=spp,
                      seed=5, integrator=integrator, max_depth=1, rr_start_depth=0)
    m, se = mean_and_se(r.image)
    # The camera's footprint (0.5 mm) changes the irradiance by < 1e-6 relative.
    assert abs(m - expected) < 4 * se + 1e-5 * expected, (m, se, expected)


def test_path_and_nee_agree_on_cornell_box():
    scene = tracer.cornell_box(16, 16)
    means = {}
    for integrator in ("path", "nee"):
        per_seed = [tracer.render(scene, sampler="random", spp=128, seed=s, integrator=integrator)
                    .image.mean(axis=(0, 1)) for s in range(4)]
        per_seed = np.array(per_seed, dtype=np.float64)
        means[integrator] = (per_seed.mean(0), per_seed.std(0, ddof=1) / 2)
    (mp, sp), (mn, sn) = means["path"], means["nee"]
    assert np.all(np.abs(mp - mn) < 4 * np.sqrt(sp ** 2 + sn ** 2)), (mp, mn, sp, sn)
    # And NEE really is the lower-variance estimator here.
    assert np.all(sn < sp)


@pytest.mark.parametrize("floor_size", [5.0, 50.0])
@pytest.mark.parametrize("integrator", ["nee", "path"])
def test_oblique_light_on_one_large_floor_triangle(floor_size, integrator):
    # Regression: shadow rays from an offset origin must not hit the light itself.
    # A point 1.5 away from below the centre of a square emitter at height 1 sees it
    # at ~56 degrees; the floor is one big triangle.
    from tracer.scene.model import Mesh
    from tracer.scene.scenes import look_at
    half, h, le, albedo, x0 = 0.25, 1.0, 50.0, 0.5, 1.5
    s = small_light_scene(half, h, le, albedo, size=4)
    L = floor_size
    s.meshes[0] = Mesh("floor", np.array([[-L, -L, 0], [L, -L, 0], [0, L, 0]], float), np.array([[0, 1, 2]]),
                       np.array([0]))
    s.camera.to_world = look_at([x0, 0, 0.5], [x0, 0, 0], [0, 1, 0])
    F = lambda a, b: math.copysign(1, a) * math.copysign(1, b) * rectangle_irradiance(abs(a), abs(b), h)
    e = le * (F(half - x0, half) - F(-half - x0, half) - F(half - x0, -half) + F(-half - x0, -half))
    expected = albedo / math.pi * e
    spp = 64 if integrator == "nee" else 8192
    r = tracer.render(s, sampler="random", spp=spp, seed=9, integrator=integrator, max_depth=1, rr_start_depth=0)
    m, se = mean_and_se(r.image)
    assert abs(m - expected) < 4 * se + 1e-4 * expected, (m, se, expected)


# ---------------------------------------------------------------- Russian roulette threshold (issue 12)

@pytest.mark.parametrize("integrator", ["path", "nee"])
@pytest.mark.parametrize("threshold", [0.05, 0.3, 1.0])
def test_closed_furnace_is_unbiased_for_any_roulette_threshold(integrator, threshold):
    a, le = 0.5, 1.0
    r = tracer.render(furnace_scene(a, le), sampler="random", spp=64, seed=7, integrator=integrator,
                      rr_threshold=threshold)
    m, se = mean_and_se(r.image)
    assert abs(m - le / (1 - a)) < 4 * se, (m, se)
    assert r.params["rr_threshold"] == threshold


@pytest.mark.parametrize("a, threshold", [(0.5, 1.0), (0.5, 0.3), (0.8, 0.5), (0.8, 0.05)])
def test_roulette_threshold_path_length_matches_theory(a, threshold):
    # Closed diffuse furnace, path integrator: every bounce multiplies the throughput by a
    # exactly (cosine sampling), so it is a^k until the first bounce K with a^K < threshold,
    # which survives with q = a^K / threshold and leaves throughput = threshold; each later
    # bounce survives with q = a.  Survivals N = (K - 1) + B (1 + G), B ~ Bernoulli(q),
    # G geometric with P(G = g) = a^g (1 - a): E[N] = K - 1 + q / (1 - a),
    # Var[N] = q (1 + a) / (1 - a)^2 - q^2 / (1 - a)^2; rays per path = 1 + N.
    k = 1
    while a ** k >= threshold:
        k += 1
    q = a ** k / threshold
    mean_n = k - 1 + q / (1 - a)
    var_n = q * (1 + a) / (1 - a) ** 2 - q * q / (1 - a) ** 2
    spp, size = 64, 16
    r = tracer.render(furnace_scene(a, 1.0, size=size), sampler="random", spp=spp, seed=11, integrator="path",
                      rr_threshold=threshold)
    n = spp * size * size
    se = math.sqrt(var_n / n)
    assert abs(r.rays / n - (1 + mean_n)) < 5 * se, (r.rays / n, 1 + mean_n, se)


@pytest.mark.parametrize("bad", [0, 0.0, -0.5, 1.5, float("nan"), float("inf"), "0.5", True])
def test_roulette_threshold_outside_0_1_is_one_clear_error(bad):
    with pytest.raises(ValueError, match="rr_threshold"):
        tracer.render(furnace_scene(0.5, 1.0, size=2), spp=1, rr_threshold=bad)
