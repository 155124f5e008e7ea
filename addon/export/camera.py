"""Blender camera -> tracer :class:`Camera` (film rectangle on the z = -1 plane).

The view plane follows Blender's ``BKE_camera_params_compute_viewplane``
(source/blender/blenkernel/intern/camera.cc): the sensor size along the fitted
axis maps to ``lens`` millimetres at distance 1, the other axis follows the
pixel aspect ratio, and ``shift_x/shift_y`` move the rectangle by that many
fitted-axis widths.  Depth of field follows Cycles' ``blender/camera.cc``:
aperture radius = ``0.5 * lens[m] / fstop`` in scene units.
"""
from __future__ import annotations

import numpy as np

from .report import ExportError, ExportReport


def render_resolution(render) -> tuple[int, int]:
    """Pixel size of the final image: ``resolution_x/y * resolution_percentage / 100`` (integer division, as Blender)."""
    w = (render.resolution_x * render.resolution_percentage) // 100
    h = (render.resolution_y * render.resolution_percentage) // 100
    return int(w), int(h)


def film_rect(cam, width: int, height: int, aspect_x: float, aspect_y: float) -> tuple:
    """(x_min, x_max, y_min, y_max) of the image on the camera-space plane z = -1."""
    ycor = aspect_y / aspect_x
    fit = cam.sensor_fit
    if fit == "AUTO":
        fit = "HORIZONTAL" if aspect_x * width >= aspect_y * height else "VERTICAL"
        sensor = cam.sensor_width
    else:
        sensor = cam.sensor_height if fit == "VERTICAL" else cam.sensor_width
    viewfac = width if fit == "HORIZONTAL" else ycor * height
    pixsize = sensor / cam.lens / viewfac
    dx = cam.shift_x * viewfac
    dy = cam.shift_y * viewfac
    x0, x1 = -0.5 * width + dx, 0.5 * width + dx
    y0, y1 = -0.5 * ycor * height + dy, 0.5 * ycor * height + dy
    return (x0 * pixsize, x1 * pixsize, y0 * pixsize, y1 * pixsize)


def rigid(matrix) -> np.ndarray:
    """World matrix with its rotation columns normalised (Blender ignores camera scale)."""
    m = np.array(matrix, dtype=np.float64)
    for j in range(3):
        n = np.linalg.norm(m[:3, j])
        if n < 1e-300:
            raise ExportError("camera: its object matrix has a zero-length axis (scale 0)")
        m[:3, j] /= n
    return m


def export_camera(scene, camera_object, report: ExportReport, depsgraph=None):
    """Build the tracer camera for ``scene`` seen through ``camera_object``.

    Raises
    ------
    ExportError
        No camera, not a perspective camera, zero resolution, lens or sensor size.
    """
    from ...tracer.scene.model import Camera

    if camera_object is None:
        raise ExportError(f"scene '{scene.name}' has no active camera (Scene Properties > Camera)")
    if camera_object.type != "CAMERA":
        raise ExportError(f"scene '{scene.name}': the active camera '{camera_object.name}' is a "
                          f"{camera_object.type.lower()} object, not a camera")
    cam = camera_object.data
    owner = f"camera '{camera_object.name}'"
    if cam.type != "PERSP":
        raise ExportError(f"{owner} is {cam.type.lower()}; Sampling Lab renders perspective cameras only "
                          "(Camera Properties > Lens > Type)")
    width, height = render_resolution(scene.render)
    if width < 1 or height < 1:
        raise ExportError(f"scene '{scene.name}': render resolution {width}x{height} has no pixels "
                          "(Output Properties > Format)")
    if not (cam.lens > 0 and cam.sensor_width > 0 and cam.sensor_height > 0):
        raise ExportError(f"{owner}: lens {cam.lens} mm / sensor {cam.sensor_width}x{cam.sensor_height} mm "
                          "must be positive")
    r = scene.render
    if not (r.pixel_aspect_x > 0 and r.pixel_aspect_y > 0):
        raise ExportError(f"scene '{scene.name}': pixel aspect {r.pixel_aspect_x}:{r.pixel_aspect_y} must be positive")
    rect = film_rect(cam, width, height, r.pixel_aspect_x, r.pixel_aspect_y)
    to_world = rigid(camera_object.matrix_world)
    if r.use_border:
        report.add(f"scene '{scene.name}'", "render region (border) ignored: the full frame is rendered")
    if cam.stereo and scene.render.use_multiview:
        report.add(owner, "stereoscopy ignored: one view is rendered")

    aperture_radius, focus = 0.0, 1.0
    dof = cam.dof
    if dof.use_dof:
        scale = scene.unit_settings.scale_length or 1.0
        if dof.aperture_fstop <= 0:
            raise ExportError(f"{owner}: depth of field f-stop {dof.aperture_fstop} must be positive")
        aperture_radius = 0.5 * (cam.lens * 1e-3) / dof.aperture_fstop / scale
        if dof.focus_object is not None:
            target = np.array(dof.focus_object.matrix_world.translation, dtype=np.float64)
            forward = -to_world[:3, 2]
            focus = float(abs(np.dot(target - to_world[:3, 3], forward)))
        else:
            focus = float(dof.focus_distance)
        if focus <= 1e-9:
            raise ExportError(f"{owner}: depth of field focus distance {focus:g} must be positive")
        if dof.aperture_blades >= 3:
            report.add(owner, f"{dof.aperture_blades}-blade aperture rendered as a circular aperture")
        if abs(dof.aperture_ratio - 1.0) > 1e-6:
            report.add(owner, "anamorphic aperture ratio ignored: the aperture is circular")
    return Camera(to_world=to_world, width=width, height=height, film_rect=rect,
                  aperture_radius=aperture_radius, focus_distance=focus)
