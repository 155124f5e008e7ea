"""``study SCENE.blend --reference cycles``: export + Cycles reference through the bpy subprocess."""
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
    st = importlib.import_module("sampling_lab.tracer.experiments.study")
    ours = tracer.render(st.small_scene(scene, 16), sampler="random", spp=256, seed=3, integrator="nee",
                         max_depth=6).image
    # Same .blend, same size, linear radiance: the image means agree (exporter follows Cycles' units).
    assert np.mean(ours) == pytest.approx(np.mean(ref), rel=0.1)
    with open(out / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 4
