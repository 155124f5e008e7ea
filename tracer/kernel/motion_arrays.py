"""The motion arrays of a scene (:class:`tracer.kernel.kernel_args.MotionArgs`):
triangle corners and shading normals at shutter close, which triangles move,
and the camera's decomposed transforms at open and close
(:mod:`tracer.kernel.camera_motion`).  No Numba here."""
from __future__ import annotations

import math

import numpy as np

# Slots of the camera motion array (N_CM,).
CM_MOVES = 0           # 1: the camera moves (0: the matrix at open for every time)
CM_Q0 = 1              # 4: rotation at open, unit quaternion (w, x, y, z)
CM_QPERP = 5           # 4: the unit quaternion orthogonal to q0 in the plane of q0 and q1 (the slerp's second axis)
CM_Q1 = 9              # 4: rotation at close, on q0's side (q0 . q1 >= 0)
CM_COS = 13            # q0 . q1
CM_THETA = 14          # the angle between q0 and q1 (acos of CM_COS)
CM_S0 = 15             # 9: scale/shear part at open, row-major
CM_S1 = 24             # 9: at close
CM_T0 = 33             # 3: translation at open
CM_T1 = 36             # 3: at close
N_CM = 39
# Cycles' quat_interpolate blends linearly above this cosine.
SLERP_LINEAR_COS = 0.9995


def _decompose(m):
    """(q (w, x, y, z), S (3, 3), T (3,)) with m[:3, :3] = R(q) S, R a rotation:
    the polar decomposition by the SVD (U Σ V^T -> R = U V^T, S = V Σ V^T), the
    sign of a mirroring matrix put into S so that R is a proper rotation."""
    a = np.asarray(m, dtype=np.float64)[:3, :3]
    u, sig, vt = np.linalg.svd(a)
    r = u @ vt
    if np.linalg.det(r) < 0.0:
        r = -r
    s = r.T @ a
    from scipy.spatial.transform import Rotation
    x, y, z, w = Rotation.from_matrix(r).as_quat()
    return np.array([w, x, y, z]), s, np.asarray(m, dtype=np.float64)[:3, 3]


def camera_motion_array(to_world, to_world_close) -> np.ndarray:
    """The camera motion slots (CM_*) for the matrices at open and close
    (``to_world_close`` None: the camera does not move)."""
    cm = np.zeros(N_CM)
    if to_world_close is None:
        return cm
    q0, s0, t0 = _decompose(to_world)
    q1, s1, t1 = _decompose(to_world_close)
    cos = float(q0 @ q1)
    if cos < 0.0:                      # the shorter arc (transform_motion_decompose matches the signs)
        q1, cos = -q1, -cos
    cos = min(1.0, cos)
    perp = q1 - cos * q0
    norm = float(np.linalg.norm(perp))
    cm[CM_MOVES] = 1.0
    cm[CM_Q0:CM_Q0 + 4] = q0
    cm[CM_QPERP:CM_QPERP + 4] = perp / norm if norm > 0.0 else 0.0
    cm[CM_Q1:CM_Q1 + 4] = q1
    cm[CM_COS] = cos
    cm[CM_THETA] = math.acos(cos)
    cm[CM_S0:CM_S0 + 9] = s0.reshape(-1)
    cm[CM_S1:CM_S1 + 9] = s1.reshape(-1)
    cm[CM_T0:CM_T0 + 3] = t0
    cm[CM_T1:CM_T1 + 3] = t1
    return cm


