"""Figures a paper can use: every text box of every figure the commands write lies inside
the canvas and overlaps no other, no legend covers data, sample-count axes are base 2,
y-ranges fit the data, ratio panels and interval bars show the summary's numbers.

Text boxes are measured by matplotlib's renderer (``get_window_extent`` after a draw,
:mod:`figure_checks`); the figures are those the commands' builders return, with
realistic synthetic inputs (:mod:`figure_data`: five samplers with long labels, eight
spp values 1..128, intervals) and, where cheap, those the real commands write (caught
before they are saved by wrapping ``Figure.savefig``).
"""
import math

import numpy as np
import pytest

import figure_checks as fc
import figure_data as fd
from tracer.experiments.analysis import analysis_plots as ap
from tracer.experiments.common import figure_layout as fl
from tracer.experiments.viewer import plots


def _assert_clean(fig, name=""):
    problems = fc.layout_problems(fig)
    assert not problems, f"{name}: " + "\n".join(problems)


def _tick_labels(axis):
    """(position, text) of the tick labels ``axis`` draws."""
    out = []
    for tick in axis._update_ticks():
        if tick.label1.get_visible() and tick.label1.get_text().strip():
            out.append((tick.get_loc(), tick.label1.get_text()))
    return out


# ----------------------------------------------------------- the checker itself
def test_checker_reports_overlaps_clipping_and_a_legend_over_data():
    # Figures laid out the old way (fixed margins, legend placed on the curves, matplotlib's
    # minor log labels over less than a decade): every fault must be reported.
    from matplotlib.figure import Figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    fig = Figure(figsize=(6.4, 4.6), dpi=100)
    FigureCanvasAgg(fig)
    fig.subplots_adjust(left=0.02, right=0.97, bottom=0.11, top=0.92)
    ax = fig.add_subplot(1, 1, 1)
    x = np.geomspace(0.012, 0.35, 9)
    ax.plot(x, 0.5 + 0 * x, marker="o", label="a flat curve under the legend")
    ax.set_xscale("log")
    ax.legend(loc="center")
    ax.set_ylabel("RMSE")
    problems = fc.layout_problems(fig)
    assert any("covers" in p for p in problems)
    assert any("overlaps tick" in p and "times10" in p for p in problems)          # "3x10^-2" "4x10^-2"
    assert any("'RMSE' leaves" in p for p in problems)                             # clipped axis label
    fig2 = Figure(figsize=(3, 2), dpi=100)
    FigureCanvasAgg(fig2)
    ax2 = fig2.add_subplot(1, 1, 1)
    ax2.set_title("a title far wider than the three-inch canvas it is drawn on, clipped at both ends")
    assert any("leaves" in p for p in fc.layout_problems(fig2))


# ------------------------------------------------------------- study figures
@pytest.fixture(scope="module")
def study_summary():
    return fd.study_summary()


@pytest.fixture(scope="module")
def study_figs(study_summary):
    return plots.study_figures(study_summary)


def test_study_figures_have_clean_text_layout(study_figs):
    assert set(study_figs) == {"error_vs_spp.png", "error_vs_seconds.png", "efficiency.png"}
    for name, fig in study_figs.items():
        _assert_clean(fig, name)


def test_spp_axes_are_base_2_with_integer_labels(study_figs):
    for name in ("error_vs_spp.png", "efficiency.png"):
        fig = study_figs[name]
        bottom = fig.axes[1]                  # the ratio panel carries the shared x labels
        labels = _tick_labels(bottom.xaxis)
        assert [t for _, t in labels] == ["1", "2", "4", "8", "16", "32", "64", "128"]
        for (x, _), t in zip(labels, [t for _, t in labels]):
            assert x == pytest.approx(int(t))
        assert bottom.xaxis.get_scale() == "log" and bottom.xaxis.get_transform().base == 2
        assert not _tick_labels(fig.axes[0].xaxis)            # the upper panel shares them


def test_base2_labels_are_thinned_when_many():
    fig = fl.figure(6, 4)
    ax = fig.add_subplot(1, 1, 1)
    fl.base2_axis(ax, "x", [2.0 ** k for k in range(0, 21)])
    ax.plot([1, 2 ** 20], [1, 2])
    fig.canvas.draw()
    texts = [t for _, t in _tick_labels(ax.xaxis)]
    # 21 powers: every second would still be 11 labels (> 9), so every fourth
    assert texts == ["1", "16", "256", "4096", "65536", "$2^{20}$"]
    _assert_clean(fig)


def _data_range(summary, key, ci):
    vals = []
    for label, e in summary.items():
        if label == "run":
            continue
        for p in e["per_spp"]:
            vals += [p[key], *p[ci]]
    return min(vals), max(vals)


def test_y_range_fits_the_data_and_its_bands_not_the_guides(study_summary, study_figs):
    lo, hi = _data_range(study_summary, "rmse", "rmse_ci")
    for name in ("error_vs_spp.png", "error_vs_seconds.png"):
        y0, y1 = study_figs[name].axes[0].get_ylim()
        assert y0 <= lo and y1 >= hi
        assert lo / y0 < 1.5 and y1 / hi < 1.5, (name, y0, y1, lo, hi)
    lo, hi = _data_range(study_summary, "efficiency", "efficiency_ci")
    y0, y1 = study_figs["efficiency.png"].axes[0].get_ylim()
    assert y0 <= lo and y1 >= hi and lo / y0 < 1.5 and y1 / hi < 1.5
    # the slope guides are drawn only inside the fitted range
    ax = study_figs["error_vs_spp.png"].axes[0]
    guides = [ln for ln in ax.get_lines() if ln.get_gid() == fl.GUIDE]
    assert len(guides) == 3
    for ln in guides:
        y = np.asarray(ln.get_ydata(), float)
        assert np.all(y >= ax.get_ylim()[0] * (1 - 1e-9)) and np.all(y <= ax.get_ylim()[1] * (1 + 1e-9))
        x = np.asarray(ln.get_xdata(), float)
        slope = math.log(y[1] / y[0]) / math.log(x[1] / x[0])
        assert min(abs(slope - s) for s in (-0.5, -1.0, -1.5)) < 1e-9


def test_ratio_panels_show_the_summarys_ratios_and_intervals(study_summary, study_figs):
    for name, key in (("error_vs_spp.png", "mse_ratio"), ("efficiency.png", "efficiency_ratio")):
        fig = study_figs[name]
        assert len(fig.axes) == 2
        rax = fig.axes[1]
        assert rax.get_yscale() == "log"
        assert any(ln.get_gid() == fl.GUIDE and list(ln.get_ydata()) == [1.0, 1.0] for ln in rax.get_lines())
        points = [ln for ln in rax.get_lines() if ln.get_gid() != fl.GUIDE and ln.get_marker() == "o"]
        others = [k for k in study_summary["run"]["samplers"] if k != study_summary["run"]["baseline"]]
        assert len(points) == len(others)
        bars = [c for c in rax.collections if type(c).__name__ == "LineCollection"]
        for label, line, bar in zip(others, points, bars):
            per = study_summary[label]["per_spp"]
            assert np.allclose(line.get_ydata(), [p[key] for p in per])
            # the x positions are the spp values, each sampler shifted by under a tenth of an octave
            assert np.all(np.abs(np.log2(np.asarray(line.get_xdata()) / [p["spp"] for p in per])) < 0.1)
            ends = np.array([[s[0][1], s[1][1]] for s in bar.get_segments()])
            assert np.allclose(np.sort(ends, axis=1), [sorted(p[key + "_ci"]) for p in per])
        lim = rax.get_ylim()
        vals = [v for k in others for p in study_summary[k]["per_spp"] for v in (p[key], *p[key + "_ci"])] + [1.0]
        assert lim[0] <= min(vals) and lim[1] >= max(vals) and min(vals) / lim[0] < 1.5 and lim[1] / max(vals) < 1.5


def test_titles_name_scene_resolution_integrator_and_outline(study_figs):
    for name, fig in study_figs.items():
        title = fig._suptitle.get_text().replace("\n", " ")
        for word in ("cornell", "64×48 px", "path", "outline off / 8", "8 seeds"):
            assert word in title, (name, title)


def test_legend_lists_samplers_in_the_users_order_with_slopes(study_summary, study_figs):
    fig = study_figs["error_vs_spp.png"]
    texts = [t.get_text() for t in fc.legends(fig)[0].get_texts()]
    order = study_summary["run"]["samplers"]
    assert [t.split("  ")[0] for t in texts[:len(order)]] == order
    e = study_summary[order[2]]
    assert f"{e['slope']:+.2f} [{e['slope_ci'][0]:+.2f}, {e['slope_ci'][1]:+.2f}]" in texts[2]


def test_summaries_without_the_new_fields_omit_the_ratio_panel():
    old = fd.study_summary(ratios=False, new_run=False)
    figs = plots.study_figures(old)
    for name, fig in figs.items():
        assert len(fig.axes) == 1, name
        _assert_clean(fig, name)
    assert "path" in figs["error_vs_spp.png"]._suptitle.get_text()


def test_peer_renderer_curve_is_black_dashed_and_named():
    s = fd.study_summary(peers=True)
    figs = plots.study_figures(s)
    for name in ("error_vs_spp.png", "error_vs_seconds.png"):
        fig = figs[name]
        _assert_clean(fig, name)
        peer = [ln for ln in fig.axes[0].get_lines() if ln.get_label().startswith("Cycles (tabulated-sobol), same run")]
        assert len(peer) == 1 and peer[0].get_linestyle() == "--" and peer[0].get_color() == "k"
        assert np.allclose(peer[0].get_ydata(), [p["rmse"] for p in s["peers"]["cycles:tabulated-sobol"]["per_spp"]])


def test_few_spp_values_show_the_fit_warning():
    s = fd.study_summary(spp=[1, 2, 4])
    figs = plots.study_figures(s)
    texts = [t.get_text() for t in fc.legends(figs["error_vs_spp.png"])[0].get_texts()]
    assert sum("fit on 3 spp values (< 5)" in t for t in texts) == len(fd.LABELS)
    for name, fig in figs.items():
        _assert_clean(fig, name)
    assert [t for _, t in _tick_labels(figs["error_vs_spp.png"].axes[1].xaxis)] == ["1", "2", "4"]


def test_narrow_ranges_get_short_log_labels():
    # Less than a decade of seconds (the "3x10^1 4x10^1" case): 1-2-5 or 1..9 labels that fit.
    for lo, hi in ((0.011, 0.0142), (30.0, 45.0), (0.03, 0.4), (2e-6, 9e-6), (1e-9, 1e3)):
        fig = fl.figure(6.4, 4.0)
        ax = fig.add_subplot(1, 1, 1)
        ax.plot([lo, hi], [lo, hi])
        fl.log_axis(ax, "x", lo, hi)
        fl.log_axis(ax, "y", lo, hi)
        _assert_clean(fig, f"{lo}..{hi}")
        labels = _tick_labels(ax.xaxis)
        assert 2 <= len(labels) <= fl.MAX_LOG_LABELS + 1
        for (x, text) in labels:
            assert lo <= x <= hi


def test_log_limits_fit_values_and_let_bands_reach_only_so_far():
    # values 1..2 with intervals down to 1e-6 and up to 3: the range is [1/3, 3] (BAND_REACH = 3)
    # widened by 5 % of its log span (at least 4 %) on each side
    lo, hi = fl.log_limits([1.0, 2.0], bands=[1e-6, 0.8, 3.0])
    pad = 0.05 * math.log10(9)
    assert math.log10(lo) == pytest.approx(-math.log10(3) - pad) and math.log10(hi) == pytest.approx(math.log10(3) + pad)
    lo, hi = fl.log_limits([1.0, 2.0], bands=[0.9, 2.1])
    pad = max(0.05 * math.log10(2.1 / 0.9), math.log10(1.04))
    assert lo == pytest.approx(0.9 / 10 ** pad) and hi == pytest.approx(2.1 * 10 ** pad)
    assert fl.log_limits([0.0, -1.0, float("nan")]) is None


def test_guide_segment_is_cut_to_the_range():
    # y = 1 (x / 1)^-1 over x in [1, 100], y range [0.1, 1] -> x in [1, 10]
    xs, ys = fl.guide_segment(1.0, 1.0, -1.0, (1.0, 100.0), (0.1, 1.0))
    assert xs == pytest.approx([1.0, 10.0]) and ys == pytest.approx([1.0, 0.1])
    assert fl.guide_segment(1.0, 10.0, -0.5, (1.0, 4.0), (0.1, 1.0)) is None      # above the range throughout


def test_crop_grid_has_clean_layout():
    rng = np.random.default_rng(0)
    crops = [(label, rng.random((8, 8, 3))) for label in fd.LABELS] + [("reference", rng.random((8, 8, 3)))]
    _assert_clean(plots.crop_grid_figure(crops, title="crop 4,4 8x8 at 64 spp (seed 0)"))


# ---------------------------------------------------------- integrate figures
def test_integrate_figures_have_clean_layout_base2_n_and_titles():
    s = fd.integrate_summary()
    figs = plots.integrate_figures(s, kh_rows=fd.koksma_rows())
    assert set(figs) == {"error_vs_n.png", "error_vs_seconds.png", "efficiency.png", "koksma_hlawka.png"}
    for name, fig in figs.items():
        _assert_clean(fig, name)
        title = fig._suptitle.get_text().replace("\n", " ")
        assert "genz-oscillatory" in title
        if name != "koksma_hlawka.png":
            assert "s = 4" in title and "R = 32" in title
    texts = [t for _, t in _tick_labels(figs["error_vs_n.png"].axes[1].xaxis)]
    assert texts == ["16", "32", "64", "128", "256", "512", "1024", "2048"]


# ----------------------------------------------------------- analysis figures
def test_dimensions_figure_intervals_and_flagged_total_index():
    rows = fd.dimension_rows()
    fig = ap.dimensions_figure(rows, title="dimension groups — sobol:owen, 64 spp, 8 seeds, 64×48 px, path")
    _assert_clean(fig, "dimensions")
    ratio_ax, index_ax = fig.axes[:2]
    labels = [t for _, t in _tick_labels(ratio_ax.yaxis)]
    assert labels == [r["label"] for r in rows]
    # error bars: [lo, hi] of the ratio, of S and of S_T, as in the rows
    segs = [np.array([[s[0][0], s[1][0]] for s in c.get_segments()]) for c in ratio_ax.collections
            if type(c).__name__ == "LineCollection"]
    assert np.allclose(segs[0], [[r["ratio_lo"], r["ratio_hi"]] for r in rows])
    segs = [np.array([[s[0][0], s[1][0]] for s in c.get_segments()]) for c in index_ax.collections
            if type(c).__name__ == "LineCollection"]
    assert np.allclose(segs[0], [[r["first_lo"], r["first_hi"]] for r in rows])
    assert np.allclose(segs[1], [[r["total_lo"], r["total_hi"]] for r in rows])
    # S_T > 1 (row 3 only): one marker on its bar, named in the legend
    over = [k for k, r in enumerate(rows) if r["total_index"] > 1]
    assert over == [3]
    marks = [ln for ln in index_ax.get_lines() if ln.get_marker() == "<"]
    assert len(marks) == 1 and np.allclose(np.asarray(marks[0].get_ydata()) - 0.2, over)
    assert marks[0].get_xdata()[0] > rows[3]["total_hi"]
    texts = [t.get_text() for leg in fc.legends(fig) for t in leg.get_texts()]
    assert any("S_T > 1" in t and "estimator noise" in t for t in texts)
    assert index_ax.get_xlim()[1] > marks[0].get_xdata()[0]


def test_dimensions_figure_without_indices():
    rows = [{k: v for k, v in r.items() if "index" not in k and k[:5] not in ("first", "total")}
            for r in fd.dimension_rows()]
    fig = ap.dimensions_figure(rows, title="sobol:owen, 16 spp, 4 seeds")
    assert len(fig.axes) == 1
    _assert_clean(fig)


def _error_spectra_entries():
    rng = np.random.default_rng(5)
    f = np.arange(1, 33) / 64
    out = []
    for label in fd.LABELS:
        p = 0.3 + 2 * f * rng.random()
        p = p / p.mean()
        out.append((f"{label} (corr +0.01, -0.02)", f, p, (p * 0.7 - 1.0 * (f < 0.05), p * 1.3)))
    return out


def test_error_spectra_band_and_layout():
    entries = _error_spectra_entries()
    fig = ap.error_spectra_figure(entries, title="error-image spectra at 64 spp (mean over 8 seeds)",
                                  band_label="band: 95 % CI of the mean over seeds")
    _assert_clean(fig, "error spectra")
    ax = fig.axes[0]
    bands = [c for c in ax.collections if type(c).__name__ in ("PolyCollection", "FillBetweenPolyCollection")]
    assert len(bands) == len(entries)
    lo_lim, hi_lim = ax.get_ylim()
    for (_, f, p, (lo, hi)), band in zip(entries, bands):
        v = band.get_paths()[0].vertices
        assert v[:, 1].max() == pytest.approx(hi.max())
        # a lower bound <= 0 (the interval reaches 0) is drawn at the axis' bottom
        assert (lo <= 0).any()
        assert v[:, 1].min() == pytest.approx(lo_lim)
        for x, low, high in zip(f, np.clip(lo, lo_lim, hi_lim), hi):
            at = v[np.isclose(v[:, 0], x), 1]
            assert np.isclose(at, low).any() and np.isclose(at, high).any()
    assert any("95 % CI" in t.get_text() for t in fc.legends(fig)[0].get_texts())


def test_radial_error_band_is_the_t_interval_of_the_per_seed_spectra():
    from scipy import stats
    from tracer.experiments.analysis.error_estimates import error_spectrum, radial_error_band, radial_error_spectrum
    rng = np.random.default_rng(6)
    e = rng.normal(size=(5, 16, 24)) * np.linspace(0.5, 1.5, 24)
    f, mean, (lo, hi) = radial_error_band(e, level=0.9)
    f_ref, p_ref = radial_error_spectrum(error_spectrum(e))           # the curve estimates.json reports
    assert np.allclose(f, f_ref) and np.allclose(mean, p_ref, rtol=1e-12)
    per = []
    for img in e:                                                      # per seed, by numpy's FFT directly
        p = np.abs(np.fft.fft2(img)) ** 2 / img.size
        per.append(radial_error_spectrum(p)[1])
    per = np.array(per)
    ref_lo, ref_hi = stats.t.interval(0.9, 4, loc=per.mean(0), scale=stats.sem(per, axis=0))
    assert np.allclose(lo, ref_lo) and np.allclose(hi, ref_hi)
    assert radial_error_band(e[:1])[2] is None


def test_a_legend_taller_than_the_figure_gets_columns():
    rng = np.random.default_rng(8)
    labels = [f"{name}:owen outline={k}" for name in ("sobol", "halton", "padded-pmj02", "zsobol") for k in (1, 2, 4)]
    pts = [(f"{label} {k}", m, 1e-3 * 2.0 ** -np.arange(4), 1e-3 * 2.0 ** -np.arange(4) * rng.uniform(0.5, 2, 4))
           for k, m in zip(("iid", "replicate", "half"), "os^") for label in labels]
    fig = ap.calibration_figure(pts, title="36 legend entries")
    _assert_clean(fig, "36 entries")
    assert fc.legends(fig)[0]._ncols >= 2


def test_calibration_and_estimate_images_layout():
    rng = np.random.default_rng(7)
    pts = [(f"{label} {k}", m, 1e-3 * 2.0 ** -np.arange(4), 1e-3 * 2.0 ** -np.arange(4) * rng.uniform(0.5, 2, 4))
           for k, m in zip(("iid", "replicate", "half"), "os^") for label in fd.LABELS]
    _assert_clean(ap.calibration_figure(pts, title="per-pixel error estimates: estimated vs true MSE (each spp)"))
    panels = [(label, [rng.random((8, 12)) * 1e-3 for _ in range(4)]) for label in fd.LABELS]
    _assert_clean(ap.estimate_images_figure(panels, ["true squared error", "iid s^2/n", "replicates", "half split"],
                                            title="per-pixel error and its estimates at 64 spp (seed 0)"))


def test_spectrum_figure_layout():
    from tracer.experiments.common.sources import resolve
    from tracer.experiments.analysis.spectrum import sampler_spectrum
    res = sampler_spectrum(resolve("sobol", "owen"), (0, 1), 256, 4)
    _assert_clean(ap.spectrum_figure(res), "spectrum")


def test_time_to_error_figure_layout():
    from tracer.experiments.peers import time_to_error as tte
    table = []
    for renderer, sampler, c, rate in (("cycles", "tabulated-sobol", 0.2, 1e6),
                                       ("mitsuba-llvm_ad_rgb", "independent", 0.25, 3e6),
                                       ("sampling-lab", "sobol:owen outline=8", 0.15, 5e5),
                                       ("sampling-lab", "padded-pmj02:owen outline=8", 0.14, 4e5)):
        for spp in (4, 16, 64, 256):
            secs = 0.05 + 256 * 256 * spp / rate
            rmse = c * spp ** -0.5
            table.append({"renderer": renderer, "sampler": sampler, "spp": spp, "seconds": secs, "rmse": rmse,
                          "rmse_sqrt_s": rmse * math.sqrt(secs)})
    fits = tte.fit_table(table, target_spp=256, kind="loglog")
    s = tte.Settings(blend="cornell.blend", output="out", spps=[4, 16, 64, 256], samplers=[])
    fig = tte.plot_figure(table, fits, s, width=256, height=256)
    _assert_clean(fig, "time to error")
    assert [t for _, t in _tick_labels(fig.axes[0].xaxis)] == ["4", "8", "16", "32", "64", "128", "256"]


def test_viewer_figures_layout():
    from tracer.experiments.viewer import view, viewer_mpl
    from tracer.experiments.common.sources import resolve
    for data in (view.single_view(resolve("sobol", "owen"), (0, 1), 256, grid="auto"),
                 view.single_view(resolve("halton", "permute-digits"), (3, 4), 4096, grid="auto", seed=3)):
        _assert_clean(viewer_mpl.projection_figure(data.points, grid=data.grid, xlabel=data.xlabel,
                                                   ylabel=data.ylabel, title=data.title), data.title)
    for upper in (7, 40):
        data = view.pairs_view(resolve("halton", "none"), upper, 256)
        _assert_clean(viewer_mpl.pairs_figure(data.points, data.heat, labels=data.labels, title=data.title,
                                              method=data.method, note=view.correlated_note(data)), data.title)


# ------------------------------------------------- the figures the commands write
@pytest.fixture
def written(monkeypatch):
    """Every Figure the commands write while the test runs, measured just before it is
    written (every figure goes through ``figure_layout.save``; ``Figure.savefig`` is
    watched too, so a figure written any other way fails the test): [(file name, problems)]."""
    import os
    from matplotlib.figure import Figure
    seen = []
    original_save = fl.save
    original_savefig = Figure.savefig
    inside = []

    def measured(fig, path):
        seen.append((os.path.basename(path), fc.layout_problems(fig)))
        inside.append(True)
        try:
            return original_save(fig, path)
        finally:
            inside.pop()

    def watched(self, *args, **kw):
        if not inside:
            seen.append(("<written without figure_layout.save>", ["not measured"]))
        return original_savefig(self, *args, **kw)

    monkeypatch.setattr(fl, "save", measured)
    monkeypatch.setattr(Figure, "savefig", watched)
    return seen


def _pngs(outdir):
    import os
    return sorted(f for f in os.listdir(outdir) if f.endswith(".png"))


def test_integrate_command_figures(tmp_path, written):
    from tracer.experiments.studies import integrate as integ
    from tracer.experiments.common.specs import parse_sampler_specs
    specs = parse_sampler_specs("random,sobol:owen,halton:none,padded-pmj02:owen")
    integ.run_integrate("exp-sum", 2, specs, [16, 32, 64, 128, 256], 4, str(tmp_path), plots=True, kh_max_n=64)
    assert _pngs(tmp_path) == ["efficiency.png", "error_vs_n.png", "error_vs_seconds.png",
                                                 "koksma_hlawka.png"]
    assert len(written) == 4
    for name, problems in written:
        assert not problems, f"{name}: " + "\n".join(problems)


def test_study_command_figures(tmp_path, written):
    import tracer
    from tracer.experiments.studies import study as st
    from tracer.experiments.common.specs import parse_sampler_specs
    scene = st.small_scene(tracer.cornell_box(), 8)
    specs = parse_sampler_specs("random,sobol:owen")
    summary = st.run_study(scene, specs, [1, 2, 4, 8], 3, str(tmp_path), reference="auto", reference_spp=32,
                           crop=(2, 2, 4, 4), crop_spp=4)
    names = _pngs(tmp_path)
    assert names == ["calibration.png", "crops.png", "efficiency.png", "error_estimates.png", "error_spectra.png",
                     "error_vs_seconds.png", "error_vs_spp.png"]
    assert len(written) == len(names)
    for name, problems in written:
        assert not problems, f"{name}: " + "\n".join(problems)
    # the builders the command calls, on its own summary: base-2 spp axis, y-range fitted
    figs = plots.study_figures(summary)
    ax = figs["error_vs_spp.png"].axes[-1]
    assert [t for _, t in _tick_labels(ax.xaxis)] == ["1", "2", "4", "8"]
    per = [p for k in ("random:none", "sobol:owen") for p in summary[k]["per_spp"]]
    y = [p["rmse"] for p in per]
    ci = [v for p in per for v in p["rmse_ci"] if v > 0]
    y0, y1 = figs["error_vs_spp.png"].axes[0].get_ylim()
    # every point inside; the range no wider than the points and their intervals (as far as
    # BAND_REACH beyond the points) by more than a factor 1.5
    assert y0 <= min(y) and y1 >= max(y)
    assert y0 >= max(min(ci + y), min(y) / fl.BAND_REACH) / 1.5
    assert y1 <= min(max(ci + y), max(y) * fl.BAND_REACH) * 1.5


def test_spectrum_view_and_dimensions_command_figures(tmp_path, written):
    from cli_runner import run_cli
    from tracer.scene.scene_io import save_scene
    from test_experiments_dimensions import _plane_under_light
    rc, _, err = run_cli(["spectrum", "sobol:owen", "--dims", "0,1", "-n", "64", "--realizations", "3",
                          "--kmax", "16", "-o", str(tmp_path / "spec")])
    assert rc == 0, err
    for argv in (["view", "sobol", "--dims", "0,1", "-n", "256", "--grid", "8", "-o", str(tmp_path / "p.png")],
                 ["view", "halton", "--randomize", "none", "--pairs", "0..31", "-n", "128",
                  "-o", str(tmp_path / "pairs.png")]):
        rc, _, err = run_cli(argv)
        assert rc == 0, err
    path = str(tmp_path / "plane.json")
    save_scene(_plane_under_light(6), path)
    rc, _, err = run_cli(["dimensions", path, "--sampler", "sobol:owen", "--spp", "4", "--seeds", "3",
                          "--bounces", "1", "--index-spp", "1", "-q", "-o", str(tmp_path / "dims")])
    assert rc == 0, err
    assert [n for n, _ in written] == ["spectrum.png", "p.png", "pairs.png", "dimensions.png"]
    for name, problems in written:
        assert not problems, f"{name}: " + "\n".join(problems)
