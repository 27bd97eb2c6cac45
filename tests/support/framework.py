"""Helpers shared by the framework, shell and CLI tests: test module libraries written
to a tmp dir, configs that use them, and a reset of the ``bvs`` loggers."""

from __future__ import annotations

import logging
import textwrap
from pathlib import Path

import bvs

# Each value is the source of a library file <Name>.py in a modulePath directory.
LIBRARIES = {
    "Src": '''
        import bvs

        class Src(bvs.Module):
            """Send 1, 2, 3, ... (the round number + 1), optionally SHUTDOWN after `limit`."""
            out = bvs.Output(int)
            limit = bvs.Option(int, 0, "values before SHUTDOWN (0: endless)")

            def setup(self):
                self.sent = []

            def execute(self):
                if self.limit and len(self.sent) >= self.limit:
                    return bvs.Status.SHUTDOWN
                value = self.info.round + 1
                self.sent.append(value)
                self.out.send(value)
    ''',
    "Twice": '''
        import bvs

        class Twice(bvs.Module):
            inValue = bvs.Input(int)
            out = bvs.Output(int)

            def execute(self):
                v = self.inValue.receive()
                if v is None:
                    return bvs.Status.NOINPUT
                self.out.send(2 * v)
    ''',
    "Rec": '''
        import threading
        import bvs

        class Rec(bvs.Module):
            """Record (round, value received or None) every round."""
            inValue = bvs.Input(object, name="in")

            def setup(self):
                self.seen = []
                self.threads = set()
                self.torn_down = 0

            def execute(self):
                self.threads.add(threading.current_thread().name)
                self.seen.append((self.info.round, self.inValue.receive()))

            def teardown(self):
                self.torn_down += 1
    ''',
    "Status": '''
        import bvs

        class Status(bvs.Module):
            """Return the status named by option `script` (comma list, one per round)."""
            out = bvs.Output(int)
            script = bvs.Option(list[str], [], "statuses, one per round; RAISE raises")

            def setup(self):
                self.calls = 0
                self.torn_down = 0

            def execute(self):
                i = self.calls
                self.calls += 1
                self.out.send(i)
                what = self.script[i] if i < len(self.script) else "OK"
                if what == "RAISE":
                    raise RuntimeError(f"boom in call {i}")
                if what == "FAILMSG":
                    return self.fail(f"no pattern found in call {i}")
                if what == "BOGUS":
                    return 42
                if what == "ARRAY":
                    import numpy
                    return numpy.zeros(3)
                return getattr(bvs.Status, what)

            def teardown(self):
                self.torn_down += 1
    ''',
    "Typed": '''
        import numpy as np
        import bvs

        class Typed(bvs.Module):
            inArray = bvs.Input(np.ndarray)
            inInt = bvs.Input(int)
            outArray = bvs.Output(np.ndarray)
            outStr = bvs.Output(str)
            gain = bvs.Option(float, 1.0, "gain")
            frozen = bvs.Option(int, 5, "not changeable", mutable=False)

            def execute(self):
                pass
    ''',
}


# A library whose outputs out1..N are made in __init__ from the option numNodes (not in
# LIBRARIES: write it where a test needs it). Output k sends k * 100 + the round number.
FAN = '''
    import bvs

    class Fan(bvs.Module):
        numNodes = bvs.Option(int, 2, 'outputs out1..N')

        def __init__(self, *args, **kw):
            super().__init__(*args, **kw)
            for i in range(1, self.numNodes + 1):
                self.add_output(f'out{i}', int, f'node {i}')

        def execute(self):
            for i, port in enumerate(self.outputs.values(), 1):
                port.send(i * 100 + self.info.round)
'''


def write_libraries(directory: Path, names=None) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    for name, src in LIBRARIES.items():
        if names is None or name in names:
            (directory / f"{name}.py").write_text(textwrap.dedent(src), encoding="utf-8")
    return directory


def write_conf(tmp_path: Path, body: str, name: str = "sys.conf", libs: str = "mods") -> Path:
    """A config with ``[bvs] modulePath = <libs>`` (relative) plus ``body``."""
    write_libraries(tmp_path / libs)
    text = f"[bvs]\nmodulePath = {libs}\nlogSystem = on\n" + textwrap.dedent(body)
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def system(tmp_path: Path, body: str, overrides=(), **kw) -> bvs.BVS:
    return bvs.BVS(config=write_conf(tmp_path, body), overrides=overrides, log=False, **kw)


def reset_logging() -> None:
    root = logging.getLogger("bvs")
    for h in list(root.handlers):
        root.removeHandler(h)
        h.close()
    root.propagate = True
    root.setLevel(logging.NOTSET)
    for name, lg in list(logging.root.manager.loggerDict.items()):
        if name.startswith("bvs.") and isinstance(lg, logging.Logger):
            lg.setLevel(logging.NOTSET)
    logging.disable(logging.NOTSET)
