"""Where finished renders go: EXR path resolution, EXR writing and image datablocks."""
from __future__ import annotations

import os

import bpy

from . import runtime

LAST_RENDERS: dict = {}      # scene name -> path of its last EXR (read by "Open Last Render")
LAST_TIMINGS: dict = {}      # scene name -> seconds of the last F12's phases (scripts/bench_blender.py)
IMAGE_NAME = "Sampling Lab Result"


def exr_path(scene, settings) -> str:
    """Absolute EXR path for ``scene``: the setting, else next to the .blend, else the user folder."""
    safe = bpy.path.clean_name(scene.name)
    if settings.exr_path:
        path = bpy.path.abspath(settings.exr_path)
        if path.endswith(os.sep) or os.path.isdir(path):
            path = os.path.join(path, f"sampling_lab_{safe}.exr")
    elif bpy.data.filepath:
        path = bpy.path.abspath(f"//sampling_lab_{safe}.exr")
    else:
        path = os.path.join(runtime.user_dir("renders"), f"sampling_lab_{safe}.exr")
    if not path.lower().endswith(".exr"):
        path += ".exr"
    return path


def write_exr(path: str, result, extra: dict | None = None) -> str:
    """Write a tracer RenderResult with its parameters in the header."""
    from ..tracer import write_exr as _write
    params = dict(result.params)
    params.update(extra or {})
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    _write(path, result.image, params)
    return path


def save_render(scene, result, export_seconds: float) -> str:
    """Write a finished render of ``scene`` to its EXR (:func:`exr_path`) with the render
    parameters and where it came from in the header; remembered for "Open Last Render".
    Raises OSError when the file cannot be written."""
    path = exr_path(scene, scene.sampling_lab)
    write_exr(path, result, {"blend_file": bpy.data.filepath, "scene": scene.name, "frame": scene.frame_current,
                             "export_seconds": export_seconds})
    LAST_RENDERS[scene.name] = path
    return path


def load_image(path: str, name: str = IMAGE_NAME):
    """Load (or reload) ``path`` as a float image datablock in Linear Rec.709."""
    image = bpy.data.images.get(name)
    if image is not None and bpy.path.abspath(image.filepath) == path:
        image.reload()
    else:
        if image is not None:
            bpy.data.images.remove(image)
        image = bpy.data.images.load(path, check_existing=False)
        image.name = name
    image.colorspace_settings.name = "Linear Rec.709"
    return image


def show_image(context, image) -> int:
    """Show ``image`` in every Image Editor of the current screen; returns how many."""
    shown = 0
    screen = getattr(context, "screen", None)
    for area in getattr(screen, "areas", ()):
        if area.type == "IMAGE_EDITOR":
            area.spaces.active.image = image
            area.tag_redraw()
            shown += 1
    return shown
