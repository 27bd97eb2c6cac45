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


def _features(context) -> set[str]:
    """The target features numba compiles for (e.g. ``{"+avx2", "+avx512bw", ...}``)."""
    try:
        return set(str(context.codegen()._tm_features).split(","))
    except AttributeError:  # another numba codegen: the portable path
        return set()


def _sad4_codegen(context, builder, signature, args):
    """Four 64-byte SADs packed into one int64 (16 bits each, every sum <= 16320)."""
    i8, i32, i64 = ir.IntType(8), ir.IntType(32), ir.IntType(64)
    v64 = ir.VectorType(i8, 64)

    def load(k, off):
        ary = context.make_array(signature.args[k])(context, builder, args[k])
        return builder.load(builder.bitcast(builder.gep(ary.data, [off]), v64.as_pointer()),
                            align=1)

    a = load(0, args[1])
    feats = _features(context)
    lanes = []
    for q in range(4):
        off = builder.add(args[3], builder.mul(args[4], ir.Constant(i64, q)))
        b = load(2, off)
        if "+avx512bw" in feats:  # one vpsadbw: 8 partial sums (each <= 2040)
            fnty = ir.FunctionType(ir.VectorType(i64, 8), [v64, v64])
            fn = cgutils.get_or_insert_function(builder.module, fnty,
                                                "llvm.x86.avx512.psad.bw.512")
            part = builder.call(fn, [a, b])
        elif "+avx2" in feats:  # two: 4 partial sums (each <= 4080)
            half = ir.VectorType(i8, 32)
            fnty = ir.FunctionType(ir.VectorType(i64, 4), [half, half])
            fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.x86.avx2.psad.bw")
            ps = []
            for k in (0, 1):
                idx = ir.Constant(ir.VectorType(i32, 32), list(range(32 * k, 32 * k + 32)))
                ps.append(builder.call(fn, [builder.shuffle_vector(a, a, idx),
                                            builder.shuffle_vector(b, b, idx)]))
            part = builder.add(ps[0], ps[1])
        else:  # portable: the whole sum in one lane
            gt = builder.icmp_unsigned(">", a, b)
            diff = builder.sub(builder.select(gt, a, b), builder.select(gt, b, a))
            wide = ir.VectorType(i32, 64)
            fnty = ir.FunctionType(i32, [wide])
            fn = cgutils.get_or_insert_function(builder.module, fnty,
                                                "llvm.vector.reduce.add.v64i32")
            s = builder.zext(builder.call(fn, [builder.zext(diff, wide)]), i64)
            part = builder.insert_element(ir.Constant(ir.VectorType(i64, 1), [0]), s,
                                          ir.Constant(i32, 0))
        lanes.append(part)
    n = lanes[0].type.count
    vt = lanes[0].type
    packed = lanes[0]
    for q in (1, 2, 3):
        packed = builder.or_(packed, builder.shl(lanes[q], ir.Constant(vt, [16 * q] * n)))
    if n == 1:
        return builder.extract_element(packed, ir.Constant(i32, 0))
    fnty = ir.FunctionType(i64, [vt])
    fn = cgutils.get_or_insert_function(builder.module, fnty, f"llvm.vector.reduce.add.v{n}i64")
    return builder.call(fn, [packed])


@intrinsic
def sad64x4(typingctx, a, ia, b, ib, stride):
    """SADs of ``a.flat[ia:ia+64]`` against ``b.flat[ib + q*stride:][:64]``, q = 0..3.

    Returned packed in one int64: SAD q in bits ``16q .. 16q+15``. Where the target has
    AVX-512BW (AVX2) the partial sums of ``vpsadbw`` are packed before one horizontal
    reduction, which is what makes four SADs cheaper than four :func:`sad64`.
    """
    return types.int64(a, types.int64, b, types.int64, types.int64), _sad4_codegen


def _copy16_codegen(context, builder, signature, args):
    v16 = ir.VectorType(ir.IntType(8), 16)
    ptrs = []
    for k in (0, 2):
        ary = context.make_array(signature.args[k])(context, builder, args[k])
        ptrs.append(builder.bitcast(builder.gep(ary.data, [args[k + 1]]), v16.as_pointer()))
    builder.store(builder.load(ptrs[0], align=1), ptrs[1], align=1)
    return context.get_dummy_value()


@intrinsic
def copy16(typingctx, a, ia, b, ib):
    """``b.flat[ib:ib+16] = a.flat[ia:ia+16]`` (uint8) as one 16-byte load and store."""
    return types.void(a, types.int64, b, types.int64), _copy16_codegen
