"""The slab test of four boxes at once, in LLVM vector instructions.

A node of the 4-wide BVH (:mod:`tracer.geometry.bvh`) stores its children's boxes lane
by lane (24 float64: min x, y, z, then max x, y, z, four lanes each), so one
``<4 x double>`` load fetches one bound of all four.  :func:`slab4` does for
the four boxes what the scalar slab test does for one (Williams et al. 2005;
pbrt-v4 §6.1.2, Bounds3::IntersectP), with the same operations in the same
order, so each lane's result is bit for bit the scalar one:

    t0 = max over the axes of the near distances, starting from t_min, where a NaN
         (0 * inf: a ray lying in a face) is ignored: t0 = near if near > t0 else t0;
    t1 = likewise the min of the far distances, starting from t_max;
    hit  = t0 <= t1 * SLAB_INFLATE (far distances inflated by 1 + 2 gamma(3)).

It returns the entry distance t0 of each lane, +inf where the ray misses the
box.  Numba does not vectorize the scalar form (its min/max with this NaN rule
compile to scalar selects), hence the hand-written vector IR.
"""
import math

from llvmlite import ir
from numba import types
from numba.extending import intrinsic

LANES = 4
# Far slab distances are scaled by 1 + 2 gamma(3) (pbrt-v4 §6.1.2, Bounds3::IntersectP), so
# that rounding in the distances never rejects a ray that meets a box's corner or face.
SLAB_INFLATE = 1.0000000000004
# Columns of a node row: LO + 4 a + lane (a = 0, 1, 2: x, y, z) and HI + 4 a + lane.
LO, HI = 0, 12
ROW = 24

_F64 = ir.DoubleType()
_V4 = ir.VectorType(_F64, LANES)


def _splat(builder, x):
    v = ir.Constant(_V4, ir.Undefined)
    for k in range(LANES):
        v = builder.insert_element(v, x, ir.Constant(ir.IntType(32), k))
    return v


@intrinsic
def slab4(typingctx, bounds, node, cn0, cn1, cn2, cf0, cf1, cf2, ox, oy, oz, inv0, inv1, inv2, t_min, t_max):
    """Entry distances (t0 per lane, inf on a miss) of the ray o + t d,
    t_min <= t <= t_max, into the four boxes of row ``node`` of ``bounds``
    (a C-contiguous (N, 24) float64 array); ``cn*``/``cf*``: the first column of
    the near/far bound per axis (LO + 4 a or HI + 4 a, by the sign of inv_a);
    ``inv*``: the reciprocal direction (see bvh.safe_inverse).  No bounds check."""
    if not (isinstance(bounds, types.Array) and bounds.ndim == 2 and bounds.layout == "C"
            and bounds.dtype == types.float64):
        return None                 # the row arithmetic below assumes a C-contiguous float64 table
    if not all(isinstance(a, types.Integer) for a in (node, cn0, cn1, cn2, cf0, cf1, cf2)):
        return None
    if not all(isinstance(a, types.Float) for a in (ox, oy, oz, inv0, inv1, inv2, t_min, t_max)):
        return None
    ret = types.UniTuple(types.float64, LANES)
    sig = ret(bounds, node, cn0, cn1, cn2, cf0, cf1, cf2, ox, oy, oz, inv0, inv1, inv2, t_min, t_max)

    def codegen(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        i64 = ir.IntType(64)
        row = builder.mul(args[1], ir.Constant(i64, ROW))

        def load(col):
            ptr = builder.gep(ary.data, [builder.add(row, col)])
            return builder.load(builder.bitcast(ptr, _V4.as_pointer()), align=8)

        origin = [_splat(builder, args[8 + a]) for a in range(3)]
        inv = [_splat(builder, args[11 + a]) for a in range(3)]
        t0 = _splat(builder, args[14])
        t1 = _splat(builder, args[15])
        for a in range(3):
            near = builder.fmul(builder.fsub(load(args[2 + a]), origin[a]), inv[a])
            t0 = builder.select(builder.fcmp_ordered(">", near, t0), near, t0)
        for a in range(3):
            far = builder.fmul(builder.fsub(load(args[5 + a]), origin[a]), inv[a])
            t1 = builder.select(builder.fcmp_ordered("<", far, t1), far, t1)
        hit = builder.fcmp_ordered("<=", t0, builder.fmul(t1, _splat(builder, ir.Constant(_F64, SLAB_INFLATE))))
        entry = builder.select(hit, t0, _splat(builder, ir.Constant(_F64, math.inf)))
        lanes = [builder.extract_element(entry, ir.Constant(ir.IntType(32), k)) for k in range(LANES)]
        return context.make_tuple(builder, ret, lanes)

    return sig, codegen
