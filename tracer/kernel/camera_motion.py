"""Camera motion and the path sample's time.

A moving camera has its camera-to-world matrix at shutter open (``to_world``)
and at close (``to_world_close``).  As Cycles does for camera and object
motion (``transform_motion_decompose`` / ``transform_motion_array_interpolate``),
each matrix is decomposed into a translation T, a rotation (unit quaternion q)
and the remaining scale/shear part S (M = T R(q) S, the polar decomposition of
the 3x3 part); at the fraction s of the shutter T and S are blended linearly
and q by spherical linear interpolation along the shorter arc (Cycles'
``quat_interpolate``, with its normalized linear blend where cos(theta) > 0.9995).
A camera turning about its axis thus turns at a constant rate, where a linear
blend of the matrices would shrink the view half way.

The kernel functions here are chosen by Numba from the type of ``motion``
(:mod:`tracer.geometry.motion`): with None (a scene without motion) they are
exactly the reads of a static scene.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.extending import overload

from ..geometry.motion import is_moving
from .layout import LY_TIME
from .motion_arrays import (CM_COS, CM_MOVES, CM_Q0, CM_Q1, CM_QPERP, CM_S0, CM_S1, CM_T0, CM_T1, CM_THETA,
                            SLERP_LINEAR_COS)
from .scene_arrays import (CAM_M00, CAM_M01, CAM_M02, CAM_M03, CAM_M10, CAM_M11, CAM_M12, CAM_M13, CAM_M20, CAM_M21,
                           CAM_M22, CAM_M23)

def camera_matrix_at(cm, s) -> np.ndarray:
    """The (4, 4) camera-to-world matrix at the fraction ``s`` of the shutter, in
    numpy (the kernel's :func:`camera_to_world` computes the same per ray)."""
    q = _quaternion_at(cm, s)
    m = np.eye(4)
    m[:3, :3] = np.array(_rotation(q)).reshape(3, 3) @ _blend(cm, CM_S0, CM_S1, 9, s).reshape(3, 3)
    m[:3, 3] = _blend(cm, CM_T0, CM_T1, 3, s)
    return m


def _blend(cm, a, b, n, s):
    return np.array([cm[a + k] + s * (cm[b + k] - cm[a + k]) for k in range(n)])


_JIT = dict(cache=True, nogil=True, inline="always")


@njit(**_JIT)
def _lerp3(c, a, b, k, s):
    """Slots a + k .. a + k + 2 blended towards b + k .. at s."""
    return (c[a + k] + s * (c[b + k] - c[a + k]), c[a + k + 1] + s * (c[b + k + 1] - c[a + k + 1]),
            c[a + k + 2] + s * (c[b + k + 2] - c[a + k + 2]))


@njit(**_JIT)
def _quaternion_at(c, s):
    """Cycles' quat_interpolate of the slots' q0 and q1 at s."""
    if c[CM_COS] > SLERP_LINEAR_COS:
        w = (1.0 - s) * c[CM_Q0] + s * c[CM_Q1]
        x = (1.0 - s) * c[CM_Q0 + 1] + s * c[CM_Q1 + 1]
        y = (1.0 - s) * c[CM_Q0 + 2] + s * c[CM_Q1 + 2]
        z = (1.0 - s) * c[CM_Q0 + 3] + s * c[CM_Q1 + 3]
        n = math.sqrt(w * w + x * x + y * y + z * z)
        return w / n, x / n, y / n, z / n
    th = c[CM_THETA] * s
    ct = math.cos(th)
    st = math.sin(th)
    return (c[CM_Q0] * ct + c[CM_QPERP] * st, c[CM_Q0 + 1] * ct + c[CM_QPERP + 1] * st,
            c[CM_Q0 + 2] * ct + c[CM_QPERP + 2] * st, c[CM_Q0 + 3] * ct + c[CM_QPERP + 3] * st)


@njit(**_JIT)
def _rotation(q):
    """Row-major 3x3 rotation matrix of the unit quaternion q = (w, x, y, z)."""
    w, x, y, z = q
    return (1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y),
            2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x),
            2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y))


def _static(motion):
    """Whether ``motion`` (None or the kernel's scene struct) is the type of a scene that does not move."""
    return not is_moving(motion)


def path_time(motion, layout, ubuf):
    """The path sample's time: the fraction s in [0, 1) of the shutter interval
    drawn in the layout's time dimension (0 for a scene without motion)."""
    raise NotImplementedError("compiled only (numba overload)")


@overload(path_time, inline="always")
def _path_time(motion, layout, ubuf):
    if _static(motion):
        return lambda motion, layout, ubuf: 0.0

    def moving(motion, layout, ubuf):
        return ubuf[layout[LY_TIME]]
    return moving


@njit(**_JIT)
def _at_open(cam, ox, oy, dx, dy, dz):
    """The camera matrix (at shutter open) applied to the origin and direction."""
    o = (cam[CAM_M00] * ox + cam[CAM_M01] * oy + cam[CAM_M03], cam[CAM_M10] * ox + cam[CAM_M11] * oy + cam[CAM_M13],
         cam[CAM_M20] * ox + cam[CAM_M21] * oy + cam[CAM_M23])
    d = (cam[CAM_M00] * dx + cam[CAM_M01] * dy + cam[CAM_M02] * dz,
         cam[CAM_M10] * dx + cam[CAM_M11] * dy + cam[CAM_M12] * dz,
         cam[CAM_M20] * dx + cam[CAM_M21] * dy + cam[CAM_M22] * dz)
    return o, d


def camera_to_world(cam, motion, s, ox, oy, dx, dy, dz):
    """The camera-space ray origin (ox, oy, 0) and direction (dx, dy, dz) in
    world space at time ``s``: (origin, direction), the direction not normalized."""
    raise NotImplementedError("compiled only (numba overload)")


@overload(camera_to_world, inline="always")
def _camera_to_world(cam, motion, s, ox, oy, dx, dy, dz):
    if _static(motion):
        def static(cam, motion, s, ox, oy, dx, dy, dz):
            return _at_open(cam, ox, oy, dx, dy, dz)
        return static

    def moving(cam, motion, s, ox, oy, dx, dy, dz):
        c = motion.cam_motion
        if c[CM_MOVES] == 0.0:
            return _at_open(cam, ox, oy, dx, dy, dz)
        r = _rotation(_quaternion_at(c, s))
        s00, s01, s02 = _lerp3(c, CM_S0, CM_S1, 0, s)
        s10, s11, s12 = _lerp3(c, CM_S0, CM_S1, 3, s)
        s20, s21, s22 = _lerp3(c, CM_S0, CM_S1, 6, s)
        m00 = r[0] * s00 + r[1] * s10 + r[2] * s20
        m01 = r[0] * s01 + r[1] * s11 + r[2] * s21
        m02 = r[0] * s02 + r[1] * s12 + r[2] * s22
        m10 = r[3] * s00 + r[4] * s10 + r[5] * s20
        m11 = r[3] * s01 + r[4] * s11 + r[5] * s21
        m12 = r[3] * s02 + r[4] * s12 + r[5] * s22
        m20 = r[6] * s00 + r[7] * s10 + r[8] * s20
        m21 = r[6] * s01 + r[7] * s11 + r[8] * s21
        m22 = r[6] * s02 + r[7] * s12 + r[8] * s22
        tx, ty, tz = _lerp3(c, CM_T0, CM_T1, 0, s)
        o = (m00 * ox + m01 * oy + tx, m10 * ox + m11 * oy + ty, m20 * ox + m21 * oy + tz)
        d = (m00 * dx + m01 * dy + m02 * dz, m10 * dx + m11 * dy + m12 * dz, m20 * dx + m21 * dy + m22 * dz)
        return o, d
    return moving
