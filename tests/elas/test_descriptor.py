"""bvs.elas.descriptor: the SIMD descriptor/texture kernel against a plain numpy reference."""

from __future__ import annotations

import numpy as np
import pytest

from bvs.elas import descriptor as D


def _reference(img):
    """Sobel, 8-bit mapping, 16 samples and texture, written out in numpy."""
    x = img.astype(np.int32)
    h, w = x.shape
    p = np.pad(x, 1, mode="edge")

    def at(dy, dx):
        return p[1 + dy:1 + dy + h, 1 + dx:1 + dx + w]

    rx = (at(-1, -1) + 2 * at(0, -1) + at(1, -1)) - (at(-1, 1) + 2 * at(0, 1) + at(1, 1))
    ry = (at(-1, -1) + 2 * at(-1, 0) + at(-1, 1)) - (at(1, -1) + 2 * at(1, 0) + at(1, 1))
    du = np.clip((rx >> 2) + 128, 0, 255)
    dv = np.clip((ry >> 2) + 128, 0, 255)
    desc = np.zeros((h, w, 16), np.uint8)
    b = D.BORDER
    if h > 2 * b and w > 2 * b:
        for k, (src, (dx, dy)) in enumerate([(du, o) for o in D.DU_OFFSETS]
                                            + [(dv, o) for o in D.DV_OFFSETS]):
            desc[b:h - b, b:w - b, k] = src[b + dy:h - b + dy, b + dx:w - b + dx]
    tex = np.abs(desc.astype(np.int32) - 128).sum(axis=2).astype(np.int32)
    return desc, tex


# widths exercise the 32- and 16-pixel blocks, the overlapping last block and the scalar
# columns of images narrower than 22 px
@pytest.mark.parametrize("shape", [(16, 16), (16, 21), (17, 22), (20, 37), (19, 70), (21, 91),
                                   (24, 134), (18, 200)])
@pytest.mark.parametrize("kind", ["random", "binary"])
def test_descriptor_and_texture_match_numpy(shape, kind):
    rng = np.random.default_rng(sum(shape))
    if kind == "random":
        img = rng.integers(0, 256, shape, dtype=np.uint8)
    else:  # extreme gradients: the 8-bit mapping clamps at 0 and 255
        img = (rng.integers(0, 2, shape) * 255).astype(np.uint8)
    desc_ref, tex_ref = _reference(img)
    # garbage in the output buffers: every byte must be written
    out = (np.full(shape + (16,), 77, np.uint8), np.full(shape, -5, np.int32))
    desc, tex = D.descriptor_and_texture(img, out)
    np.testing.assert_array_equal(desc, desc_ref)
    np.testing.assert_array_equal(tex, tex_ref)
    np.testing.assert_array_equal(D.texture(desc), tex_ref)


def test_texture_is_2048_at_the_border():
    img = np.random.default_rng(0).integers(0, 256, (30, 40), dtype=np.uint8)
    _, tex = D.descriptor_and_texture(img)
    b = D.BORDER
    assert (tex[:b] == 2048).all() and (tex[-b:] == 2048).all()
    assert (tex[:, :b] == 2048).all() and (tex[:, -b:] == 2048).all()


def test_out_arrays_must_fit():
    img = np.zeros((20, 30), np.uint8)
    bad = np.zeros((20, 60, 16), np.uint8)[:, ::2]          # a strided view
    with pytest.raises(ValueError, match="C-contiguous"):
        D.descriptor_and_texture(img, (bad, np.zeros((20, 30), np.int32)))

