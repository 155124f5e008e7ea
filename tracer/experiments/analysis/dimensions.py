"""Which dimensions matter: ``python -m tracer dimensions SCENE --sampler sobol:owen --spp N --seeds R``.

For each named group of the scene's dimension layout (:mod:`tracer.kernel.layout`:
pixel, lens, time, and per bounce K the light choice, light position,
component, BSDF direction and Russian roulette; the bounces past ``bounces``
form one group ``bounce{B+1}+``) the scene is rendered again with that group's
numbers replaced by independent random ones -- the sampler option
``random_dims`` makes those dimensions come from ``hashed_uniform`` while every
other dimension keeps its QMC value -- and the MSE ratio to the all-QMC render
is reported with a jackknife confidence interval over the seeds.  A ratio near
1 means stratifying that group buys nothing; a large ratio means the group's
QMC structure carries the error reduction.

MSE without a reference: the renderer is unbiased, so the MSE of a pixel is its
variance over independent seeds; ``MSE`` here is the mean over pixels and
channels of the per-pixel sample variance over the R seeds.  Renders of a group
share their seeds with the all-QMC renders (paired), which tightens the
interval.

Sobol' sensitivity indices (independent inputs: the ``random`` sampler;
Saltelli et al. 2010 first order, Jansen 1999 total) of the pixel estimator per
group: f(A) is a render with the ``random`` sampler, f(B) the same render with
every dimension from ``hashed_uniform`` (an independent generator), f(A_B^(i))
the render with group i from ``hashed_uniform``.  Per pixel and channel, over
seeds and with V estimated by (f(A) - f(B))^2 / 2,

    S_i  = sum (f(B) - m) (f(A_B^(i)) - f(A)) / sum V,
    S_Ti = sum (f(A) - f(A_B^(i)))^2 / 2 / sum V,

sums over pixels, channels and seeds (an index of the image's summed variance;
m = the pixel's mean over all A and B renders).  A pixel value is the mean of
``index_spp`` iid paths, whose indices equal those of one path, so a small
``index_spp`` is enough.
"""
from __future__ import annotations

import math
import os
import re
import time

import numpy as np

from ...base.labels import sampler_label
from ...kernel.layout import is_pad
MIN_SEEDS = 3
MAX_SEEDS = 1 << 16       # as a study's --seeds: more would not finish
MAX_BOUNCES = 64          # --bounces: groups of their own (later bounces form one group)
MAX_MASK_DIMS = 8192      # the last group reaches this far (paths deeper than it are hashed anyway)


def _check_bounces(bounces):
    if isinstance(bounces, bool) or not isinstance(bounces, int) or not 0 <= bounces <= MAX_BOUNCES:
        raise ValueError(f"--bounces must be an integer in [0, {MAX_BOUNCES}] (later bounces form one group), "
                         f"got {bounces!r}")


def group_name(dim_name):
    """Group of a dimension name: 'bounce2.bsdf.u' -> 'bounce2.bsdf', 'pixel.x' -> 'pixel'."""
    parts = dim_name.split(".")
    if len(parts) > 1 and parts[-1] in ("u", "v", "x", "y"):
        parts = parts[:-1]
    return ".".join(parts)


def group_label(group):
    """Readable label: 'bounce1.light' -> 'bounce 1 light position'."""
    m = re.fullmatch(r"bounce(\d+)(\+?)\.?(.*)", group)
    words = {"bsdf": "BSDF direction", "rr": "Russian roulette", "light": "light position",
             "light.choice": "light choice", "component": "component", "": "all"}
    if not m:
        return group
    return f"bounce {m.group(1)}{m.group(2)} {words.get(m.group(3), m.group(3))}"


def dimension_groups(layout, bounces, *, max_dims=MAX_MASK_DIMS):
    """Named groups of a :class:`tracer.kernel.layout.DimensionLayout`.

    Parameters
    ----------
    layout : DimensionLayout
    bounces : int >= 0
        Bounces 1..B get their own groups; every dimension of bounces > B is the
        group ``bounce{B+1}+`` (up to ``max_dims``).

    Returns
    -------
    list of (str, list of int)
        Group names and their dimension indices, in layout order; the layout's
        pads (``camera.pad``, ``bounceK.pad``: no decision consumes them) are in
        none of bounces 1..B's groups.
    """
    _check_bounces(bounces)
    names = layout.names(bounces)
    groups = {}
    for d, n in enumerate(names):
        if not is_pad(n):           # a pad is consumed by no decision: nothing to randomize
            groups.setdefault(group_name(n), []).append(d)
    out = list(groups.items())
    first_rest = layout.bounce_base(bounces + 1)
    out.append((f"bounce{bounces + 1}+", list(range(first_rest, max(first_rest + 1, max_dims)))))
    return out


def _render(scene, spec, spp, seed, opts, random_dims=None):
    """A render with the resolved settings ``opts`` (render() keywords)."""
    from ... import render
    so = dict(spec.options_dict, **({"random_dims": random_dims} if random_dims else {}))
    return render(scene, sampler=spec.sampler, randomize=spec.randomize, spp=int(spp), seed=int(seed),
                  sampler_options=so or None, **opts)


def _seed_variance_mse(stack):
    """Mean over pixels/channels of the per-pixel variance over axis 0 (seeds)."""
    return float(np.mean(np.var(stack, axis=0, ddof=1)))


def _t(level, dof):
    from scipy.special import stdtrit
    return float(stdtrit(dof, 0.5 + level / 2))


def mse_ratio(group_stack, full_stack, *, level=0.95):
    """MSE ratio (variance over seeds) of two paired stacks (R, ...) with a jackknife interval.

    Returns
    -------
    (ratio, lo, hi) : floats
        The interval is ratio +- t_{R-1} * jackknife SE (delete one seed).
    """
    g = np.asarray(group_stack, np.float64)
    f = np.asarray(full_stack, np.float64)
    r = g.shape[0]
    vf = _seed_variance_mse(f)
    if vf <= 0:
        return (1.0, 1.0, 1.0) if _seed_variance_mse(g) <= 0 else (math.inf, math.inf, math.inf)
    ratio = _seed_variance_mse(g) / vf
    idx = np.arange(r)
    jk = np.array([_seed_variance_mse(g[idx != k]) / max(_seed_variance_mse(f[idx != k]), 1e-300)
                   for k in range(r)])
    se = math.sqrt((r - 1) / r * np.sum((jk - jk.mean()) ** 2))
    h = _t(level, r - 1) * se
    return ratio, ratio - h, ratio + h


def _jackknife_ratio(num, den, level):
    """Ratio of sums over seeds (arrays of per-seed sums) with a delete-one jackknife interval."""
    num, den = np.asarray(num, float), np.asarray(den, float)
    r = num.size
    if den.sum() <= 0:
        return None, None, None
    est = num.sum() / den.sum()
    jk = (num.sum() - num) / np.maximum(den.sum() - den, 1e-300)
    se = math.sqrt((r - 1) / r * np.sum((jk - jk.mean()) ** 2))
    h = _t(level, r - 1) * se
    return float(est), float(est - h), float(est + h)


def sobol_indices(fa, fb, fab, *, level=0.95):
    """Aggregated first-order (Saltelli 2010) and total (Jansen 1999) Sobol' indices.

    Parameters
    ----------
    fa, fb : ndarray (R, ...)
        Outputs at the independent input sets A and B, per seed (axis 0) and output.
    fab : dict name -> ndarray (R, ...)
        Outputs at A_B^(i): A with group i taken from B.

    Returns
    -------
    dict name -> dict(first, first_lo, first_hi, total, total_lo, total_hi)
        Indices of the summed variance over all outputs, intervals by a jackknife
        over seeds.
    """
    fa = np.asarray(fa, np.float64)
    fb = np.asarray(fb, np.float64)
    r = fa.shape[0]
    axes = tuple(range(1, fa.ndim))
    m = 0.5 * (fa.mean(axis=0) + fb.mean(axis=0))
    var = 0.5 * np.sum((fa - fb) ** 2, axis=axes)           # per seed, summed over outputs
    out = {}
    for name, f in fab.items():
        f = np.asarray(f, np.float64)
        first = np.sum((fb - m) * (f - fa), axis=axes)
        total = 0.5 * np.sum((fa - f) ** 2, axis=axes)
        s, slo, shi = _jackknife_ratio(first, var, level)
        t, tlo, thi = _jackknife_ratio(total, var, level)
        out[name] = {"first": s, "first_lo": slo, "first_hi": shi, "total": t, "total_lo": tlo, "total_hi": thi}
    del r
    return out


def run_dimensions(scene, spec, spp, seeds, *, bounces=3, level=0.95, indices=True, index_spp=4, progress=None,
                   scene_name=None, on_start=None, **render_given):
    """Measure which dimension groups matter for ``spec`` on ``scene``.

    Parameters
    ----------
    scene : Scene
    spec : SamplerSpec
        The QMC sampler whose groups are replaced (e.g. sobol:owen).
    spp : int
    seeds : int >= 3
        Independent seeds 0..R-1 (the MSE is the variance over them).
    bounces : int
        Bounces with their own groups (later bounces form one group).
    **render_given :
        Render settings the user chose (``integrator``, ``max_depth``,
        ``rr_start_depth``, ``rr_threshold``, ``mis``, ``mapping``, ``threads``,
        ``outline_samples``; None = not given), resolved with the scene file's and
        the tracer's defaults as ``render`` resolves them; the outline lattice is
        off (1) unless given (:mod:`tracer.scene.render_settings`, purpose "compare").
    scene_name : str, optional
        The scene file's name for messages.
    on_start : callable, optional
        ``on_start(text)`` with the resolved settings, before the first render.
    level : float
        Confidence level of the intervals.
    indices : bool
        Also estimate Sobol' indices (``random`` sampler at ``index_spp``).
    progress : callable, optional
        ``progress(done, total, text)``.

    Returns
    -------
    dict
        ``rows``: per group {group, label, dims, used (a path of the seed-0
        render reached the group), mse_ratio, ratio_lo, ratio_hi,
        first_index, first_lo, first_hi, total_index, total_lo, total_hi};
        ``mse_full``, ``seconds`` and the settings.
    """
    from ..common.sources import resolve
    if not MIN_SEEDS <= int(seeds) <= MAX_SEEDS:
        raise ValueError(f"--seeds must be in [{MIN_SEEDS}, {MAX_SEEDS}] (the interval is a jackknife over seeds), "
                         f"got {seeds}")
    from ...scene.render_settings import check_int
    check_int("--spp", spp, 1, 1 << 24)                 # render()'s limit, before anything renders
    check_int("--index-spp", index_spp, 1, 1 << 24)
    _check_bounces(bounces)
    from ..common.sources import is_randomized
    if not is_randomized(spec):
        raise ValueError(f"sampler {spec.label}: seeds do not change its points (randomization "
                         f"{spec.randomize!r}); the MSE over seeds needs a randomized sampler")
    from ...scene.render_settings import resolve_settings
    resolved = resolve_settings(render_given, scene.render, purpose="compare",
                                scene_name=scene_name or scene.source)
    opts = resolved.settings.render_kwargs()
    if on_start:
        on_start(f"dimensions settings: {resolved.describe()}")
    t0 = time.perf_counter()
    first = _render(scene, spec, spp, 0, opts)
    layout = first.layout
    groups = dimension_groups(layout, bounces)
    seeds = int(seeds)
    n_idx = (len(groups) + 2) * seeds if indices else 0
    total = (len(groups) + 1) * seeds + n_idx
    done = 0

    def tick(text):
        nonlocal done
        done += 1
        if progress:
            progress(done, total, text)

    full = [np.asarray(first.image, np.float64)]
    tick("all QMC seed 0")
    for r in range(1, seeds):
        full.append(np.asarray(_render(scene, spec, spp, r, opts).image, np.float64))
        tick(f"all QMC seed {r}")
    full = np.stack(full)
    rows = []
    for name, dims in groups:
        stack = []
        for r in range(seeds):
            stack.append(np.asarray(_render(scene, spec, spp, r, opts, random_dims=dims).image, np.float64))
            tick(f"{name} random seed {r}")
        ratio, lo, hi = mse_ratio(np.stack(stack), full, level=level)
        rows.append({"group": name, "label": group_label(name), "dims": f"{dims[0]}-{dims[-1]}"
                     if len(dims) > 3 else ",".join(str(d) for d in dims),
                     "mse_ratio": ratio, "ratio_lo": lo, "ratio_hi": hi,
                     "used": bool(dims[0] < first.dims_used)})
    if indices:
        rnd = resolve("random")
        every = list(range(MAX_MASK_DIMS))
        fa, fb, fab = [], [], {name: [] for name, _ in groups}
        for r in range(seeds):
            fa.append(np.asarray(_render(scene, rnd, index_spp, r, opts).image, np.float64))
            tick(f"indices A seed {r}")
            fb.append(np.asarray(_render(scene, rnd, index_spp, r, opts, random_dims=every).image, np.float64))
            tick(f"indices B seed {r}")
            for name, dims in groups:
                fab[name].append(np.asarray(_render(scene, rnd, index_spp, r, opts, random_dims=dims).image,
                                            np.float64))
                tick(f"indices {name} seed {r}")
        idx = sobol_indices(np.stack(fa), np.stack(fb), {k: np.stack(v) for k, v in fab.items()}, level=level)
        for row in rows:
            e = idx[row["group"]]
            row.update({"first_index": e["first"], "first_lo": e["first_lo"], "first_hi": e["first_hi"],
                        "total_index": e["total"], "total_lo": e["total_lo"], "total_hi": e["total_hi"]})
    return {"sampler": spec.sampler, "randomize": spec.randomize, "options": spec.options_text, "label": spec.label,
            "spp": int(spp), "seeds": seeds,
            "bounces": int(bounces), "integrator": opts["integrator"], "max_depth": opts["max_depth"],
            "render": opts, "render_origins": resolved.origins, "level": level,
            "index_spp": int(index_spp) if indices else None, "mse_full": _seed_variance_mse(full),
            "width": scene.camera.width, "height": scene.camera.height,
            "seconds": time.perf_counter() - t0, "rows": rows}


DIMENSION_COLUMNS = ["group", "label", "dims", "used", "mse_ratio", "ratio_lo", "ratio_hi", "first_index", "first_lo",
                     "first_hi", "total_index", "total_lo", "total_hi"]


def format_table(result):
    """The result as a text table (one line per group)."""
    lines = [f"{'group':28s} {'MSE ratio':>10s} {'interval':>21s} {'S_i':>8s} {'S_Ti':>8s}"]
    for r in result["rows"]:
        s1 = "" if r.get("first_index") is None else f"{r['first_index']:8.3f}"
        st = "" if r.get("total_index") is None else f"{r['total_index']:8.3f}"
        lines.append(f"{r['label']:28s} {r['mse_ratio']:10.3f} [{r['ratio_lo']:8.3f}, {r['ratio_hi']:8.3f}] "
                     f"{s1:>8s} {st:>8s}")
    return "\n".join(lines)


def write_dimensions(result, outdir, *, plots=True):
    """Write ``dimensions.csv``, ``dimensions.json`` (and ``dimensions.png``); return the paths."""
    import csv
    import io
    from ..common.store import atomic_write_text, write_json
    os.makedirs(outdir, exist_ok=True)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(DIMENSION_COLUMNS)
    for r in result["rows"]:
        w.writerow(["" if r.get(c) is None else (f"{r[c]:.6g}" if isinstance(r[c], float) else r[c])
                    for c in DIMENSION_COLUMNS])
    files = [os.path.join(outdir, "dimensions.csv"), os.path.join(outdir, "dimensions.json")]
    atomic_write_text(files[0], buf.getvalue())
    write_json(files[1], result)
    if plots:
        from .analysis_plots import dimensions_plot
        title = (f"dimension groups — {sampler_label(result['sampler'], result['randomize'], result.get('options', ''))}, {result['spp']} spp, "
                 f"{result['seeds']} seeds, {result['width']}×{result['height']} px, {result['integrator']}")
        if result.get("index_spp"):
            title += f"; Sobol' indices: random sampler at {result['index_spp']} spp"
        files.append(dimensions_plot(result["rows"], os.path.join(outdir, "dimensions.png"), title=title,
                                     level=result.get("level", 0.95)))
    return files
