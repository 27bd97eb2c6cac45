"""bvs.web.gui_budget: the viewports' frame rates within a share of one core (an
injected clock; no timing)."""

from __future__ import annotations

import pytest

from bvs.web.gui_budget import MIN_FPS, RenderBudget, allocate


class Clock:
    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


def test_cheap_kinds_keep_the_full_rate():
    rates = allocate({"a": 0.0005, "b": 0.0005, "c": 0.001}, share=0.03, fps=10.0)
    assert rates == {"a": 10.0, "b": 10.0, "c": 10.0}        # 2 % of a core in all


def test_costly_kinds_share_what_the_cheap_ones_leave():
    rates = allocate({"text": 0.0001, "map": 0.004, "png": 0.008}, share=0.03, fps=10.0)
    assert rates["text"] == 10.0
    left = 0.03 - 10 * 0.0001
    assert rates["map"] == pytest.approx(min(10.0, left / 2 / 0.004))
    # what map leaves unused goes to png
    assert rates["png"] == pytest.approx((left - rates["map"] * 0.004) / 0.008)
    spent = sum(rates[k] * c for k, c in (("text", 0.0001), ("map", 0.004), ("png", 0.008)))
    assert spent == pytest.approx(0.03)


def test_a_slow_output_needs_only_its_value_rate():
    costs = {"slow": 0.004, "fast": 0.004}
    assert allocate(costs, 0.03, 10.0) == pytest.approx({"slow": 3.75, "fast": 3.75})
    # slow gets 1 value a second: it needs 0.4 %, fast may take the rest
    rates = allocate(costs, 0.03, 10.0, wanted={"slow": 1.0})
    assert rates["slow"] == 10.0 and rates["fast"] == pytest.approx((0.03 - 0.004) / 0.004)


def test_never_below_the_floor_and_unknown_costs_are_free():
    rates = allocate({k: 0.05 for k in range(100)}, 0.03, 10.0)
    assert set(rates.values()) == {MIN_FPS}
    assert allocate({"new": 0.0}, 0.03, 10.0) == {"new": 10.0}
    assert allocate({}, 0.03, 10.0) == {}


def test_budget_measures_costs_and_lowers_the_rate():
    clock = Clock()
    b = RenderBudget(share=0.03, fps=10.0, clock=clock)
    assert b.fps("k") == 10.0                       # never asked: the full rate
    b.asked("k")
    assert b.fps("k") == 10.0                       # no cost known yet
    for _ in range(9):
        b.charge("k", 0.006)                        # 6 ms a frame: 10 fps = 6 % of a core
    assert b.fps("k") == pytest.approx(5.0) and b.period("k") == pytest.approx(0.2)
    b.charge("k", 0.5)                              # one slow frame: the median ignores it
    assert b.cost("k") == pytest.approx(0.006)
    report = b.report()
    assert report["share"] == 0.03 and report["limited"] is True
    assert report["fps"] == {"k": 5.0}
    assert report["used"] == pytest.approx((9 * 0.006 + 0.5) / b.window)


def test_used_counts_only_the_window_and_idle_kinds_drop_out():
    clock = Clock()
    b = RenderBudget(share=0.03, fps=10.0, window=2.0, active_s=3.0, clock=clock)
    b.asked("a")
    b.asked("b")
    for _ in range(9):
        b.charge("a", 0.004)
        b.charge("b", 0.004)
    assert b.fps("a") == pytest.approx(3.75)
    clock.t += 2.5                                  # the charges left the window
    assert b.used() == 0.0
    b.asked("a")
    clock.t += 1.0                                  # b asked 3.5 s ago: no longer shares
    b.asked("a")
    assert b.fps("a") == pytest.approx(7.5) and "b" not in b.rates()
    clock.t += 61.0                                 # a minute later its cost is forgotten
    b.asked("a")
    b.rates()
    assert b.cost("b") == 0.0 and b.cost("a") == pytest.approx(0.004)


def test_value_rate_from_the_sequence_numbers():
    clock = Clock()
    b = RenderBudget(share=0.03, fps=10.0, clock=clock)
    for i in range(6):
        b.asked("slow", seq=i)                      # one new value a second
        b.asked("fast", seq=10 * i)
        clock.t += 1.0
    assert b.value_rate("slow") == pytest.approx(1.0) and b.value_rate("other") is None
    for _ in range(9):
        b.charge("slow", 0.004)
        b.charge("fast", 0.004)
    clock.t += 1.1                                  # rates are recomputed once a second
    rates = b.rates()
    assert rates["slow"] == 10.0 and rates["fast"] == pytest.approx(6.5)


def test_report_names_kinds_by_output():
    clock = Clock()
    b = RenderBudget(share=0.03, fps=10.0, clock=clock)
    for key in (("m", "out", "jpg"), ("m", "out", "png")):
        b.asked(key)
    for _ in range(9):
        b.charge(("m", "out", "png"), 0.02)
    r = b.report(lambda k: f"{k[0]}.{k[1]}")
    assert r["fps"] == {"m.out": 10.0}              # the faster of its two kinds


def test_the_http_overhead_counts_in_every_frame():
    clock = Clock()
    b = RenderBudget(share=0.03, fps=10.0, clock=clock)
    b.asked("k")
    for _ in range(9):
        b.charge("k", 0.001)
    assert b.fps("k") == 10.0                       # 1 % of a core
    b.set_overhead(0.004, loop_share=0.02)          # + 4 ms a frame in the event loop
    assert b.fps("k") == pytest.approx(0.03 / 0.005)
    r = b.report()
    assert r["http_ms"] == 4.0 and r["loop_share"] == 0.02 and r["limited"]


def test_the_gui_measures_its_event_loop_per_view_request(tmp_path):
    import bvs
    from bvs.web.gui import GuiApp
    from tests.support.framework import write_conf

    with bvs.BVS(config=write_conf(tmp_path, "modules = c(Counter)\n"), log=False) as s:
        app = GuiApp(s)
        clock = Clock()
        app.budget.clock = clock
        try:
            app._account_request()                  # the first one marks the start
            for _ in range(3):
                clock.t += 1.1
                app._account_request()
            assert app._loop_mark[0] == 1000.0      # fewer than 5 requests: wait longer
            for _ in range(3):
                clock.t += 1.1
                sum(range(20000))                   # some CPU in this ("the loop's") thread
                app._account_request()
            assert app._loop_mark[0] == pytest.approx(clock.t - 1.1)   # the 5th: measured
            assert app.budget.overhead > 0
            assert app.budget.loop_share > 0
        finally:
            app.close()


def test_the_live_stream_and_poller_cpu_is_not_put_down_to_the_frames(tmp_path):
    """Fixed costs of the event loop (the stream, the poller) charged per frame would
    throttle the viewports, raising the cost per frame, down to the floor."""
    import bvs
    from bvs.web.gui import GuiApp
    from tests.support.framework import write_conf

    with bvs.BVS(config=write_conf(tmp_path, "modules = c(Counter)\n"), log=False) as s:
        app = GuiApp(s)
        clock, cpu = Clock(), [0.0]
        app.budget.clock = clock
        app._cpu_clock = lambda: cpu[0]
        try:
            app._account_request()
            for _ in range(10):                     # 10 frames in 2 s
                clock.t += 0.2
                cpu[0] += 0.001 + 0.02              # 1 ms a frame; 20 ms of stream work
                app._fixed_cpu += 0.02
                app._account_request()
            assert app.budget.overhead == pytest.approx(0.001)
            assert app.budget.loop_share == pytest.approx(0.021 / 0.2)  # all of it reported
        finally:
            app.close()
