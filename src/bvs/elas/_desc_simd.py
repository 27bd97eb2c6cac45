"""Descriptor bytes and texture of 16 or 32 neighbouring pixels at once, for numba kernels.

``desc_block16(du, dv, off, w, desc, tex)`` fills the descriptors of the 16 pixels at flat
pixel offsets ``off .. off+15`` of the (H, W) Sobel maps ``du`` / ``dv`` (row width ``w``):
``desc.flat[16*(off+p) : 16*(off+p)+16]`` gets the 16 samples of
``descriptor.DU_OFFSETS`` / ``DV_OFFSETS`` around pixel ``off + p``, and
``tex.flat[off+p]`` (int32) their texture, the sum of ``|byte - 128|``. ``desc_block32``
does 32 pixels. Each sample offset is one unaligned 16 (32) byte load of a Sobel row; a
16 x 16 byte transpose by four rounds of byte / word / dword / qword interleaves (the
``punpck`` instructions, per 128-bit lane) turns the 16 sample vectors into the 16
pixels' descriptors. Portable LLVM vector IR: no target-specific intrinsic. Offsets are
not bounds-checked: the caller keeps every sample inside the image.
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

_I8, _I16, _I32, _I64 = ir.IntType(8), ir.IntType(16), ir.IntType(32), ir.IntType(64)


def _interleave(e, hi, lanes):
    """The shuffle mask of ``punpck{l,h}`` at element size ``e`` bytes, per 16-byte lane."""
    n = 16 * lanes
    mask = []
    for lane in range(lanes):
        base = 16 * lane + (8 if hi else 0)
        for c in range(8 // e):
            mask += [base + c * e + i for i in range(e)]
            mask += [n + base + c * e + i for i in range(e)]
    return mask


def _transpose(builder, vecs, lanes):
    """Vectors of 16 slots x (16*lanes) pixels -> 16 vectors whose lane l holds pixel 16l+i.

    The pairing is found by tracking (slot, pixel) labels, and the result is checked."""
    labels = [[(s, p) for p in range(16)] for s in range(16)]
    n = 16 * lanes
    for e in (1, 2, 4, 8):
        used, out_v, out_l = set(), [], []
        for i in range(16):
            if i in used:
                continue
            pix_i = {p for _, p in labels[i]}
            top_i = max(s for s, _ in labels[i])
            j = next(j for j in range(i + 1, 16) if j not in used
                     and {p for _, p in labels[j]} == pix_i
                     and min(s for s, _ in labels[j]) == top_i + 1)
            used |= {i, j}
            for hi in (False, True):
                m = _interleave(e, hi, lanes)
                out_v.append(builder.shuffle_vector(
                    vecs[i], vecs[j], ir.Constant(ir.VectorType(_I32, n), m)))
                # labels of lane 0 (every lane moves alike)
                both = labels[i] + labels[j]
                out_l.append([both[x] for x in _interleave(e, hi, 1)])
        vecs, labels = out_v, out_l
    for i, lab in enumerate(labels):
        assert lab == [(s, i) for s in range(16)], (i, lab)
    return vecs


def _codegen(lanes):
    n = 16 * lanes
    vty = ir.VectorType(_I8, n)

    def codegen(context, builder, signature, args):
        from .descriptor import DU_OFFSETS, DV_OFFSETS  # (descriptor imports this module)

        du, dv, off, w, desc, tex = args
        tys = signature.args
        src = {0: context.make_array(tys[0])(context, builder, du).data,
               1: context.make_array(tys[1])(context, builder, dv).data}
        vecs = []
        for which, offsets in ((0, DU_OFFSETS), (1, DV_OFFSETS)):
            for dx, dy in offsets:
                idx = builder.add(off, builder.add(builder.mul(w, ir.Constant(_I64, dy)),
                                                   ir.Constant(_I64, dx)))
                ptr = builder.bitcast(builder.gep(src[which], [idx]), vty.as_pointer())
                vecs.append(builder.load(ptr, align=1))
        # texture: sum over the 16 samples of |x - 128| (abs of x ^ 0x80 as a signed byte)
        sign = ir.Constant(vty, [0x80] * n)
        abs_fn = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(vty, [vty, ir.IntType(1)]), f"llvm.abs.v{n}i8")
        wide = ir.VectorType(_I16, n)
        total = None
        for vec in vecs:
            a = builder.call(abs_fn, [builder.xor(vec, sign), ir.Constant(ir.IntType(1), 0)])
            a = builder.zext(a, wide)
            total = a if total is None else builder.add(total, a)
        tptr = context.make_array(tys[5])(context, builder, tex).data
        tptr = builder.bitcast(builder.gep(tptr, [off]), ir.VectorType(_I32, n).as_pointer())
        builder.store(builder.zext(total, ir.VectorType(_I32, n)), tptr, align=1)
        # descriptors: transpose, then store lane l of vector i at pixel off + 16l + i
        out = _transpose(builder, vecs, lanes)
        dptr = context.make_array(tys[4])(context, builder, desc).data
        base = builder.mul(off, ir.Constant(_I64, 16))
        v16 = ir.VectorType(_I8, 16)
        for i, vec in enumerate(out):
            for lane in range(lanes):
                part = vec if lanes == 1 else builder.shuffle_vector(
                    vec, vec, ir.Constant(ir.VectorType(_I32, 16),
                                          list(range(16 * lane, 16 * lane + 16))))
                at = builder.add(base, ir.Constant(_I64, 16 * (16 * lane + i)))
                p = builder.bitcast(builder.gep(dptr, [at]), v16.as_pointer())
                builder.store(part, p, align=1)
        return context.get_dummy_value()
    return codegen


@intrinsic
def desc_block16(typingctx, du, dv, off, w, desc, tex):
    """Descriptors and texture of the 16 pixels at flat offsets ``off .. off+15``."""
    return types.void(du, dv, types.int64, types.int64, desc, tex), _codegen(1)


@intrinsic
def desc_block32(typingctx, du, dv, off, w, desc, tex):
    """Descriptors and texture of the 32 pixels at flat offsets ``off .. off+31``."""
    return types.void(du, dv, types.int64, types.int64, desc, tex), _codegen(2)


def _sobel_codegen(n):
    def codegen(context, builder, signature, args):
        img, off, w, du, dv = args
        tys = signature.args
        src = context.make_array(tys[0])(context, builder, img).data
        v8, v16 = ir.VectorType(_I8, n), ir.VectorType(_I16, n)

        def px(dy, dx):
            idx = builder.add(off, builder.add(builder.mul(w, ir.Constant(_I64, dy)),
                                               ir.Constant(_I64, dx)))
            ptr = builder.bitcast(builder.gep(src, [idx]), v8.as_pointer())
            return builder.zext(builder.load(ptr, align=1), v16)

        def tap3(x, y, z):  # x + 2y + z
            return builder.add(builder.add(x, z), builder.shl(y, ir.Constant(v16, [1] * n)))

        a, b, c = px(-1, -1), px(-1, 0), px(-1, 1)
        d, f = px(0, -1), px(0, 1)
        g, h, i = px(1, -1), px(1, 0), px(1, 1)
        rx = builder.sub(tap3(a, d, g), tap3(c, f, i))  # left minus right column
        ry = builder.sub(tap3(a, b, c), tap3(g, h, i))  # top minus bottom row
        lo, hi = ir.Constant(v16, [0] * n), ir.Constant(v16, [255] * n)
        for r, out, k in ((rx, du, 3), (ry, dv, 4)):
            m = builder.add(builder.ashr(r, ir.Constant(v16, [2] * n)),
                            ir.Constant(v16, [128] * n))
            m = builder.select(builder.icmp_signed("<", m, lo), lo, m)
            m = builder.select(builder.icmp_signed(">", m, hi), hi, m)
            dst = context.make_array(tys[k])(context, builder, out).data
            ptr = builder.bitcast(builder.gep(dst, [off]), v8.as_pointer())
            builder.store(builder.trunc(m, v8), ptr, align=1)
        return context.get_dummy_value()
    return codegen


@intrinsic
def sobel_block32(typingctx, img, off, w, du, dv):
    """``clamp((r >> 2) + 128, 0, 255)`` of both 3x3 Sobel responses for the 32 pixels at
    flat offsets ``off .. off+31`` of ``img`` (row width ``w``), into ``du`` and ``dv``:
    9 shifted row loads, 16-bit arithmetic (|r| <= 1020)."""
    return types.void(img, types.int64, types.int64, du, dv), _sobel_codegen(32)
