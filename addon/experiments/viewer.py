"""Draw the viewer's projection into an image datablock (and optionally a PNG)."""
from __future__ import annotations

import bpy

from .images import canvas_to_image, show
from .status import VIEWER_STATUS

IMAGE_NAME = "Sampling Lab Projection"


def render_canvas(settings):
    """The viewer's canvas for ``settings`` (a SamplingLabViewerSettings or namespace)."""
    from ...tracer.experiments.viewer import projection
    from ...tracer.experiments.common import sources
    spec = sources.resolve(settings.sampler, settings.randomize)
    n = int(settings.count)
    if settings.pairs:
        pts = sources.points(spec, n, int(settings.pairs_upper) + 1, seed=int(settings.seed),
                             start=int(settings.start))
        heat, _ = projection.pair_heat(pts)
        canvas, _ = projection.draw_pairs(pts, heat)
        text = f"{spec.label}: pairs of dimensions 0..{settings.pairs_upper}, n = {n}"
        return canvas, text
    dims = (int(settings.dim_x), int(settings.dim_y))
    pts = projection.projection_points(spec, dims, n, seed=int(settings.seed), start=int(settings.start))
    grid = None
    if settings.show_grid:
        grid = projection.make_grid(spec.sampler, dims, n, int(settings.grid_digits) or "auto")
    canvas, _ = projection.draw_projection(pts, size=int(settings.size), grid=grid)
    text = f"{spec.label}: dimensions {dims[0]}, {dims[1]}, n = {n}"
    if grid is not None:
        counts = grid.counts(pts)
        expect = n / (grid.cells_x * grid.cells_y)
        bad = int((counts != int(expect)).sum()) if expect == int(expect) else None
        text += f", grid {grid.describe()}" + (f", {bad} cells off" if bad is not None else "")
    return canvas, text


def update_viewer(scene, context=None):
    """Redraw ``scene.sampling_lab_viewer`` into the projection image; never raises.

    Returns the image datablock, or None when the settings are invalid (the
    reason is in ``VIEWER_STATUS[scene.name]`` and shown in the panel).
    """
    settings = scene.sampling_lab_viewer
    try:
        canvas, text = render_canvas(settings)
    except ValueError as exc:
        VIEWER_STATUS[scene.name] = f"error: {exc}"
        return None
    image = canvas_to_image(canvas, IMAGE_NAME)
    if settings.png_path:
        from ...tracer.experiments.viewer.raster import write_png
        path = bpy.path.abspath(settings.png_path)
        try:
            write_png(path, canvas)
            text += f" -> {path}"
        except OSError as exc:
            VIEWER_STATUS[scene.name] = f"error: could not write {path}: {exc}"
            return image
    VIEWER_STATUS[scene.name] = text
    if context is not None:
        show(context, image)
    return image
