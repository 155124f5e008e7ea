"""Array views that skip Numba's reference counting, for the render kernel.

Every compiled function that receives an array increments its reference count
on entry and decrements it on return (an atomic add on the array's MemInfo),
also when it is inlined; with the scene arrays shared by all render threads
these atomics contend for one cache line per array.  ``borrowed(x)`` returns
``x`` (an array, or a tuple or named tuple of arrays and scalars, nested) with
the MemInfo pointer of every array set to NULL, which Numba's incref/decref skip:
the data, shape and strides are the same.  The caller must keep the original
arrays alive while the views are in use (a kernel argument is alive for the
whole call) and must not return a view to Python or allocate through it.
"""
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


def _without_meminfo(builder, ty, value):
    if isinstance(ty, types.Array):
        # Field 0 of Numba's array struct is the MemInfo pointer.
        return builder.insert_value(value, cgutils.get_null_value(value.type.elements[0]), 0)
    if isinstance(ty, types.BaseTuple):
        for i, t in enumerate(ty.types):
            value = builder.insert_value(value, _without_meminfo(builder, t, builder.extract_value(value, i)), i)
    return value


@intrinsic
def borrowed(typingctx, x):
    """``x`` with the reference counting of its arrays switched off (see the module)."""
    def codegen(context, builder, signature, args):
        return _without_meminfo(builder, signature.args[0], args[0])
    return x(x), codegen
