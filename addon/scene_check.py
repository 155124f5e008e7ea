"""What the exporter cannot model in a scene, kept per scene for the Scene Check panel.

Warnings are computed before rendering: a depsgraph update marks the scene
dirty and a debounced timer re-checks it (materials, lights, camera -- no mesh
arrays), so problems show in the panel before F12.  Every export
(:func:`.prepare.prepare_render`) files its warnings here too.
"""
from __future__ import annotations

import bpy
from bpy.app.handlers import persistent

_WARNINGS: dict = {}          # scene name -> list of warning lines
_REPORTS: dict = {}           # scene name -> what each part became (ExportReport.lines)
_PENDING = {"flag": False}    # a re-check timer is registered and has not run yet
RECHECK_SECONDS = 0.5


def store_warnings(scene_name: str, warnings: list, report=None) -> None:
    _WARNINGS[scene_name] = list(warnings)
    if report is not None:
        _REPORTS[scene_name] = list(report)


def scene_report(scene_name: str) -> list:
    """What each object, light, material and the world became in the last check or export."""
    return _REPORTS.get(scene_name, [])


def scene_warnings(scene_name: str):
    """The scene's last warnings (a list; lines starting with "error:" stop a render), or None if unchecked."""
    return _WARNINGS.get(scene_name)


def check_scene(context) -> list:
    """Export checks of the current scene without geometry; stores and returns the warnings."""
    from .export import scan_depsgraph_report
    warnings, report = scan_depsgraph_report(context.evaluated_depsgraph_get(), context.scene)
    store_warnings(context.scene.name, warnings, report)
    return warnings


def _recheck():
    _PENDING["flag"] = False
    context = bpy.context
    scene = getattr(context, "scene", None)
    if scene is None or scene.render.engine != "SAMPLING_LAB":
        return None
    try:
        check_scene(context)
    except Exception as exc:          # a check must never break the UI
        store_warnings(scene.name, [f"error: scene check failed: {exc}"])
    for window in getattr(context.window_manager, "windows", ()):
        for area in window.screen.areas:
            if area.type == "PROPERTIES":
                area.tag_redraw()
    return None


def schedule_recheck(scene, background: bool) -> bool:
    """Register the debounced re-check after a change of a Sampling Lab scene, unless one
    is pending or Blender runs in the background (no panel to show it); True if registered."""
    if scene.render.engine != "SAMPLING_LAB" or background or _PENDING["flag"]:
        return False
    _PENDING["flag"] = True
    bpy.app.timers.register(_recheck, first_interval=RECHECK_SECONDS)
    return True


@persistent
def _on_depsgraph_update(scene, depsgraph):
    schedule_recheck(scene, bpy.app.background)


def register():
    if _on_depsgraph_update not in bpy.app.handlers.depsgraph_update_post:
        bpy.app.handlers.depsgraph_update_post.append(_on_depsgraph_update)


def unregister():
    if _on_depsgraph_update in bpy.app.handlers.depsgraph_update_post:
        bpy.app.handlers.depsgraph_update_post.remove(_on_depsgraph_update)
    if bpy.app.timers.is_registered(_recheck):
        bpy.app.timers.unregister(_recheck)
    _PENDING["flag"] = False
