"""Label saves: mask and polygons as one unit, permissions kept, versions for conflicts."""

from __future__ import annotations

import json
import os
import stat
import threading

import cv2
import numpy as np
import pytest

from bvs.label import dataset as ds
from bvs.label import label_mask, store
from bvs.label.dataset import Frame

H, W = 24, 32
F = Frame("alpha", 30)


def rect(x0, y0, x1, y1, mode="include"):
    return {"mode": mode, "points": [[float(x0), float(y0)], [float(x1), float(y0)],
                                     [float(x1), float(y1)], [float(x0), float(y1)]]}


A = [rect(2, 10, 20, 23)]
B = [rect(5, 3, 30, 23), rect(0, 15, 31, 16, "exclude")]


def save(root, polys, **kw):
    return ds.write_label(root, F, label_mask((H, W), polys), polys, **kw)


def read_pair(root):
    mask = cv2.imread(str(ds.mask_path(root, F)), cv2.IMREAD_UNCHANGED)
    return mask, ds.read_polygons(root, F)


def in_step(root) -> bool:
    mask, polys = read_pair(root)
    return mask is not None and polys is not None and \
        np.array_equal(mask, label_mask((H, W), polys))


class Crash(BaseException):
    """Stands for the process dying (not an Exception: nothing may catch it)."""


def crash_on_replace(monkeypatch, which: int):
    """Make the ``which``-th os.replace of a save kill the 'process' before it runs."""
    calls = {"n": 0}
    real = os.replace

    def replace(src, dst):
        calls["n"] += 1
        if calls["n"] == which:
            raise Crash(f"crash before renaming {dst}")
        return real(src, dst)
    monkeypatch.setattr(store.os, "replace", replace)
    return calls


@pytest.mark.parametrize("which", [1, 2])
def test_crash_between_the_writes_never_leaves_the_pair_out_of_step(tmp_path, monkeypatch,
                                                                    which):
    save(tmp_path, A)
    old = read_pair(tmp_path)
    crash_on_replace(monkeypatch, which)
    with pytest.raises(Crash):
        save(tmp_path, B)
    monkeypatch.undo()
    png, doc = ds.mask_path(tmp_path, F), ds.polygons_path(tmp_path, F)
    if which == 1:          # crashed before the commit: the old pair, untouched
        assert store.check(png, doc)
        np.testing.assert_array_equal(read_pair(tmp_path)[0], old[0])
        assert read_pair(tmp_path)[1] == old[1]
    else:                   # crashed after the commit: new JSON, old PNG, detected ...
        assert not store.check(png, doc)
        assert ds.read_polygons(tmp_path, F) == B
    # ... and healed by the next reader (the server heals on start and on every load)
    ds.heal_labels(tmp_path)
    assert store.check(png, doc) and in_step(tmp_path)
    assert read_pair(tmp_path)[1] == (B if which == 2 else A)
    leftovers = list(png.parent.glob(".*.tmp"))
    store.clean_temporaries(png.parent, older_than=0)
    assert not list(png.parent.glob(".*.tmp")) and len(leftovers) <= 2


def test_first_save_crash_heals_to_a_mask(tmp_path, monkeypatch):
    crash_on_replace(monkeypatch, 2)
    with pytest.raises(Crash):
        save(tmp_path, B)
    monkeypatch.undo()
    assert not ds.mask_path(tmp_path, F).exists()
    assert ds.heal_label(tmp_path, F)
    assert in_step(tmp_path)


def test_no_crash_point_gives_a_half_pair(tmp_path, monkeypatch):
    """Whatever the order, a reader that heals sees either the old or the new label."""
    save(tmp_path, A)
    for which in (1, 2, 3):
        crash_on_replace(monkeypatch, which)
        try:
            save(tmp_path, B if which % 2 else A)
        except Crash:
            pass
        monkeypatch.undo()
        ds.heal_labels(tmp_path)
        assert in_step(tmp_path)


def test_mask_re_encoded_by_another_tool_is_still_in_step(tmp_path):
    save(tmp_path, A)
    png = ds.mask_path(tmp_path, F)
    cv2.imwrite(str(png), cv2.imread(str(png), cv2.IMREAD_UNCHANGED),
                [cv2.IMWRITE_PNG_COMPRESSION, 0])
    assert store.check(png, ds.polygons_path(tmp_path, F))
    assert not ds.heal_label(tmp_path, F)


def test_corrupted_polygons_json_is_not_healed_into_garbage(tmp_path):
    save(tmp_path, A)
    doc = ds.polygons_path(tmp_path, F)
    d = json.loads(doc.read_text())
    d["mask_sha256"] = d["pixels_sha256"] = "0" * 64
    d["polygons"] = "not a list"
    doc.write_text(json.dumps(d))
    with pytest.raises(store.BVSError, match="cannot restore"):
        ds.heal_label(tmp_path, F)
    assert ds.heal_labels(tmp_path) == []          # logged; the other frames still heal


def test_permissions_are_kept(tmp_path):
    save(tmp_path, A)
    png, doc = ds.mask_path(tmp_path, F), ds.polygons_path(tmp_path, F)
    os.chmod(png, 0o640)
    os.chmod(doc, 0o604)
    save(tmp_path, B)
    assert stat.S_IMODE(png.stat().st_mode) == 0o640
    assert stat.S_IMODE(doc.stat().st_mode) == 0o604



def test_healed_mask_keeps_its_mode(tmp_path, monkeypatch):
    save(tmp_path, A)
    png = ds.mask_path(tmp_path, F)
    os.chmod(png, 0o640)
    crash_on_replace(monkeypatch, 2)
    with pytest.raises(Crash):
        save(tmp_path, B)
    monkeypatch.undo()
    assert ds.heal_label(tmp_path, F) and in_step(tmp_path)
    assert stat.S_IMODE(png.stat().st_mode) == 0o640


def test_new_files_follow_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        save(tmp_path, A)
    finally:
        os.umask(old)
    for p in (ds.mask_path(tmp_path, F), ds.polygons_path(tmp_path, F)):
        assert stat.S_IMODE(p.stat().st_mode) == 0o640, p


def test_version_check(tmp_path):
    assert ds.label_version(tmp_path, F) == store.NO_LABEL
    v1 = save(tmp_path, A, expect=store.NO_LABEL)
    assert v1 == ds.label_version(tmp_path, F) != store.NO_LABEL
    with pytest.raises(store.StaleLabel, match="changed since you loaded it") as ei:
        save(tmp_path, B, expect=store.NO_LABEL)     # a second writer that loaded "no label"
    assert ei.value.current == v1
    assert ds.read_polygons(tmp_path, F) == A         # the first writer's label survives
    v2 = save(tmp_path, B, expect=v1)
    assert v2 != v1 and ds.read_polygons(tmp_path, F) == B
    assert save(tmp_path, B) == v2                    # no expectation: unconditional


def test_edit_by_another_tool_changes_the_version(tmp_path):
    v1 = save(tmp_path, A)
    png = ds.mask_path(tmp_path, F)
    cv2.imwrite(str(png), np.zeros((H, W), np.uint8))
    assert store.check(png, ds.polygons_path(tmp_path, F))   # newer mask: not "healed" away
    assert not ds.heal_label(tmp_path, F)
    assert not cv2.imread(str(png), 0).any()
    with pytest.raises(store.StaleLabel):
        save(tmp_path, B, expect=v1)


def test_concurrent_writers_with_the_same_version_one_wins(tmp_path):
    v0 = save(tmp_path, A)
    results = []
    barrier = threading.Barrier(4)

    def writer(polys):
        barrier.wait()
        try:
            results.append(save(tmp_path, polys, expect=v0))
        except store.StaleLabel:
            results.append("stale")
    threads = [threading.Thread(target=writer, args=([rect(i, 5, 20 + i, 23)],))
               for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(30)
    assert sorted(r == "stale" for r in results) == [False, True, True, True]
    assert in_step(tmp_path)


def test_foreign_mask_needs_overwrite(tmp_path):
    png = ds.mask_path(tmp_path, F)
    png.parent.mkdir(parents=True)
    cv2.imwrite(str(png), np.full((H, W), 255, np.uint8))
    v = ds.label_version(tmp_path, F)
    assert store.check(png, ds.polygons_path(tmp_path, F))        # not ours to judge
    with pytest.raises(store.ForeignMask):
        save(tmp_path, A, expect=v, overwrite=False)
    save(tmp_path, A, expect=v, overwrite=True)
    assert in_step(tmp_path)
