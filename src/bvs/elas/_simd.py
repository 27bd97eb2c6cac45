"""SIMD sum of absolute differences for numba kernels.

``sad16(a, i, b, j)`` is the SAD of the 16 bytes at flat offsets ``i`` of ``a`` and ``j``
of ``b`` (C-contiguous uint8 arrays of any dimension); ``sad64`` of 64 bytes. They are
written as portable LLVM vector IR (unsigned max - min, widened, reduced) which the x86
backend turns into ``psadbw``: about ten times faster than a scalar loop. Offsets are
not bounds-checked: the callers guarantee them.
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


def _sad_codegen(n):
    def codegen(context, builder, signature, args):
        vt = ir.VectorType(ir.IntType(8), n)
        vecs = []
        for k in (0, 2):
            ary = context.make_array(signature.args[k])(context, builder, args[k])
            ptr = builder.gep(ary.data, [args[k + 1]])
            vecs.append(builder.load(builder.bitcast(ptr, vt.as_pointer()), align=1))
        a, b = vecs
        gt = builder.icmp_unsigned(">", a, b)
        diff = builder.sub(builder.select(gt, a, b), builder.select(gt, b, a))
        wide = ir.VectorType(ir.IntType(32), n)
        fnty = ir.FunctionType(ir.IntType(32), [wide])
        fn = cgutils.get_or_insert_function(builder.module, fnty,
                                            f"llvm.vector.reduce.add.v{n}i32")
        total = builder.call(fn, [builder.zext(diff, wide)])
        return builder.zext(total, ir.IntType(64))
    return codegen


@intrinsic
def sad16(typingctx, a, ia, b, ib):
    """SAD of ``a.flat[ia:ia+16]`` and ``b.flat[ib:ib+16]`` (uint8), as int64."""
    return types.int64(a, ia, b, ib), _sad_codegen(16)


@intrinsic
def sad64(typingctx, a, ia, b, ib):
    """SAD of ``a.flat[ia:ia+64]`` and ``b.flat[ib:ib+64]`` (uint8), as int64."""
    return types.int64(a, ia, b, ib), _sad_codegen(64)
