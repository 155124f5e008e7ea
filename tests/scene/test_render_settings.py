"""One rule for every command's render settings: flag > the scene file's ``render`` block >
the tracer's default; the outline lattice off in experiments unless asked (issue 26, items 1-2)."""
import json
import os

import numpy as np
import pytest
from cli_runner import run_cli

import tracer
from tracer.scene.render_settings import (DEFAULT, EXPERIMENT, GIVEN, OUTLINE_SAMPLES, RR_THRESHOLD, SCENE,
                                          resolve_settings)

SCENE_FILE = os.path.join(os.path.dirname(__file__), "..", "..", "sample_scenes", "cornell.json")


def test_precedence_flag_then_scene_then_default():
    scene = {"integrator": "nee", "max_depth": 7, "outline_samples": 4, "mapping": "per-pixel"}
    r = resolve_settings({"max_depth": 3, "threads": None}, scene)
    s = r.settings
    assert (s.integrator, s.max_depth, s.outline_samples, s.rr_threshold, s.mis) == ("nee", 3, 4, RR_THRESHOLD,
                                                                                    "power")
    assert r.origins["integrator"] == SCENE and r.origins["max_depth"] == GIVEN
    assert r.origins["rr_threshold"] == DEFAULT and r.origins["threads"] == DEFAULT
    # no scene block: the tracer's defaults, exactly those of render()'s signature
    import inspect
    sig = inspect.signature(tracer.render).parameters
    d = resolve_settings({}, None).settings
    for name in ("integrator", "max_depth", "rr_start_depth", "rr_threshold", "mis", "outline_samples", "mapping",
                 "threads"):
        assert getattr(d, name) == sig[name].default, name


def test_experiments_leave_the_outline_lattice_off_unless_asked():
    scene = {"integrator": "nee", "outline_samples": 8}          # what the Blender exporter stores
    compare = resolve_settings({}, scene, purpose="compare")
    assert compare.settings.outline_samples == 1 and compare.origins["outline_samples"] == EXPERIMENT
    assert compare.settings.integrator == "nee"                 # the scene's estimator is kept
    asked = resolve_settings({"outline_samples": 8}, scene, purpose="compare")
    assert asked.settings.outline_samples == 8 and asked.origins["outline_samples"] == GIVEN
    assert resolve_settings({}, scene).settings.outline_samples == 8              # render: the scene's
    assert resolve_settings({}, {}).settings.outline_samples == OUTLINE_SAMPLES


@pytest.mark.parametrize("given,scene,message", [
    ({"max_depth": -1}, {}, "--max-depth must be in [0, 65536], got -1"),
    ({}, {"max_depth": -1}, "box.json: render.max_depth must be in [0, 65536], got -1"),
    ({}, {"rr_threshold": 2.0}, "box.json: render.rr_threshold must be in (0, 1], got 2.0"),
    ({"rr_threshold": float("nan")}, {}, "--rr-threshold must be in (0, 1], got nan"),
    ({}, {"integrator": "bdpt"}, "box.json: render.integrator: unknown value 'bdpt'; valid: path, nee"),
    ({"mapping": "tiles"}, {}, "--mapping: unknown value 'tiles'; valid: per-pixel, global"),
    ({"threads": 0}, {}, "--threads must be"),
    ({"rr_start_depth": 2 ** 70}, {}, "--rr-start-depth must be in [0, 65536]"),
    ({}, {"rr_start_depth": 0}, "paths would never end"),
    ({"outline_samples": 5000}, {}, "--outline-samples must be in [1, 4096], got 5000"),
])
def test_bad_values_name_the_flag_or_the_scene_field(given, scene, message):
    with pytest.raises(ValueError) as err:
        resolve_settings(given, scene, scene_name="box.json")
    assert message in str(err.value)


def _exr_header(path):
    return tracer.read_exr(path)[1]


def test_every_command_renders_the_scene_files_integrator(tmp_path):
    """The bundled scene stores integrator "nee": render, study, dimensions, view --scene and
    spectrum --scene all render with it (before: study and dimensions silently used path)
    and say so."""
    rc, _, err = run_cli(["render", SCENE_FILE, "-o", str(tmp_path / "r.exr"), "--resolution", "8", "--spp", "1"])
    assert rc == 0, err
    assert "integrator nee (scene file)" in err
    assert _exr_header(str(tmp_path / "r.exr"))["integrator"] == "nee"

    rc, _, err = run_cli(["study", SCENE_FILE, "--samplers", "random", "--spp", "1,2", "--seeds", "1",
                          "--resolution", "8", "--reference-spp", "8", "-o", str(tmp_path / "s"), "-q",
                          "--no-plots"])
    assert rc == 0, err
    assert "integrator nee (scene file)" in err and "outline samples 1 (experiment default)" in err
    run = json.loads((tmp_path / "s" / "summary.json").read_text())["run"]
    assert run["render"]["integrator"] == "nee" and run["render_origins"]["integrator"] == SCENE
    assert run["render"]["outline_samples"] == [1]
    rows = (tmp_path / "s" / "results.csv").read_text().splitlines()
    assert all(",nee," in line for line in rows[1:])

    rc, _, err = run_cli(["dimensions", SCENE_FILE, "--spp", "2", "--seeds", "3", "--resolution", "8",
                          "--no-indices", "--bounces", "1", "-q", "-o", str(tmp_path / "d"), "--no-plots"])
    assert rc == 0, err
    assert "integrator nee (scene file)" in err
    res = json.loads((tmp_path / "d" / "dimensions.json").read_text())
    assert res["render"]["integrator"] == "nee" and res["render"]["outline_samples"] == 1
    # nee's light dimensions exist only with the scene's integrator
    assert any(r["group"] == "bounce1.light" for r in res["rows"])

    rc, out, err = run_cli(["view", "sobol", "--scene", SCENE_FILE, "--pixel", "100,100", "-n", "4",
                            "--dims", "bounce1.light.u,bounce1.light.v", "-o", str(tmp_path / "v.png")])
    assert rc == 0, err
    rc, out, err = run_cli(["spectrum", "sobol", "--scene", SCENE_FILE, "--pixel", "100,100", "-n", "4",
                            "--realizations", "2", "--dims", "bounce1.light.u,bounce1.light.v", "--no-plots",
                            "-o", str(tmp_path / "sp")])
    assert rc == 0, err
    # a flag still wins over the scene file
    rc, out, err = run_cli(["view", "sobol", "--scene", SCENE_FILE, "--pixel", "100,100", "-n", "4",
                            "--integrator", "path", "--dims", "bounce1.light.u,bounce1.light.v",
                            "-o", str(tmp_path / "v2.png")])
    assert rc == 2 and "light.u" in err        # path has no light dimensions


def test_study_rows_equal_renders_with_the_resolved_settings(tmp_path):
    """A study row's error is that of tracer.render with the scene's integrator and the outline
    lattice off; with --outline-samples 1,8 the outline-8 curve's rows are those of render's
    outline_samples=8 (to the last bit)."""
    from tracer.experiments.studies import study as st
    from tracer.experiments.common.metrics import image_errors
    from tracer.experiments.common.specs import parse_sampler_specs
    scene = st.small_scene(tracer.load_scene(SCENE_FILE), 32)
    out = str(tmp_path / "o")
    summary = st.run_study(scene, parse_sampler_specs("sobol:owen"), [2, 4], 1, out, reference="auto",
                           reference_spp=16, outline_samples=[1, 8], plots=False)
    assert list(k for k in summary if k != "run") == ["sobol:owen outline=1", "sobol:owen outline=8"]
    ref = np.asarray(tracer.read_exr(os.path.join(out, "reference.exr"))[0], np.float64)[..., :3]
    import csv
    rows = list(csv.DictReader(open(os.path.join(out, "results.csv"))))
    assert len(rows) == 4
    for row in rows:
        res = tracer.render(scene, sampler="sobol", randomize="owen", spp=int(row["spp"]), seed=0,
                            integrator="nee", outline_samples=int(row["outline_samples"]))
        want = image_errors(np.asarray(res.image, np.float64), ref)
        assert float(row["rmse"]) == want["rmse"], row
    # the two settings give different images where the lamp's outline crosses pixels
    r8 = [float(r["rmse"]) for r in rows if r["outline_samples"] == "8"]
    r1 = [float(r["rmse"]) for r in rows if r["outline_samples"] == "1"]
    assert r8 != r1
