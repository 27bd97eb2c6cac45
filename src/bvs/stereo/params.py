"""The OpenCV matchers' names and parameters, declared once (no OpenCV import here, so
that the command-line parsers and the registry can read them cheaply)."""

from __future__ import annotations

from ..parameters import Param, ParamSet

__all__ = ["ALGORITHMS", "CPU_ALGORITHMS", "CUDA_ALGORITHMS", "PARAMETERS"]

CPU_ALGORITHMS = ("bm", "sgbm", "sgbm3way", "hh", "hh4")
CUDA_ALGORITHMS = ("cuda_bm", "cuda_bp", "cuda_csbp")
ALGORITHMS = CPU_ALGORITHMS + CUDA_ALGORITHMS

PARAMETERS = ParamSet("SGBM parameter", (
    Param("minDisparity", int, 0, "smallest disparity searched"),
    Param("numDisparities", int, 64, "disparity range, a multiple of 16", low=16),
    Param("blockSize", int, 5, "odd matching window edge (bm: >= 5)", low=1),
    Param("P1", int, 0, "SGBM small-change penalty (0: 8*channels*block^2)", low=0),
    Param("P2", int, 0, "SGBM large-change penalty (0: 32*channels*block^2)", low=0),
    Param("disp12MaxDiff", int, 1, "left-right check tolerance (px; < 0 off)"),
    Param("preFilterCap", int, 63, "clip of the prefiltered image"),
    Param("uniquenessRatio", int, 10, "margin in % the best cost must win by", low=0),
    Param("speckleWindowSize", int, 100, "max speckle area removed (0: off)", low=0),
    Param("speckleRange", int, 2, "disparity variation within a speckle", low=0),
    Param("textureThreshold", int, 10, "bm: minimum texture", low=0),
    Param("preFilterSize", int, 9, "bm: prefilter window", low=5),
    Param("iterations", int, 5, "cuda_bp/cuda_csbp: iterations", low=1),
    Param("levels", int, 5, "cuda_bp/cuda_csbp: pyramid levels", low=1),
))
"""The parameters of every OpenCV matcher (OpenCV's camelCase names, as the options of
the StereoCV module and ``--set sgbm.NAME=VALUE``)."""

