"""Image datablocks drawn from numpy canvases.

The canvases hold display-referred (sRGB-encoded) colours, so the datablock is
an 8-bit sRGB image (not a float buffer, which Blender treats as linear).
"""
from __future__ import annotations

import bpy


def canvas_to_image(canvas, name):
    """Create or update the image datablock ``name`` with the canvas' pixels."""
    img = bpy.data.images.get(name)
    if img is not None and (tuple(img.size) != (canvas.width, canvas.height) or img.is_float):
        bpy.data.images.remove(img)
        img = None
    if img is None:
        img = bpy.data.images.new(name, canvas.width, canvas.height, alpha=True, float_buffer=False)
    img.pixels.foreach_set(canvas.to_blender_pixels())
    img.update()
    return img


def show(context, image):
    """Show ``image`` in every Image Editor of the current screen (none in -b runs)."""
    shown = 0
    screen = getattr(context, "screen", None)
    for area in getattr(screen, "areas", None) or ():
        if area.type == "IMAGE_EDITOR":
            area.spaces.active.image = image
            area.tag_redraw()
            shown += 1
    return shown
