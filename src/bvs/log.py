"""The logging subsystem (thesis 3.2.5), built on the standard ``logging`` package.

BVS levels map onto stdlib levels: 0 error, 1 warning, 2 info, 3 debug, and
4+ user levels below debug (level n is stdlib ``DEBUG - (n - 3)``). A line
reads ``[level|name] message``. Each module logs through ``logging.getLogger
("bvs.<id>")``. The stdlib handlers lock around each record, so lines from
different threads never interleave.

Config (section ``[bvs]``): ``logSystem`` (off disables the ``bvs`` loggers, not the
host program's; a disabled call then costs one cached level check), ``logVerbosity``
(global cap),
``logConsole`` (on), ``logFile`` (a path relative to the config file; ``+path``
appends), ``logColors``.
Section ``[logger]``: ``NAME = LEVEL`` per logger (a module id, or ``bvs``).
"""

from __future__ import annotations

import contextlib
import logging
import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .config import Config

ROOT = "bvs"
_STD = {0: logging.ERROR, 1: logging.WARNING, 2: logging.INFO, 3: logging.DEBUG}
_COLORS = {logging.ERROR: "\033[31m", logging.WARNING: "\033[33m", logging.INFO: "",
           logging.DEBUG: "\033[36m"}
_BVS_MARK = "_bvs_handler"


def to_std_level(level: int) -> int:
    """Map a BVS level (0 error .. 3 debug, 4+ user) to a stdlib level.

    Examples
    --------
    >>> to_std_level(0) == logging.ERROR, to_std_level(5)
    (True, 8)
    """
    if level < 0:
        return logging.CRITICAL + 10
    return _STD.get(level, logging.DEBUG - (level - 3))


def to_bvs_level(std: int) -> int:
    if std >= logging.ERROR:
        return 0
    if std >= logging.WARNING:
        return 1
    if std >= logging.INFO:
        return 2
    return 3 + max(0, logging.DEBUG - std)


class BVSFormatter(logging.Formatter):
    """``[level|name] message``, optionally coloured by level."""

    def __init__(self, colors: bool = False) -> None:
        super().__init__()
        self.colors = colors

    def format(self, record: logging.LogRecord) -> str:
        name = record.name[len(ROOT) + 1:] if record.name.startswith(ROOT + ".") else record.name
        text = f"[{to_bvs_level(record.levelno)}|{name}] {record.getMessage()}"
        if record.exc_info:
            text += "\n" + self.formatException(record.exc_info)
        if self.colors:
            color = _COLORS.get(record.levelno, "\033[35m")
            if color:
                text = f"{color}{text}\033[0m"
        return text


class _Cap(logging.Filter):
    """The global verbosity cap: drop records above the cap level."""

    def __init__(self, min_std_level: int) -> None:
        super().__init__()
        self.min_std_level = min_std_level

    def filter(self, record: logging.LogRecord) -> bool:
        return record.levelno >= self.min_std_level


def user(logger: logging.Logger, level: int, msg: str, *args: object) -> None:
    """Log at a BVS user level (4+)."""
    logger.log(to_std_level(level), msg, *args)


def configure(config: Config | None = None, stream=None) -> logging.Logger:
    """Set up the ``bvs`` logger tree from a config; safe to call again.

    Returns the root ``bvs`` logger.
    """
    root = logging.getLogger(ROOT)
    for h in list(root.handlers):
        if getattr(h, _BVS_MARK, False):
            root.removeHandler(h)
            h.close()
    get = (lambda k, t, d: config.get("bvs", k, t, d)) if config is not None else (
        lambda k, t, d: d)
    if not get("logSystem", bool, True):
        # Off for the bvs tree only, not for the host program: every bvs logger
        # inherits a level above CRITICAL, so a call costs one cached level check.
        root.setLevel(logging.CRITICAL + 10)
        root.propagate = False
        null = logging.NullHandler()  # keeps logging's last-resort handler quiet
        setattr(null, _BVS_MARK, True)
        root.addHandler(null)
        return root
    verbosity = get("logVerbosity", int, 2)
    cap = _Cap(to_std_level(verbosity))
    root.setLevel(to_std_level(verbosity))
    root.propagate = False
    colors = get("logColors", bool, False)
    if get("logConsole", bool, True):
        h = logging.StreamHandler(stream or sys.stderr)
        h.setFormatter(BVSFormatter(colors and (stream or sys.stderr).isatty()))
        h.addFilter(cap)
        setattr(h, _BVS_MARK, True)
        root.addHandler(h)
    target = get("logFile", str, "")
    if target:
        mode = "a" if target.startswith("+") else "w"
        path = target.lstrip("+")
        e = config.entry("bvs", "logFile") if config is not None else None
        if e is not None:  # relative to the folder of the config file that names it
            from .config import resolve_path

            path = resolve_path(path, e.base_dir)
        try:
            fh = logging.FileHandler(path, mode=mode, encoding="utf-8")
        except OSError as exc:
            from .errors import ConfigError

            e = config.entry("bvs", "logFile") if config is not None else None
            where = f"{e.where}: " if e is not None else ""
            raise ConfigError(f"{where}logFile {target!r} cannot be opened: {exc}") from exc
        fh.setFormatter(BVSFormatter(False))
        fh.addFilter(cap)
        setattr(fh, _BVS_MARK, True)
        root.addHandler(fh)
    if config is not None:
        for name in config.section("logger"):
            level = config.get("logger", name, int)
            lg = root if name == ROOT else logging.getLogger(f"{ROOT}.{name}")
            lg.setLevel(to_std_level(min(level, verbosity)))
    return root


def release(name: str) -> bool:
    """Forget the logger ``bvs.<name>`` of an unloaded module (True when it went).

    The stdlib keeps every logger it ever made; over hours of loading and unloading
    modules with new ids they pile up. A logger that was configured (a level from the
    ``[logger]`` section or the shell's ``log``, a handler, a filter) or that has
    child loggers is kept.
    """
    full = f"{ROOT}.{name}"
    manager = logging.Logger.manager
    with getattr(logging, "_lock", contextlib.nullcontext()):
        lg = manager.loggerDict.get(full)
        if not isinstance(lg, logging.Logger) or lg.level != logging.NOTSET or lg.handlers \
                or lg.filters:
            return False
        prefix = full + "."
        if any(key.startswith(prefix) for key in manager.loggerDict):
            return False
        del manager.loggerDict[full]
        # Before the bvs logger exists, a placeholder for it lists its children.
        placeholder = manager.loggerDict.get(ROOT)
        if isinstance(placeholder, logging.PlaceHolder):
            placeholder.loggerMap.pop(lg, None)
    return True


def set_level(name: str, level: int) -> None:
    """Change one logger's BVS level at runtime (the shell's ``log`` command)."""
    lg = logging.getLogger(ROOT if name == ROOT else f"{ROOT}.{name}")
    lg.setLevel(to_std_level(level))
