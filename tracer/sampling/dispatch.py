"""The one dispatch: calls into a sampler's compiled C entries by address.

Every sampler -- built-in or plug-in -- is reached the same way.  When a
context is made, :mod:`tracer.sampling.entries` compiles (once; then from the
Numba cache) three C-callable entries for the sampler's module -- one value,
a block of consecutive dimensions, and the sampler-wide sample index -- and
the context stores their addresses in ``ip[IP_FN_VALUE]``, ``ip[IP_FN_BLOCK]``
and ``ip[IP_FN_INDEX]``.  The kernels below call through those addresses, so
the renderer, ``points()`` and the viewer compile once for all samplers and
a sampler added later (a new module, a researcher's plug-in) needs no change
here.  The addresses are runtime values (never constants in the code), which
keeps these kernels cacheable (Numba's caching notes: only constant integers
turned into pointers defeat the cache).

C signatures (``cfunc``), arrays passed as (data pointer, length):

* value: ``float64(ip*, n_ip, tu*, n_tu, tf*, n_tf, px, py, index, dim, key)``
* block: ``void(ip*, n_ip, tu*, n_tu, tf*, n_tf, px, py, index, d0, count, key, out*)``
* index: ``uint64(ip*, n_ip, tu*, n_tu, tf*, n_tf, px, py, j)``
"""
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

_I64 = ir.IntType(64)
_F64 = ir.DoubleType()


def _array_ptr_len(context, builder, aty, value):
    ary = context.make_array(aty)(context, builder, value)
    return [ary.data, ary.nitems]


def _tables(context, builder, sig, args):
    out = []
    for k in range(4):      # ip, tu, tf: arrays 1..3 (arg 0 is the address)
        if k == 0:
            continue
        out += _array_ptr_len(context, builder, sig.args[k], args[k])
    return out


@intrinsic
def call_value(typingctx, addr, ip, tu, tf, px, py, index, dim, key):
    """``value(ip, tu, tf, px, py, index, dim, key)`` of the sampler whose C
    value entry is at ``addr``."""
    sig = types.float64(addr, ip, tu, tf, px, py, index, dim, key)

    def codegen(context, builder, signature, args):
        tabs = _tables(context, builder, signature, args)
        fnty = ir.FunctionType(_F64, [t.type for t in tabs] + [_I64] * 5)
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(fn, tabs + list(args[4:9]))

    return sig, codegen


@intrinsic
def call_block(typingctx, addr, ip, tu, tf, px, py, index, d0, count, key, out):
    """``block(ip, tu, tf, px, py, index, d0, count, key, out)`` of the sampler
    whose C block entry is at ``addr`` (fills ``out[:count]``)."""
    sig = types.void(addr, ip, tu, tf, px, py, index, d0, count, key, out)

    def codegen(context, builder, signature, args):
        tabs = _tables(context, builder, signature, args)
        out_ptr = _array_ptr_len(context, builder, signature.args[10], args[10])[0]
        fnty = ir.FunctionType(ir.VoidType(), [t.type for t in tabs] + [_I64] * 6 + [out_ptr.type])
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(fn, tabs + list(args[4:10]) + [out_ptr])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def call_index(typingctx, addr, ip, tu, tf, px, py, j):
    """``sample_index(ip, tu, tf, px, py, j)`` of the sampler whose C index
    entry is at ``addr``."""
    sig = types.uint64(addr, ip, tu, tf, px, py, j)

    def codegen(context, builder, signature, args):
        tabs = _tables(context, builder, signature, args)
        fnty = ir.FunctionType(_I64, [t.type for t in tabs] + [_I64] * 3)
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(fn, tabs + list(args[4:7]))

    return sig, codegen
