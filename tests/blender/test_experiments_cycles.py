"""``study SCENE.blend --reference cycles``: export + Cycles reference through the bpy subprocess.

The Cycles reference (one render, 256 spp) and the mean of four of our renders
(256 spp each) must agree within their noise: per channel, the image mean of
the pixel differences d = reference - ours is z-tested against its standard
error std(d) / sqrt(pixels) -- pixel noises are independent in both engines,
so the spread of d over the pixels measures the noise of both renders."""
import csv
import importlib
import io
from contextlib import redirect_stderr, redirect_stdout

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

import scene_builders as sb  # noqa: E402


def test_study_blend_with_cycles_reference(addon, empty_scene, tmp_path):
    white = sb.new_material("white", "diffuse", (0.7, 0.7, 0.7))
    sb.add_box("room", (-1, -1, 0), (1, 1, 2), white, inward=True)
    sb.add_camera(location=(0, -0.95, 1.0), rotation=(np.pi / 2, 0, 0), lens=18)
    lamp = sb.new_material("lamp", "emission", (1, 1, 1), Strength=5.0)
    sb.add_quad("lamp", [(-0.3, -0.3, 1.99), (0.3, -0.3, 1.99), (0.3, 0.3, 1.99), (-0.3, 0.3, 1.99)], lamp)
    sb.set_resolution(64, 64)
    blend = str(tmp_path / "box.blend")
    bpy.ops.wm.save_as_mainfile(filepath=blend)
    cli = importlib.import_module("sampling_lab.tracer.cli")
    out = tmp_path / "study"
    so, se = io.StringIO(), io.StringIO()
    with redirect_stdout(so), redirect_stderr(se):
        rc = cli.main(["study", blend, "--samplers", "random", "--spp", "4,16", "--seeds", "2", "--reference",
                       "cycles", "--reference-spp", "256", "--resolution", "16", "--integrator", "nee",
                       "--max-depth", "6", "-o", str(out), "-q", "--no-plots"])
    assert rc == 0, se.getvalue()
    tracer = importlib.import_module("sampling_lab.tracer")
    ref, header = tracer.read_exr(str(out / "reference.exr"))
    assert ref.shape == (16, 16, 3)
    scene = tracer.load_scene(str(out / "scene" / "scene.json"))
    st = importlib.import_module("sampling_lab.tracer.experiments.studies.study")
    small = st.small_scene(scene, 16)
    ours = np.mean([tracer.render(small, sampler="random", spp=256, seed=s, integrator="nee", max_depth=6).image
                    for s in (3, 4, 5, 6)], axis=0)
    # Same .blend, same size, linear radiance: the image means agree within noise (the exporter follows
    # Cycles' units).  Before: within 10 %.
    d = (np.asarray(ref, np.float64) - ours).reshape(-1, 3)
    se = d.std(axis=0, ddof=1) / np.sqrt(d.shape[0])
    mean = ours.reshape(-1, 3).mean(axis=0)
    print(f"cycles reference - ours: {np.round(100 * d.mean(axis=0) / mean, 2)} % (se {np.round(100 * se / mean, 2)} %)")
    assert np.all(4 * se < 0.03 * mean), f"comparison too noisy to test 3 %: se {se / mean}"
    assert np.all(np.abs(d.mean(axis=0)) <= 4 * se), (d.mean(axis=0) / mean, se / mean)
    with open(out / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 4
