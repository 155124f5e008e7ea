"""Projection viewer: numpy rasteriser content, elementary-interval grids, pairs heat map, PNGs, CLI."""
import os

import numpy as np
import pytest
from cli_runner import run_cli

import tracer
from tracer.base.discrepancies import discrepancy
from tracer.experiments.viewer import projection, raster, view
from tracer.experiments.common.specs import SamplerSpec

SOBOL = SamplerSpec("sobol", "none")
SOBOL_OWEN = SamplerSpec("sobol", "owen")
HALTON = SamplerSpec("halton", "none")
RANDOM = SamplerSpec("random", "none")


def _drawn_pixels(canvas, area):
    block = canvas.rgba[area.y0:area.y0 + area.height, area.x0:area.x0 + area.width]
    return np.any(block != np.asarray(raster.WHITE, np.float32), axis=2)


@pytest.mark.parametrize("spec, n", [(SOBOL_OWEN, 1024), (RANDOM, 3000)])
def test_raster_draws_one_pixel_per_distinct_point(spec, n):
    pts = projection.projection_points(spec, (0, 1), n, seed=3)
    canvas, area = projection.draw_projection(pts, size=256, radius=0, marginals=False)
    px, py = area.pixel_index(pts[:, 0], pts[:, 1])
    distinct = len(set(zip(px.tolist(), py.tolist())))
    drawn = _drawn_pixels(canvas, area)
    assert drawn.sum() == distinct
    # every drawn pixel is a point's pixel, at the place floor(x * side), floor((1 - y) * side)
    ys, xs = np.nonzero(drawn)
    assert set(zip((xs + area.x0).tolist(), (ys + area.y0).tolist())) == set(zip(px.tolist(), py.tolist()))


def test_raster_colours_follow_index_order():
    pts = np.array([[0.1, 0.1], [0.9, 0.9]])
    canvas, area = projection.draw_projection(pts, size=128, radius=0, marginals=False)
    cols = raster.index_colors(2)
    px, py = area.pixel_index(pts[:, 0], pts[:, 1])
    assert np.array_equal(canvas.rgba[py[0], px[0]], cols[0])
    assert np.array_equal(canvas.rgba[py[1], px[1]], cols[1])
    assert cols[0][:3].sum() < cols[1][:3].sum()           # early points dark, late points light


def test_value_next_to_one_stays_inside():
    canvas, area = projection.draw_projection(np.array([[1 - 2 ** -53, 1 - 2 ** -53], [0.0, 0.0]]), size=96,
                                              radius=0, marginals=False)
    px, py = area.pixel_index(np.array([1 - 2 ** -53, 0.0]), np.array([1 - 2 ** -53, 0.0]))
    assert px[0] == area.x0 + area.width - 1 and py[0] == area.y0
    assert px[1] == area.x0 and py[1] == area.y0 + area.height - 1


def test_sobol_net_fills_every_elementary_interval():
    # (0, m, 2)-net: the first 2^m points of dims (0, 1) put one point in every 2^-a x 2^-(m-a) box.
    for m in (4, 8, 10):
        pts = projection.projection_points(SOBOL, (0, 1), 2 ** m)
        for a in range(m + 1):
            g = projection.make_grid("sobol", (0, 1), 2 ** m, m, split=a)
            assert (g.cells_x, g.cells_y) == (2 ** a, 2 ** (m - a))
            assert np.all(g.counts(pts) == 1)


def test_halton_grid_uses_the_dimension_bases():
    g = projection.make_grid("halton", (0, 1), 216, "auto")
    assert (g.base_x, g.base_y, g.cells_x, g.cells_y) == (2, 3, 8, 27)
    pts = projection.projection_points(HALTON, (0, 1), 216)
    assert np.all(g.counts(pts) == 1)
    g = projection.make_grid("halton", (3, 5), 7 ** 2 * 13 ** 2, "auto")
    assert (g.base_x, g.base_y) == (7, 13)


def test_grid_tints_failed_cells_only():
    pink = np.asarray((1.0, 0.82, 0.82, 1.0), np.float32)
    for spec, expect_bad in ((SOBOL, False), (RANDOM, True)):
        pts = projection.projection_points(spec, (0, 1), 256, seed=1)
        g = projection.make_grid(spec.sampler, (0, 1), 256, "auto")
        canvas, area = projection.draw_projection(pts, size=256, grid=g, radius=0, marginals=False)
        tinted = np.all(canvas.rgba == pink, axis=2).sum()
        bad_cells = int((g.counts(pts) != 1).sum())
        assert (tinted > 0) == expect_bad == (bad_cells > 0)


def test_png_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (37, 53, 4), dtype=np.uint8)
    p = tmp_path / "x.png"
    raster.write_png(str(p), img)
    assert np.array_equal(raster.read_png(str(p)), img)
    import matplotlib.image as mpimg
    assert np.array_equal((mpimg.imread(str(p)) * 255).round().astype(np.uint8), img)


def test_cli_view_raster_png_matches_rasteriser(tmp_path):
    out = tmp_path / "proj.png"
    rc, stdout, stderr = run_cli(["view", "sobol:owen", "--dims", "2,5", "-n", "512", "--seed", "4", "--grid",
                                  "auto", "--backend", "raster", "--size", "300", "-o", str(out)])
    assert rc == 0, stderr
    got = raster.read_png(str(out))
    pts = tracer.points("sobol", 512, 6, seed=4, randomize="owen")[:, [2, 5]]
    g = projection.make_grid("sobol", (2, 5), 512, "auto")
    canvas, _ = projection.draw_projection(pts, size=300, grid=g)
    assert np.array_equal(got, canvas.to_uint8())


def test_cli_view_start_offset(tmp_path):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    assert run_cli(["view", "halton:none", "--dims", "0,1", "-n", "64", "--start", "64", "--backend", "raster",
                    "-o", str(a)])[0] == 0
    pts = tracer.points("halton", 128, 2, randomize="none")[64:]
    canvas, _ = projection.draw_projection(pts, size=640)
    assert np.array_equal(raster.read_png(str(a)), canvas.to_uint8())
    assert run_cli(["view", "halton:none", "--dims", "0,1", "-n", "64", "--backend", "raster", "-o", str(b)])[0] == 0
    assert not np.array_equal(raster.read_png(str(a)), raster.read_png(str(b)))


def test_cli_view_matplotlib_png(tmp_path):
    import matplotlib.image as mpimg
    out = tmp_path / "proj.png"
    rc, _, stderr = run_cli(["view", "sobol", "--dims", "0,1", "-n", "256", "--grid", "8", "-o", str(out)])
    assert rc == 0, stderr
    img = mpimg.imread(str(out))
    assert img.shape[:2] == (640, 640)
    assert img[..., :3].std() > 0.05        # not blank


def test_pairs_heat_exposes_correlated_halton_dimensions():
    # Unscrambled Halton dims 30, 31 (bases 127, 131) are strongly correlated at n = 500 < 127 * 131;
    # dims 0, 1 (bases 2, 3) are far better than random.
    pts = tracer.points("halton", 500, 32, randomize="none")[:, [0, 1, 30, 31]]
    heat, raw = projection.pair_heat(pts)
    assert heat[0, 1] < -1.0
    assert heat[2, 3] > 1.0
    assert raw[2, 3] == pytest.approx(discrepancy(pts[:, [2, 3]], "L2-star"), rel=1e-9)
    scrambled = tracer.points("halton", 500, 32, randomize="owen", seed=2)[:, [30, 31]]
    assert projection.pair_heat(scrambled)[0][0, 1] < heat[2, 3] - 1.0


@pytest.mark.parametrize("method", ["SD", "L2-unanchored", "L2-periodic", "star"])
def test_pairs_heat_takes_the_new_discrepancies(method):
    # issue 30, item 2: the heat map's --metric is any discrepancy() method; each cell is the pair's
    # value relative to the median pair, and the correlated Halton pair (30, 31) is the worst
    pts = tracer.points("halton", 300, 32, randomize="none")[:, [0, 1, 30, 31]]
    heat, raw = projection.pair_heat(pts, method=method)
    assert raw[2, 3] == discrepancy(pts[:, [2, 3]], method)
    assert np.nanargmax(raw[2]) == 3 and heat[2, 3] > heat[0, 1]


def test_cli_pairs_matrix(tmp_path):
    out = tmp_path / "pairs.png"
    rc, _, stderr = run_cli(["view", "halton:none", "--pairs", "0..3", "-n", "256", "--backend", "raster",
                             "-o", str(out)])
    assert rc == 0, stderr
    img = raster.read_png(str(out))
    cell = int(min(160, max(48, 1024 // 4)))
    assert img.shape[:2] == (4 * (cell + 1) + 1, 4 * (cell + 1) + 1)
    rc, _, stderr = run_cli(["view", "halton:none", "--pairs", "0..3", "-n", "256", "-o", str(out)])
    assert rc == 0, stderr


def test_interactive_sliders_headless():
    from matplotlib.figure import Figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from tracer.experiments.viewer.viewer_mpl import InteractiveState
    fig = Figure()
    FigureCanvasAgg(fig)
    st = InteractiveState(fig, SOBOL_OWEN, dims=(0, 1), n=64, seed=0, start=0, grid="auto", max_dim=8)
    assert st.points.shape == (64, 2)
    st.sliders["log2 n"].set_val(5)
    st.sliders["dim J"].set_val(3)
    st.sliders["seed"].set_val(7)
    want = tracer.points("sobol", 32, 4, seed=7, randomize="owen")[:, [0, 3]]
    assert np.array_equal(st.points, want)
    assert len(st.scatter.get_offsets()) == 32


def test_interactive_without_display(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    rc, _, stderr = run_cli(["view", "sobol", "--dims", "0,1", "-n", "64", "--interactive"])
    assert rc == 2 and "--interactive needs a display" in stderr


def test_pretty_dimension_names():
    assert view.pretty_dimension("bounce2.bsdf.u") == "bounce 2 · BSDF u"
    assert view.pretty_dimension("pixel.x") == "pixel x"
    assert view.pretty_dimension("bounce1.rr") == "bounce 1 · Russian roulette"
    assert view.pretty_dimension("lens.v") == "lens v"


@pytest.fixture(scope="module")
def tiny_scene_file(tmp_path_factory):
    from tracer.experiments.studies.study import small_scene
    folder = tmp_path_factory.mktemp("scene")
    path = str(folder / "box.json")
    tracer.save_scene(small_scene(tracer.cornell_box(), 12), path)
    return path


def test_scene_pixel_values_are_what_the_renderer_consumed(tiny_scene_file):
    spec = SamplerSpec("sobol", "owen")
    data = view.scene_view(spec, tiny_scene_file, (5, 7), "0,1", 32, seed=1)
    scene = tracer.load_scene(tiny_scene_file)
    # the viewer renders with the scene file's settings, as `render` does (integrator nee here)
    assert scene.render["integrator"] == "nee"
    res = tracer.render(scene, sampler="sobol", randomize="owen", spp=32, seed=1, record_pixel=(5, 7),
                        integrator="nee")
    assert np.array_equal(data.points, res.recorded[:, :2])
    assert data.xlabel == view.pretty_dimension(res.dimension_names[0])
    names = res.dimension_names
    k = next(i for i, nm in enumerate(names) if "bounce" in nm)
    data = view.scene_view(spec, tiny_scene_file, (5, 7), f"{names[k]},{names[k + 1]}", 32, seed=1)
    rec = res.recorded[:, [k, k + 1]]
    assert np.array_equal(data.points, rec[np.all(np.isfinite(rec), axis=1)])
    assert "bounce" in data.xlabel and data.dropped == int((~np.all(np.isfinite(rec), axis=1)).sum())


def test_cli_scene_pixel(tiny_scene_file, tmp_path):
    out = tmp_path / "pix.png"
    rc, stdout, stderr = run_cli(["view", "sobol:owen", "--scene", tiny_scene_file, "--pixel", "3,4", "-n", "16",
                                  "--dims", "0,1", "-o", str(out)])
    assert rc == 0, stderr
    assert out.stat().st_size > 1000
    rc, _, stderr = run_cli(["view", "sobol:owen", "--scene", tiny_scene_file, "--pixel", "30,4", "-n", "16",
                             "-o", str(out)])
    assert rc == 2 and "--pixel 30,4 is outside the 12x12 image" in stderr
    rc, _, stderr = run_cli(["view", "sobol:owen", "--scene", tiny_scene_file, "--pixel", "3,4", "-n", "16",
                             "--dims", "0,nosuch.dim", "-o", str(out)])
    assert rc == 2 and "'nosuch.dim' is not an integer; dimension names: pixel.x" in stderr


@pytest.mark.parametrize("argv, message", [
    (["view", "sobol", "-n", "16", "-o", "x.png"], "--dims I,J is required"),
    (["view", "sobol", "--dims", "0", "-n", "16", "-o", "x.png"], "--dims: expected two values I,J, got '0'"),
    (["view", "sobol", "--dims", "0,1", "-o", "x.png"], "-n N is required"),
    (["view", "sobol", "--dims", "0,1", "-n", "16", "-o", "x.jpg"], "name must end in .png"),
    (["view", "sobol", "--dims", "0,1", "-n", "16"], "-o PNG is required"),
    (["view", "sobol", "--pairs", "0..0", "-n", "16", "-o", "x.png"], "--pairs: D must be >= 1"),
    (["view", "sobol", "--pairs", "2..5", "-n", "16", "-o", "x.png"], "starts at dimension 0"),
    (["view", "sobol", "--dims", "0,1", "-n", "16", "--pixel", "1,1", "-o", "x.png"], "--pixel needs --scene"),
    (["view", "sobol", "--dims", "0,1", "-n", "16", "--grid", "many", "-o", "x.png"], "--grid must be 'auto'"),
    (["view", "sobol", "--dims", "0,1", "-n", "0", "-o", "x.png"], "-n must be in [1, 4194304] (a projection of more points shows no more), got 0"),
    (["view", "sobol", "--dims", "0,1", "-n", "16", "--seed", "-1", "-o", "x.png"], "--seed must be >= 0"),
    (["view", "nosuch", "--dims", "0,1", "-n", "16", "-o", "x.png"], "unknown sampler 'nosuch'"),
])
def test_cli_view_errors(tmp_path, argv, message):
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        rc, _, stderr = run_cli(argv)
    finally:
        os.chdir(cwd)
    assert rc == 2
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], stderr
    assert not (tmp_path / "x.png").exists()


@pytest.mark.parametrize("case", ["random", "ties", "halton", "sobol", "single", "corners"])
def test_fast_2d_l2_star_equals_library(case):
    from tracer.experiments.analysis.pair_discrepancy import l2_star_2d
    rng = np.random.default_rng(7)
    pts = {"random": rng.random((777, 2)),
           "ties": np.floor(rng.random((600, 2)) * 6) / 6,            # many equal coordinates
           "halton": tracer.points("halton", 2048, 2, randomize="none"),
           "sobol": tracer.points("sobol", 1024, 2, randomize="owen", seed=3),
           "single": np.array([[0.3, 0.8]]),
           "corners": np.array([[0.0, 0.0], [1.0, 1.0], [0.0, 1.0], [1.0, 0.0]])}[case]
    assert l2_star_2d(pts) == pytest.approx(discrepancy(pts, "L2-star"), rel=1e-8, abs=1e-15)


def test_fast_2d_l2_star_errors():
    from tracer.experiments.analysis.pair_discrepancy import l2_star_2d
    with pytest.raises(ValueError, match=r"shape \(n, 2\)"):
        l2_star_2d(np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"must lie in \[0, 1\]\^2"):
        l2_star_2d(np.array([[0.5, 1.5]]))


def test_pairs_matrix_flags_strongly_correlated_pairs():
    # Pearson r against numpy's corrcoef; the flag threshold is max(0.5, 4/sqrt(n)).
    # A Cranley–Patterson rotation or a digit shift moves Halton's points but keeps
    # the lattice that correlates its high dimensions (issue 9, item 3); digit
    # permutations and Owen scrambling break it; independent points are never flagged.
    n, d = 256, 64
    assert projection.correlation_flag_threshold(n) == 0.5
    assert projection.correlation_flag_threshold(16) == 1.0
    counts = {}
    for rand in ("cranley-patterson", "digit-shift", "permute-digits", "owen"):
        pts = tracer.points("halton", n, d, randomize=rand, seed=0)
        want = np.corrcoef(pts.T)
        flagged = projection.correlated_pairs(pts)
        got = {(i, j) for i, j, _ in flagged}
        assert got == {(i, j) for i in range(d) for j in range(i + 1, d) if abs(want[i, j]) >= 0.5}
        for i, j, r in flagged:
            assert r == pytest.approx(want[i, j], abs=1e-12)
        counts[rand] = len(flagged)
    assert counts["cranley-patterson"] > 10 and counts["digit-shift"] > 10
    assert counts["permute-digits"] == 0 and counts["owen"] == 0
    assert projection.correlated_pairs(tracer.points("random", n, d, seed=3)) == []
    # the raster matrix frames exactly the flagged cells
    pts = tracer.points("halton", n, 60, randomize="cranley-patterson", seed=0)[:, 40:60]
    flagged = projection.correlated_pairs(pts)
    assert flagged
    heat, _ = projection.pair_heat(pts)
    canvas, cell = projection.draw_pairs(pts, heat)
    marked = {(i, j) for i, j, _ in flagged} | {(j, i) for i, j, _ in flagged}
    for r in range(20):
        for c in range(20):
            corner = canvas.rgba[1 + r * (cell + 1) + 1, 1 + c * (cell + 1) + 1]
            assert np.allclose(corner, projection.FLAG_COLOR) == ((r, c) in marked), (r, c)


def test_cli_pairs_matrix_names_correlated_pairs(tmp_path):
    out = tmp_path / "pairs.png"
    rc, stdout, stderr = run_cli(["view", "halton:cranley-patterson", "--pairs", "0..63", "-n", "256",
                                  "--backend", "raster", "-o", str(out)])
    assert rc == 0, stderr
    assert "strongly correlated pair(s), |Pearson r| >= 0.50" in stdout
    rc, stdout, stderr = run_cli(["view", "halton:owen", "--pairs", "0..7", "-n", "256", "--backend", "raster",
                                  "-o", str(out)])
    assert rc == 0 and "correlated" not in stdout
