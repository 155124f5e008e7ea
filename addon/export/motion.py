"""Motion blur: the shutter interval in frames and the object and camera
matrices at its open and close (Render > Motion Blur).

The interval follows Cycles (``BlenderSync::sync_motion``, blender/sync.cpp):
the shutter lasts ``motion_blur_shutter`` frames and its position puts the
current frame (plus its subframe) at its start (``START``: [f, f + shutter]),
centre (``CENTER``: [f - shutter/2, f + shutter/2]) or end (``END``:
[f - shutter, f]).  The matrices are those Blender evaluates at those times
(``frame_set`` with the subframe); the tracer blends positions linearly
between the two (:mod:`tracer.geometry.motion`) -- Cycles' own motion has
2 x steps + 1 transforms (3 by default) and blends decomposed transforms, which
agrees for motion at constant velocity and differs along a curve or a turn.
"""
from __future__ import annotations

import math

import numpy as np

POSITIONS = ("START", "CENTER", "END")
# Matrices closer than this (relative to their largest entry) count as the same: no motion.
SAME_MATRIX = 1e-9


def motion_position(scene) -> str:
    """The shutter position (Render > Motion Blur > Position): START, CENTER or END."""
    pos = getattr(scene.render, "motion_blur_position", None)
    if pos is None:                         # Blender before 4.1 kept it with Cycles' settings
        pos = getattr(getattr(scene, "cycles", None), "motion_blur_position", "CENTER")
    return pos


def shutter_frames(scene):
    """(open, close) in frames of ``scene``'s motion blur shutter, or None when
    motion blur is off."""
    r = scene.render
    if not r.use_motion_blur:
        return None
    shutter = float(r.motion_blur_shutter)
    centre = float(scene.frame_current) + float(scene.frame_subframe)
    pos = motion_position(scene)
    delta = {"START": 0.5 * shutter, "CENTER": 0.0, "END": -0.5 * shutter}[pos]
    return centre + delta - 0.5 * shutter, centre + delta + 0.5 * shutter


def object_moves(ob) -> bool:
    """Whether Object > Motion Blur is on for ``ob`` (Cycles' per-object switch; on by default)."""
    settings = getattr(getattr(ob, "original", ob), "cycles", None)     # the evaluated copy may lag
    return bool(getattr(settings, "use_motion_blur", True))


def matrices_at(scene, depsgraph, names, time, frame_set=None) -> dict:
    """{name: 4x4 world matrix} of the objects ``names`` evaluated at ``time``
    (frames, fractional): Blender's ``frame_set(frame, subframe)``, as Cycles
    evaluates its motion steps.  ``frame_set`` defaults to ``scene.frame_set``
    (a RenderEngine passes its own)."""
    import bpy
    frame = int(math.floor(time))
    (frame_set or scene.frame_set)(frame, subframe=time - frame)
    out = {}
    for name in names:
        ob = bpy.data.objects.get(name)
        if ob is not None:
            out[name] = np.array(ob.evaluated_get(depsgraph).matrix_world, dtype=np.float64)
    return out


def shutter_matrices(scene, depsgraph, names, frame_set=None):
    """(shutter (open, close) in frames, matrices at open, matrices at close) for
    the objects ``names``; the scene is set back to its current frame and
    subframe afterwards.  None when motion blur is off."""
    frames = shutter_frames(scene)
    if frames is None:
        return None
    frame, subframe = scene.frame_current, scene.frame_subframe
    try:
        at_open = matrices_at(scene, depsgraph, names, frames[0], frame_set)
        at_close = matrices_at(scene, depsgraph, names, frames[1], frame_set)
    finally:
        (frame_set or scene.frame_set)(frame, subframe=subframe)
    return frames, at_open, at_close


def moved(m0, m1) -> bool:
    """Whether two world matrices differ (beyond rounding)."""
    scale = max(1.0, float(np.abs(m0).max()), float(np.abs(m1).max()))
    return float(np.abs(np.asarray(m0) - np.asarray(m1)).max()) > SAME_MATRIX * scale
