"""`python -m tracer dimensions`: the random_dims sampler option, Sobol' index
estimators against the Ishigami function's analytic indices, and a scene where
only the first bounce matters."""
import dataclasses
import math

import numpy as np
import pytest

import tracer
from tracer import sampling
from tracer.scene.model import Camera, Component, Material, Scene
from tracer.scene.scenes import look_at, quads_to_mesh
from tracer.sampling.block import sample_block
from tracer.sampling.context import IP_MAX_DIMS
from tracer.sampling.kernel import hashed_uniform, randomization_key, sample_value_keyed
from tracer.experiments.common import sources
from tracer.experiments.analysis.dimensions import dimension_groups, run_dimensions, sobol_indices


@pytest.mark.parametrize("name,rnd", [("sobol", "owen"), ("halton", "owen"), ("random", None), ("pmj02", None)])
def test_random_dims_values_are_hashed_uniform_and_the_rest_unchanged(name, rnd):
    seed, px, py = 7, 3, 5
    plain = sampling.make_context(name, rnd, seed=seed, n=16, width=8, height=8)
    masked = sampling.make_context(name, rnd, seed=seed, n=16, width=8, height=8, random_dims=[1, 3, 4, 9])
    for ctx_masked_dims, ctx in ((set(), plain), ({1, 3, 4, 9}, masked)):
        key = randomization_key(ctx.ip, px, py)
        out = np.empty(8)
        for idx in (0, 5, 11):
            sample_block(ctx.ip, ctx.tu, ctx.tf, px, py, idx, 2, 8, key, out)      # dims 2..9
            for k in range(8):
                d = 2 + k
                single = sample_value_keyed(ctx.ip, ctx.tu, ctx.tf, px, py, idx, d, key)
                assert out[k] == single
                if d in ctx_masked_dims:
                    assert single == hashed_uniform(seed, px, py, idx, d)
                else:
                    pk = randomization_key(plain.ip, px, py)
                    assert single == sample_value_keyed(plain.ip, plain.tu, plain.tf, px, py, idx, d, pk)
                    assert single != hashed_uniform(seed, px, py, idx, d)


def test_random_dims_in_points_matches_the_kernel():
    pts = sampling.points("sobol", 32, 4, seed=2, randomize="owen", random_dims=[2])
    ref = sampling.points("sobol", 32, 4, seed=2, randomize="owen")
    assert np.array_equal(pts[:, [0, 1, 3]], ref[:, [0, 1, 3]])
    assert np.array_equal(pts[:, 2], [hashed_uniform(2, 0, 0, i, 2) for i in range(32)])


def test_bad_random_dims_is_one_clear_error():
    with pytest.raises(ValueError, match="random_dims"):
        sampling.make_context("sobol", random_dims=[-1])
    with pytest.raises(ValueError, match="random_dims"):
        sampling.make_context("sobol", random_dims="abc")


def _plane_under_light(size=12):
    """A diffuse floor under a small square light facing down; nothing else, black
    background: a path scatters once, then hits the light or leaves."""
    floor = quads_to_mesh("floor", [[[-50, -50, 0], [50, -50, 0], [50, 50, 0], [-50, 50, 0]]], 0)
    a, h = 0.15, 1.0
    light = quads_to_mesh("light", [[[-a, -a, h], [-a, a, h], [a, a, h], [a, -a, h]]], 1)
    mats = [Material("floor", [Component("diffuse", (1.0,) * 3)]),    # survival 1: RR never ends a path
            Material("light", [], emission=(20.0,) * 3)]
    t = 0.3
    cam = Camera(to_world=look_at([0, 0, 0.5], [0, 0, 0], [0, 1, 0]), width=size, height=size,
                 film_rect=(-t, t, -t, t))
    return Scene(camera=cam, materials=mats, meshes=[floor, light], source="<plane-under-light>")


def test_masked_render_equals_the_hashed_fallback_render(monkeypatch):
    # Dimensions >= K from random_dims must give the image of a sampler whose
    # dimensions end at K (the renderer's existing hashed_uniform fallback).
    scene = _plane_under_light(8)
    k = 3
    masked = tracer.render(scene, sampler="sobol", spp=8, seed=4, sampler_options={"random_dims": range(k, 64)})
    real = sampling.make_context

    def capped(*args, **kw):
        ctx = real(*args, **kw)
        ip = ctx.ip.copy()
        ip[IP_MAX_DIMS] = k
        return dataclasses.replace(ctx, ip=ip)

    monkeypatch.setattr(sampling, "make_context", capped)
    fallback = tracer.render(scene, sampler="sobol", spp=8, seed=4)
    monkeypatch.undo()
    plain = tracer.render(scene, sampler="sobol", spp=8, seed=4)
    assert fallback.overflow_paths > 0
    assert np.array_equal(masked.image, fallback.image)
    assert not np.array_equal(masked.image, plain.image)


def test_dimension_groups_follow_the_layout():
    scene = _plane_under_light(4)
    layout = tracer.render(scene, spp=1).layout
    groups = dict(dimension_groups(layout, 2, max_dims=40))
    assert groups["pixel"] == [0, 1]
    names = layout.names(2)
    assert [names[d] for d in groups["bounce1.bsdf"]] == ["bounce1.bsdf.u", "bounce1.bsdf.v"]
    assert [names[d] for d in groups["bounce2.rr"]] == ["bounce2.rr"]
    assert groups["bounce3+"][0] == layout.bounce_base(3) and groups["bounce3+"][-1] == 39


def _ishigami(x, a=7.0, b=0.1):
    x = -math.pi + 2 * math.pi * x
    return np.sin(x[..., 0]) + a * np.sin(x[..., 1]) ** 2 + b * x[..., 2] ** 4 * np.sin(x[..., 0])


def test_sobol_index_estimators_recover_the_ishigami_indices():
    # Analytic (a = 7, b = 0.1): S = (0.3139, 0.4424, 0), S_T = (0.5576, 0.4424, 0.2437).
    rng = np.random.default_rng(1)
    r, n = 8, 4096
    A, B = rng.random((r, n, 3)), rng.random((r, n, 3))
    fab = {}
    for i in range(3):
        ab = A.copy()
        ab[..., i] = B[..., i]
        fab[i] = _ishigami(ab)
    out = sobol_indices(_ishigami(A), _ishigami(B), fab)
    first = (0.3139, 0.4424, 0.0)
    total = (0.5576, 0.4424, 0.2437)
    for i in range(3):
        assert out[i]["first_lo"] - 0.02 < first[i] < out[i]["first_hi"] + 0.02
        assert abs(out[i]["first"] - first[i]) < 0.05
        assert out[i]["total_lo"] - 0.01 < total[i] < out[i]["total_hi"] + 0.01
        assert abs(out[i]["total"] - total[i]) < 0.03


def test_only_the_first_bounce_matters_on_a_plane_under_a_light():
    scene = _plane_under_light(12)
    spec = sources.resolve("sobol", "owen")
    res = run_dimensions(scene, spec, 16, 8, bounces=2, index_spp=2)
    rows = {r["group"]: r for r in res["rows"]}
    for name in ("bounce2.bsdf", "bounce2.rr", "bounce3+"):
        assert rows[name]["ratio_lo"] <= 1.0 <= rows[name]["ratio_hi"]
        assert abs(rows[name]["total_index"]) < 1e-9
    # The first bounce's direction carries QMC's gain: randomizing it costs MSE.
    assert rows["bounce1.bsdf"]["ratio_lo"] > 1.0 and rows["bounce1.bsdf"]["mse_ratio"] > 1.3
    assert rows["bounce1.bsdf"]["total_lo"] > 0.5
    # Every group of bounce 1 together with the pixel explains the variance: sum of S_T >= 1 - tolerance.
    st = sum(rows[g]["total_index"] for g in ("pixel", "bounce1.bsdf", "bounce1.rr"))
    assert st > 0.8


def test_cli_dimensions_table_files_and_errors(tmp_path):
    import csv
    import json
    from cli_runner import run_cli
    from tracer.scene.scene_io import save_scene
    path = str(tmp_path / "plane.json")
    save_scene(_plane_under_light(6), path)
    out = tmp_path / "dims"
    rc, so, se = run_cli(["dimensions", path, "--sampler", "sobol:owen", "--spp", "4", "--seeds", "3",
                          "--bounces", "1", "--index-spp", "1", "-q", "-o", str(out)])
    assert rc == 0, se
    assert "bounce 1 BSDF direction" in so
    rows = list(csv.DictReader(open(out / "dimensions.csv")))
    assert [r["group"] for r in rows] == ["pixel", "bounce1.bsdf", "bounce1.rr", "bounce2+"]
    assert json.load(open(out / "dimensions.json"))["seeds"] == 3
    assert (out / "dimensions.png").stat().st_size > 1000
    for argv, text in ((["dimensions", path, "--spp", "4", "--seeds", "2"], "--seeds"),
                       (["dimensions", path, "--sampler", "sobol:none", "--spp", "4", "--seeds", "3"], "randomized"),
                       (["dimensions", str(tmp_path / "missing.json"), "--spp", "4", "--seeds", "3"], "missing"),
                       (["dimensions", path, "--spp", "4", "--seeds", "3", "--bounces", "-1"], "--bounces")):
        rc, so, se = run_cli(argv)
        assert rc == 2 and text in se and "Traceback" not in se
