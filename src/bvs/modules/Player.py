"""Replay an MCAP recording onto outputs ``out1..N`` (thesis 5.1; docs/record.md).

One output per channel listed in ``channels`` (in that order; every channel in
file order when empty), each value sent with its recorded log time as its
stamp. Every round emits one frame (one message set, see
:mod:`bvs.record.player`): as fast as the system runs (``mode = round``), or
paced by the recorded times divided by ``rate`` (``mode = paced``). At the end
it loops (``loop``) or returns SHUTDOWN. ``seek``, ``skip``, ``back``,
``rewind`` and ``rate`` move the replay from any thread; they apply from the
next round on. They are shell commands too (``commands``, see
:mod:`bvs.shell.module_commands`): ``seek 3.5``, ``back 1``, ``seek player2 3.5``.
"""

from __future__ import annotations

import bvs
from bvs.errors import ModuleConfigError
from bvs.record import Bag, BagError
from bvs.record.player import Pacer, Timeline


class Player(bvs.Module):
    """Send the recording ``file`` channel by channel on ``out1..N``."""

    #: Shell commands (bvs.shell.module_commands): each calls the method of that name.
    commands = {
        "seek": "continue at SECONDS from the recording's start",
        "skip": "leave out the next N frames (1)",
        "back": "step back N frames: re-emit the frame N before the last one (1)",
        "rewind": "back to the first frame",
        "rate": "paced mode's speed factor (2: twice as fast)",
    }
    #: For ``bvs modules --describe``: the outputs are made from options.
    dynamic_connectors = ("outputs out1..outN, one per channel: those listed in `channels`, "
                          "in that order, or every channel of `file` in file order")

    file = bvs.Option(str, "", "MCAP file to replay (or the NAME of NAME_0.mcap, NAME_1.mcap, "
                      "... of a split recording)", mutable=False, path=True)
    channels = bvs.Option(list[str], [], "channels to replay, one output each, in order "
                          "(empty: all, in file order)", mutable=False)
    mode = bvs.Option(str, "round", "round: one frame per round; paced: at the recorded "
                      "pace", choices=("round", "paced"))
    rateFactor = bvs.Option(float, 1.0, "paced mode: speed factor (2: twice as fast)",
                            name="rate", min=1e-6)
    loop = bvs.Option(bool, False, "start again after the last frame")
    start = bvs.Option(float, 0.0, "leave out the first seconds of the recording",
                       mutable=False, min=0.0)
    end = bvs.Option(float, 0.0, "stop this many seconds after the recording's start "
                     "(0: at its end)", mutable=False, min=0.0)

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.bag: Bag | None = None
        self.timeline: Timeline | None = None
        topics = list(self.channels)
        if not topics:  # the outputs depend on the file: read its channels now
            topics = self._open().topics
        for i, topic in enumerate(topics, 1):
            self.add_output(f"out{i}", object, f"channel {topic}")
        self.topics = topics
        self.pacer = Pacer(self.rateFactor)
        self.emitted = 0

    def _open(self) -> Timeline:
        if self.timeline is None:
            if not self.file:
                raise ModuleConfigError(self.id, "file", "empty; name the MCAP file to replay")
            try:
                self.bag = Bag(self.file)
            except (BagError, OSError) as exc:
                raise ModuleConfigError(self.id, "file", str(exc)) from None
            try:
                self.timeline = Timeline(self.bag, self.channels, self.start, self.end)
            except BagError as exc:
                raise ModuleConfigError(self.id, "channels", str(exc)) from None
        return self.timeline

    def setup(self) -> None:
        tl = self._open()
        if not len(tl):
            self.log.warning("%s: no frames to replay on %s", self.file, ", ".join(self.topics))
        self._out = {t: self.outputs[f"out{i}"] for i, t in enumerate(self.topics, 1)}

    def execute(self) -> bvs.Status:
        tl = self.timeline
        frame = tl.next()
        if frame is None and self.loop and len(tl):
            tl.rewind()
            self.pacer.reset()
            frame = tl.next()
        if frame is None:
            return bvs.Status.SHUTDOWN
        if self.mode == "paced":
            self.pacer.wait(min(m.log_time for m in frame))
        for m in frame:
            self._out[m.topic].send(m.value, stamp=m.log_time)
        self.emitted += 1
        return bvs.Status.OK

    # -- moving the replay (thread-safe; applies from the next round) -----------

    def seek(self, seconds: float) -> int:
        """Continue at ``seconds`` from the recording's start; returns the frame index."""
        self.pacer.reset()
        return self.timeline.seek(seconds)

    def skip(self, n: int = 1) -> int:
        """Leave out the next ``n`` frames."""
        self.pacer.reset()
        return self.timeline.skip(n)

    def back(self, n: int = 1) -> int:
        """Step back ``n`` frames: the next round re-emits the frame ``n`` before the last."""
        self.pacer.reset()
        return self.timeline.back(n)

    def rewind(self) -> int:
        """Back to the first frame."""
        self.pacer.reset()
        return self.timeline.rewind()

    def rate(self, factor: float) -> None:
        """Paced mode's speed factor (2: twice as fast)."""
        if not factor > 0:
            raise ModuleConfigError(self.id, "rate", f"{factor} must be > 0")
        self.rateFactor = float(factor)
        self.pacer.rate = self.rateFactor
        self.pacer.reset()

    @property
    def position(self) -> int:
        """Index of the next frame to emit."""
        return self.timeline.pos

    def command_status(self) -> str:
        """Where the replay stands (the shell prints it after each command)."""
        tl = self.timeline
        pos, n = tl.pos, len(tl)
        at = (f"at {(tl.times[pos] - (tl.bag.start_time or 0)) / 1e9:.3f} s" if pos < n
              else "at the end")
        return f"next frame {pos} of {n} ({at}), mode {self.mode}, rate {self.rateFactor:g}"

    def on_option_changed(self, name: str, old, new) -> None:
        if name == "rate":
            self.rate(new)

    def teardown(self) -> None:
        if self.bag is not None:
            self.bag.close()
