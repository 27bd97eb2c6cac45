"""bvs.stereo matchers and the StereoCV module."""

import cv2
import numpy as np
import pytest

import bvs
from bvs.connector import InputPort, OutputPort
from bvs.errors import BVSError
from bvs.modules.StereoCV import StereoCV
from bvs.stereo import CPU_ALGORITHMS, INVALID, cuda_available, match, match_pair


@pytest.fixture(scope="module")
def motorcycle():
    skd = pytest.importorskip("skimage.data")
    left, right, disp = skd.stereo_motorcycle()     # RGB uint8, float32 GT with inf = unknown
    return (cv2.cvtColor(left, cv2.COLOR_RGB2BGR), cv2.cvtColor(right, cv2.COLOR_RGB2BGR), disp)


def bad(d, gt, t=2.0):
    known = np.isfinite(gt)
    err = (np.abs(d - gt) > t) | (d < 0)           # invalid pixels count as errors
    return float(err[known].mean())


def test_sgbm3way_on_motorcycle(motorcycle):
    left, right, gt = motorcycle
    d = match(left, right, "sgbm3way", numDisparities=64, blockSize=5)
    assert d.dtype == np.float32 and d.shape == gt.shape
    assert set(np.unique(d[d < 0])) <= {INVALID}
    b = bad(d, gt)
    assert b <= 0.20, b                             # measured 0.189 (grey, blockSize 5)


def test_grey_and_colour_inputs_accepted(motorcycle):
    left, right, gt = motorcycle
    gl, gr = cv2.cvtColor(left, cv2.COLOR_BGR2GRAY), cv2.cvtColor(right, cv2.COLOR_BGR2GRAY)
    for a in ("bm", "hh"):
        d = match(gl[::2, ::2], gr[::2, ::2], a, numDisparities=32, blockSize=9)
        ok = d >= 0
        assert 0.3 < ok.mean() <= 1
        assert np.median(np.abs(d - gt[::2, ::2] / 2)[ok & np.isfinite(gt[::2, ::2])]) < 1.5


@pytest.mark.parametrize("algorithm", CPU_ALGORITHMS)
def test_synthetic_shift(algorithm):
    rng = np.random.default_rng(0)
    right = cv2.GaussianBlur((rng.random((60, 160)) * 255).astype(np.uint8), (0, 0), 1)
    left = np.roll(right, 11, axis=1)
    d = match(left, right, algorithm, numDisparities=32, blockSize=7)
    inner = d[8:-8, 45:-8]
    assert np.mean(np.abs(inner - 11) < 0.5) > 0.9
    dl, dr = match_pair(left, right, algorithm, numDisparities=32, blockSize=7)
    assert np.mean(dl != d) < 0.01
    assert np.mean(np.abs(dr[8:-8, 8:-45] - 11) < 0.5) > 0.9


def test_parameter_errors():
    img = np.zeros((20, 40), np.uint8)
    with pytest.raises(BVSError, match="multiple of 16"):
        match(img, img, numDisparities=20)
    with pytest.raises(BVSError, match="odd"):
        match(img, img, blockSize=4)
    with pytest.raises(BVSError, match="unknown stereo algorithm"):
        match(img, img, "elas")
    with pytest.raises(BVSError, match="unknown stereo parameter"):
        match(img, img, windowSize=3)
    with pytest.raises(BVSError, match="differ in size"):
        match(img, img[:10])


@pytest.mark.skipif(cuda_available(), reason="CUDA present")
def test_cuda_without_device_is_a_clear_error():
    img = np.zeros((20, 40), np.uint8)
    with pytest.raises(BVSError, match="CUDA"):
        match(img, img, "cuda_bm")
    with pytest.raises(BVSError, match="CUDA"):
        StereoCV("stereo", algorithm="cuda_bp").setup()


def test_module_switches_algorithm_at_runtime(motorcycle):
    left, right, _ = motorcycle
    left, right = left[::2, ::2].copy(), right[::2, ::2].copy()
    mod = StereoCV("stereo", algorithm="bm", numDisparities=32, blockSize=9)
    srcL, srcR = OutputPort("l", np.ndarray), OutputPort("r", np.ndarray)
    mod.inL.source, mod.inR.source = srcL, srcR
    sink = InputPort("in", np.ndarray)
    sink.source = mod.outR
    mod.outR.readers.append(sink)
    mod.setup()
    assert mod.execute() == bvs.Status.NOINPUT
    srcL.send(left)
    srcR.send(right)
    assert mod.execute() == bvs.Status.OK
    d_bm = mod.outL.value
    assert d_bm.dtype == np.float32 and mod.outR.value.shape == d_bm.shape
    # OpenCV's BM splits the image into stripes by thread count: a few pixels may differ
    ref = match(left, right, "bm", numDisparities=32, blockSize=9)
    assert np.mean(d_bm != ref) < 0.01
    mod.set_option("algorithm", "sgbm")
    srcL.send(left)
    srcR.send(right)
    mod.execute()
    assert mod.matcher.algorithm == "sgbm"
    ref = match(left, right, "sgbm", numDisparities=32, blockSize=9)
    assert np.mean(mod.outL.value != ref) < 0.01 and np.mean(mod.outL.value != d_bm) > 0.05
    # a bad value at runtime keeps the old matcher and says why
    mod.set_option("numDisparities", 20)
    srcL.send(left)
    srcR.send(right)
    assert mod.execute() == bvs.Status.OK and mod.matcher.algorithm == "sgbm"
    with pytest.raises(bvs.ConfigError):
        mod.set_option("algorithm", "nonsense")
