"""bvs.calib.session: the live-calibration state machine, with a fake clock, no framework."""

import numpy as np
import pytest

import bvs.calib.session as session_mod
from bvs.calib import PatternSpec, load_calibration
from bvs.calib.session import CalibrationSession
from bvs.calib.synthetic import demo_rig, render_stereo_shots
from bvs.errors import BVSError

W, H = 640, 480
SPEC = PatternSpec("chessboard", (9, 6), 0.03)


class FakeClock:
    """A clock the test moves by hand."""

    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


@pytest.fixture(scope="module")
def shots():
    return render_stereo_shots(demo_rig((W, H)), SPEC, 10, seed=11)


def make(clock, **kw):
    return CalibrationSession(SPEC, 2, clock=clock, **kw)


def test_auto_shots_follow_the_clock(shots):
    clock = FakeClock()
    s = make(clock, auto_shot_delay=2.0, num_detections=50)
    a, b, _ = shots[0]
    taken = []
    for t in (0.0, 1.0, 1.99, 2.0, 3.5, 4.0, 4.1, 9.0):
        clock.t = 100.0 + t
        taken.append(s.step([a, b]).shot_taken)
    # first frame at once, then every 2 s counted from the last shot taken
    assert taken == [True, False, False, True, False, True, False, True]
    assert len(s.shots) == 4


def test_a_due_shot_waits_for_the_pattern(shots):
    clock = FakeClock()
    s = make(clock, auto_shot_delay=1.0, num_detections=50)
    a, b, _ = shots[1]
    blank = np.full((H, W), 255, np.uint8)
    assert s.step([a, b]).shot_taken
    clock.t += 1.5
    assert not s.step([blank, blank]).shot_taken       # due, but nothing to see
    assert not s.step([a, blank]).shot_taken           # one camera is not enough
    assert s.shot_due()
    assert s.step([a, b]).shot_taken                   # same instant: taken now
    assert not s.shot_due()


def test_no_detection_when_no_shot_is_due_and_no_preview(shots, monkeypatch):
    calls = []
    real = session_mod.detect_two_stage
    monkeypatch.setattr(session_mod, "detect_two_stage",
                        lambda *a, **k: calls.append(1) or real(*a, **k))
    clock = FakeClock()
    s = make(clock, auto_shot_delay=5.0, num_detections=50)
    a, b, _ = shots[4]
    assert s.step([a, b]).shot_taken
    assert len(calls) == 2                             # due: both cameras searched
    clock.t += 1
    s.step([a, b])
    assert len(calls) == 2                             # not due: nothing searched
    r = s.step([a, b], preview=True)
    assert len(calls) == 4 and not r.shot_taken
    assert r.preview.shape == (H, W, 3)
    assert (r.preview[..., 2] == 255).any()            # detected corners drawn in red


def test_manual_shots(shots):
    clock = FakeClock()
    s = make(clock, auto_shot_delay=0, num_detections=50)
    a, b, _ = shots[5]
    clock.t += 1000
    assert not s.step([a, b]).shot_taken               # manual: never due by itself
    s.request_shot()
    assert s.step([a, b]).shot_taken
    assert not s.step([a, b]).shot_taken               # one request, one shot
    assert len(s.shots) == 1


def test_guide_counts_only_the_target_sector():
    small = PatternSpec("chessboard", (5, 4), 0.05)
    plan = [((320, 240), False),   # centre sector, but (0, 0) comes first
            ((185, 85), True),     # (0, 0)
            ((520, 85), False),    # (0, 2): (0, 1) is next
            ((320, 80), True)]     # (0, 1)
    rendered = render_stereo_shots(demo_rig((W, H)), small, len(plan), seed=2,
                                   distance=(0.7, 0.75), centres=[c for c, _ in plan],
                                   max_tilt_deg=15)
    clock = FakeClock()
    s = CalibrationSession(small, 2, auto_shot_delay=1.0, use_guide=True, sector_detections=1,
                           clock=clock)
    assert s.wanted == 9
    for (a, b, _), (centre, take) in zip(rendered, plan):
        clock.t += 1.0
        assert s.step([a, b]).shot_taken == take, centre
    assert s.guide.current == (0, 2) and s.guide.accepted == 2
    prev = s.step([rendered[0][0], rendered[0][1]], preview=True).preview
    green = (prev[:, :, 1] == 255) & (prev[:, :, 0] == 0) & (prev[:, :, 2] == 0)
    ys, xs = np.nonzero(green)
    assert xs.min() >= 2 * W // 3 - 5 and ys.max() < H // 3 + 5   # sector (0, 2) framed


def test_solves_and_saves_after_enough_shots(shots, tmp_path):
    clock = FakeClock()
    path = tmp_path / "cal" / "c.yml"
    s = make(clock, auto_shot_delay=1.0, num_detections=8, calibration_path=str(path),
             shot_directory=str(tmp_path / "shots"), save_images=True)
    reports = []
    for a, b, _ in shots:
        clock.t += 1.0
        r = s.step([a, b])
        if r.report is not None:
            reports.append(r.report)
    assert len(reports) == 1 and s.done and s.report is reports[0]
    assert s.shots == []                                # consumed by the solve
    c = load_calibration(path)
    assert c.rms < 0.5 and abs(c.baseline - 0.12) < 0.0012
    assert len(list((tmp_path / "shots").glob("shot_*_2.png"))) == 8
    clock.t += 5
    assert not s.step([shots[0][0], shots[0][1]]).shot_taken   # done: no more shots


def test_failed_solve_starts_over(shots, monkeypatch):
    def refuse(*a, **k):
        raise BVSError("stereo calibration needs at least 3 usable views")

    monkeypatch.setattr(session_mod, "calibrate_stereo", refuse)
    clock = FakeClock()
    s = make(clock, auto_shot_delay=1.0, num_detections=2)
    clock.t += 1
    s.step([shots[0][0], shots[0][1]])
    clock.t += 1
    r = s.step([shots[1][0], shots[1][1]])
    assert r.error and "usable views" in r.error
    assert s.shots == [] and not s.done


def test_load_saved_shots(shots, tmp_path):
    s = CalibrationSession(SPEC, 2, calibration_path=str(tmp_path / "c.yml"))
    assert s.load_saved([[a, b] for a, b, _ in shots[:5]]) == 5
    assert s.image_size == (W, H)
    rep = s.solve()
    assert (tmp_path / "c.yml").exists() and rep.calibration.rms < 0.5


def test_load_saved_refuses_too_few_usable_shots(shots):
    blank = np.full((H, W, 3), 255, np.uint8)
    s = CalibrationSession(SPEC, 2)
    pairs = [[shots[0][0], shots[0][1]], [shots[1][0], blank], [blank, blank]]
    with pytest.raises(BVSError, match=r"myshots: only 1 of 3 shots show the chessboard 9x6"):
        s.load_saved(pairs, where="myshots")
    with pytest.raises(BVSError, match="differ in size"):
        s.load_saved([[shots[0][0], shots[0][1][:240]]])


def test_step_checks_the_frames(shots):
    s = make(FakeClock())
    with pytest.raises(BVSError, match="2 camera"):
        s.step([shots[0][0]])
    with pytest.raises(BVSError, match="differ in size"):
        s.step([shots[0][0], shots[0][1][:200]])
