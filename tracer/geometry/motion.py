"""What the kernel reads of a triangle at a time of the shutter.

Scenes with motion carry, besides the triangles at shutter open (``tri_v``,
``tri_n``), their corners and shading normals at shutter close
(:class:`tracer.kernel.kernel_args.MotionArgs`, whose fields the kernel's scene
struct then has: a MovingSceneArgs); a path sample's triangles are
those linearly interpolated at its time s in [0, 1] (the fraction of the
shutter interval), as Cycles interpolates deformation motion
(``ATTR_STD_MOTION_VERTEX_POSITION``, a linear blend of the two motion steps
around the ray's time).  The functions take ``motion``: the kernel's scene
struct, or None (the light objects' tree, which never moves).

Each function here is chosen by Numba from the type of ``motion`` when the
kernel compiles (:func:`numba.extending.overload`): for None or a static scene's
SceneArgs it is exactly the read of a static scene, so such scenes run the
kernel they ran before motion existed (the same arithmetic, no test per ray); with a MovingSceneArgs it
interpolates.  A moving scene whose meshes do not move (only its camera does)
has an empty ``tri_v1`` and reads the static triangles.
"""
import math
import warnings

from numba.core.errors import NumbaIRAssumptionWarning
from numba.extending import overload

from .triangle import _lerp, intersect_moving_triangle, intersect_triangle

# Inlining the overloads below (inline="always") into the kernels makes Numba warn, once per
# inlined call while it compiles, that a renamed closure variable "is not in scope"
# (NumbaIRAssumptionWarning): its IR check of the inlined copy, harmless; not a user's
# business on a first compile.
warnings.filterwarnings("ignore", category=NumbaIRAssumptionWarning,
                        message=r"variable '_[\w.]+__locals__[\w.]+' is not in scope")


def is_moving(motion_type) -> bool:
    """Whether a Numba type is that of a moving scene's struct: one with the
    shutter-close arrays (``tri_v1``, ``tri_n1``, ``tri_moves``, ``cam_motion``)
    of :class:`tracer.kernel.kernel_args.MotionArgs` (a MovingSceneArgs)."""
    return "tri_v1" in getattr(motion_type, "fields", ())


def motion_of(scene):
    """What the kernel passes as ``motion``: None for a static scene's struct (so
    that nothing more than before is passed to the traversal), the struct
    itself for a moving one."""
    raise NotImplementedError("compiled only (numba overload)")


@overload(motion_of, inline="always")
def _motion_of(scene):
    if is_moving(scene):
        return lambda scene: scene
    return lambda scene: None


def _static(motion):
    """Whether ``motion`` (None or the kernel's scene struct) is the type of a scene that does not move."""
    return not is_moving(motion)


def triangle_hit(tri_v, motion, s, i, kx, ky, kz, sx, sy, sz, ox, oy, oz, t_max):
    """Intersect the prepared ray with triangle ``i`` at time ``s``
    (:func:`tracer.geometry.triangle.intersect_triangle`)."""
    raise NotImplementedError("compiled only (numba overload)")


@overload(triangle_hit, inline="always")
def _triangle_hit(tri_v, motion, s, i, kx, ky, kz, sx, sy, sz, ox, oy, oz, t_max):
    if _static(motion):
        def hit(tri_v, motion, s, i, kx, ky, kz, sx, sy, sz, ox, oy, oz, t_max):
            return intersect_triangle(tri_v, i, kx, ky, kz, sx, sy, sz, ox, oy, oz, t_max)
        return hit

    def moving_hit(tri_v, motion, s, i, kx, ky, kz, sx, sy, sz, ox, oy, oz, t_max):
        if motion.tri_v1.shape[0] == 0:
            return intersect_triangle(tri_v, i, kx, ky, kz, sx, sy, sz, ox, oy, oz, t_max)
        return intersect_moving_triangle(tri_v, motion.tri_v1, s, i, kx, ky, kz, sx, sy, sz, ox, oy, oz, t_max)
    return moving_hit


def interpolated(a, which, motion, s, tri, b0, b1, b2):
    """Barycentric interpolation of the three corners (columns 0-2, 3-5, 6-8) of
    row ``tri`` of a (T, 9) corner table at time ``s``: ``which`` 0 for the
    corners (``tri_v``, at close ``motion.tri_v1``), 1 for the shading normals
    (``tri_n``, at close ``motion.tri_n1``)."""
    raise NotImplementedError("compiled only (numba overload)")


@overload(interpolated, inline="always")
def _interpolated(a, which, motion, s, tri, b0, b1, b2):
    if _static(motion):
        def static(a, which, motion, s, tri, b0, b1, b2):
            return (b0 * a[tri, 0] + b1 * a[tri, 3] + b2 * a[tri, 6],
                    b0 * a[tri, 1] + b1 * a[tri, 4] + b2 * a[tri, 7],
                    b0 * a[tri, 2] + b1 * a[tri, 5] + b2 * a[tri, 8])
        return static

    def moving(a, which, motion, s, tri, b0, b1, b2):
        a1 = motion.tri_v1 if which == 0 else motion.tri_n1
        if a1.shape[0] == 0:
            a1 = a
        return (b0 * _lerp(a[tri, 0], a1[tri, 0], s) + b1 * _lerp(a[tri, 3], a1[tri, 3], s)
                + b2 * _lerp(a[tri, 6], a1[tri, 6], s),
                b0 * _lerp(a[tri, 1], a1[tri, 1], s) + b1 * _lerp(a[tri, 4], a1[tri, 4], s)
                + b2 * _lerp(a[tri, 7], a1[tri, 7], s),
                b0 * _lerp(a[tri, 2], a1[tri, 2], s) + b1 * _lerp(a[tri, 5], a1[tri, 5], s)
                + b2 * _lerp(a[tri, 8], a1[tri, 8], s))
    return moving


def face_normal(tri_ng, tri_v, motion, s, tri):
    """The unit geometric normal of triangle ``tri`` at time ``s`` (right-hand
    rule of its corners): ``tri_ng``'s row, or for a moving triangle the
    normalized cross product of its interpolated edges."""
    raise NotImplementedError("compiled only (numba overload)")


@overload(face_normal, inline="always")
def _face_normal(tri_ng, tri_v, motion, s, tri):
    if _static(motion):
        def static(tri_ng, tri_v, motion, s, tri):
            return tri_ng[tri, 0], tri_ng[tri, 1], tri_ng[tri, 2]
        return static

    def moving(tri_ng, tri_v, motion, s, tri):
        v1 = motion.tri_v1
        if v1.shape[0] == 0 or motion.tri_moves[tri] == 0:
            return tri_ng[tri, 0], tri_ng[tri, 1], tri_ng[tri, 2]
        p0x = _lerp(tri_v[tri, 0], v1[tri, 0], s)
        p0y = _lerp(tri_v[tri, 1], v1[tri, 1], s)
        p0z = _lerp(tri_v[tri, 2], v1[tri, 2], s)
        ex = _lerp(tri_v[tri, 3], v1[tri, 3], s) - p0x
        ey = _lerp(tri_v[tri, 4], v1[tri, 4], s) - p0y
        ez = _lerp(tri_v[tri, 5], v1[tri, 5], s) - p0z
        fx = _lerp(tri_v[tri, 6], v1[tri, 6], s) - p0x
        fy = _lerp(tri_v[tri, 7], v1[tri, 7], s) - p0y
        fz = _lerp(tri_v[tri, 8], v1[tri, 8], s) - p0z
        nx = ey * fz - ez * fy
        ny = ez * fx - ex * fz
        nz = ex * fy - ey * fx
        n = math.sqrt(nx * nx + ny * ny + nz * nz)
        if not n > 0.0:
            return tri_ng[tri, 0], tri_ng[tri, 1], tri_ng[tri, 2]
        return nx / n, ny / n, nz / n
    return moving
