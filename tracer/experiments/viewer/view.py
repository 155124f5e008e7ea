"""The projection viewer: ``python -m tracer view SAMPLER --dims I,J -n N ... -o proj.png``.

Three modes: one projection (dims I, J of the sampler), the pairs matrix of
dimensions 0..D (``--pairs``), and the values the renderer consumed for one
pixel of a scene (``--scene SCENE --pixel X,Y``).  The PNG is drawn with
matplotlib (axes, labels, colour bar) or, with ``--backend raster`` or when
matplotlib is missing, by the numpy rasteriser.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from . import projection, raster
from ..common import sources

_WORDS = {"bsdf": "BSDF", "rr": "Russian roulette", "nee": "NEE", "light": "light", "lens": "lens",
          "pixel": "pixel", "time": "time", "pick": "pick", "component": "component"}


def pretty_dimension(name):
    """'bounce2.bsdf.u' -> 'bounce 2 · BSDF u'; 'pixel.x' -> 'pixel x'."""
    parts = [p for p in str(name).split(".") if p]
    words = []
    for p in parts:
        m = re.fullmatch(r"bounce(\d+)", p)
        words.append(f"bounce {m.group(1)}" if m else _WORDS.get(p, p))
    if len(words) >= 2 and parts[-1] in ("u", "v", "w", "x", "y", "z", "t"):
        words[-2:] = [f"{words[-2]} {words[-1]}"]
    return " · ".join(words)


@dataclass
class ViewData:
    """What a view shows: points plus labels, and for pairs the heat matrix."""

    points: np.ndarray
    xlabel: str = ""
    ylabel: str = ""
    title: str = ""
    grid: object = None
    heat: np.ndarray = None
    labels: list = field(default_factory=list)
    method: str = "L2-star"
    dropped: int = 0
    correlated: list = field(default_factory=list)     # pairs view: [(i, j, r)] flagged pairs


def single_view(spec, dims, n, *, seed=0, start=0, grid=None, split=None):
    pts = projection.projection_points(spec, dims, n, seed=seed, start=start)
    g = projection.make_grid(spec.sampler, dims, n, grid, split, spec.options)
    title = f"{spec.label}  dims {dims[0]},{dims[1]}  n={n}" + (f"  seed={seed}" if spec.randomize != "none" else "")
    if start:
        title += f"  start={start}"
    if g is not None:
        title += f"  grid {g.describe()}"
    return ViewData(pts, f"dimension {dims[0]}", f"dimension {dims[1]}", title, g)


def pairs_view(spec, upper, n, *, seed=0, start=0, method="L2-star"):
    if upper > 63:
        raise ValueError(f"--pairs 0..D: D must be <= 63, got {upper}")
    if method == "t-value":
        # the exact t of each pair of the net's first b^m points (issue 28, item 7); checked before the points
        from ..analysis.t_value import pair_t_heat
        heat, tmat, m = pair_t_heat(spec, upper, n)
        pts = sources.points(spec, n, upper + 1, seed=seed, start=start)
        off = tmat[~np.eye(tmat.shape[0], dtype=bool)]
        title = (f"{spec.label}  dimensions 0..{upper}  n={n}  (t-value per pair, m={m}: "
                 f"{int(off.min())}..{int(off.max())})")
        return ViewData(pts, title=title, heat=heat, labels=[str(k) for k in range(upper + 1)], method=method,
                        correlated=projection.correlated_pairs(pts))
    pts = sources.points(spec, n, upper + 1, seed=seed, start=start)
    heat, _ = projection.pair_heat(pts, method=method)
    labels = [str(k) for k in range(upper + 1)]
    title = f"{spec.label}  dimensions 0..{upper}  n={n}  ({method} per pair)"
    return ViewData(pts, title=title, heat=heat, labels=labels, method=method,
                    correlated=projection.correlated_pairs(pts))


def correlated_note(data, limit=8):
    """One line naming the flagged pairs of a pairs view ('' if none)."""
    if not data.correlated:
        return ""
    t = projection.correlation_flag_threshold(data.points.shape[0])
    shown = ", ".join(f"{i},{j} (r = {r:+.2f})" for i, j, r in data.correlated[:limit])
    more = f" and {len(data.correlated) - limit} more" if len(data.correlated) > limit else ""
    return (f"{len(data.correlated)} strongly correlated pair(s), |Pearson r| >= {t:.2f} (framed): "
            f"{shown}{more}")


def scene_view(spec, scene, pixel, dims_text, spp, *, seed=0, scene_name=None, **render_given):
    """Render ``spp`` samples of ``scene`` (a Scene, or a scene file's path) and return the
    values it consumed at ``pixel``; ``scene_name`` names it in messages (default: its source).
    Render settings: those given, else the scene file's, else the tracer's, as ``render``."""
    from ... import Scene, load_scene, render
    from ..common.specs import parse_pair
    if not isinstance(scene, Scene):
        scene_name = scene_name or str(scene)
        scene = load_scene(scene)
    w, h = scene.camera.width, scene.camera.height
    x, y = pixel
    if not (0 <= x < w and 0 <= y < h):
        raise ValueError(f"--pixel {x},{y} is outside the {w}x{h} image of {scene_name or scene.source}")
    from ...scene.render_settings import resolve_settings
    settings = resolve_settings(render_given, scene.render, scene_name=scene_name or scene.source).settings
    res = render(scene, sampler=spec.sampler, randomize=spec.randomize, sampler_options=spec.options_dict, spp=spp,
                 seed=seed, record_pixel=(x, y), **settings.render_kwargs())
    names = list(res.dimension_names)
    rec = np.asarray(res.recorded, np.float64)[:, :len(names)]
    i, j = parse_pair(dims_text, flag="--dims", names=names)
    for k in (i, j):
        if k >= rec.shape[1]:
            raise ValueError(f"--dims: the render used {rec.shape[1]} dimensions ({', '.join(names)}), "
                             f"there is no dimension {k}")
    pts = rec[:, [i, j]]
    ok = np.all(np.isfinite(pts), axis=1)
    title = f"{spec.label}  pixel {x},{y}  {int(ok.sum())}/{spp} samples reached both dimensions"
    return ViewData(pts[ok], pretty_dimension(names[i]), pretty_dimension(names[j]), title,
                    dropped=int((~ok).sum()))


def matplotlib_available():
    try:
        import matplotlib  # noqa: F401
        return True
    except ImportError:
        return False


def write_view(data, path, *, backend="auto", size=640):
    """Write a ViewData as PNG with the chosen backend ('auto', 'matplotlib', 'raster')."""
    if backend == "auto":
        backend = "matplotlib" if matplotlib_available() else "raster"
    if backend == "raster":
        if data.heat is not None:
            canvas, _ = projection.draw_pairs(data.points, data.heat)
        else:
            canvas, _ = projection.draw_projection(data.points, size=size, grid=data.grid)
        return raster.write_png(path, canvas)
    if backend != "matplotlib":
        raise ValueError(f"--backend must be auto, matplotlib or raster, got {backend!r}")
    from . import viewer_mpl
    if data.heat is not None:
        fig = viewer_mpl.pairs_figure(data.points, data.heat, labels=data.labels, title=data.title,
                                      method=data.method, note=correlated_note(data))
    else:
        fig = viewer_mpl.projection_figure(data.points, grid=data.grid, xlabel=data.xlabel, ylabel=data.ylabel,
                                           title=data.title, size_in=size / 100)
    return viewer_mpl.save(fig, path)
