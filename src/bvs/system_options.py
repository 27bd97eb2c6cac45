"""The options of the ``[bvs]`` section, declared once.

The framework (:mod:`bvs.framework`), the logging setup (:mod:`bvs.log`) and
``bvs config --check`` read this table: an unknown key is warned with the closest
match, a value that does not convert or is out of range is an error. A new
``[bvs]`` option is declared here.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .config import resolve_path
from .option import Option

if TYPE_CHECKING:
    from .config import Config

SYSTEM_SECTION = "bvs"

#: Every key of ``[bvs]``, by its spelling in the docs (keys are case-insensitive).
SYSTEM_OPTIONS: dict[str, Option] = {
    "modules": Option(list[str], [], "the module specs of figure 3.3"),
    "modulePath": Option(list[str], [], "folders of <Library>.py files (':' or ',' "
                         "separated, relative to the config file)", path=True),
    "parallelism": Option(str, "any", "none, any or force (any case)"),
    "connectorTypeMatching": Option(bool, True, "check connector types at connect time"),
    "minRoundTime": Option(float, 0.0, "shortest round in milliseconds", min=0),
    "logStatistics": Option(bool, False, "log one line of timings per round"),
    "logSystem": Option(bool, True, "off disables every bvs logger"),
    "logVerbosity": Option(int, 2, "global level cap: 0 error .. 3 debug, 4+ user levels"),
    "logConsole": Option(bool, True, "log to standard error"),
    "logFile": Option(str, "", "also log to this file (relative to the config file; "
                      "'+FILE' appends)"),
    "logColors": Option(bool, False, "colour console lines by level"),
    "maxExecuteTime": Option(float, 0.0, "default of every module's maxExecuteTime: ms one "
                             "execute() may take before a warning and onError (0: no limit)",
                             min=0),
}
for _name, _opt in SYSTEM_OPTIONS.items():
    _opt.name = _opt.attr = _name

#: The lowercase keys, as the config stores them.
SYSTEM_KEYS = {name.lower(): opt for name, opt in SYSTEM_OPTIONS.items()}

#: Sections the framework itself reads, besides the modules' own.
FRAMEWORK_SECTIONS = (SYSTEM_SECTION, "logger")


def module_path(cfg: Config) -> list[str]:
    """The ``[bvs] modulePath`` folders, each made absolute against the folder of the
    file that named it (the working directory for ``--set``).

    Examples
    --------
    >>> from bvs.config import Config
    >>> module_path(Config.from_string("[bvs]\\nmodulePath = a:b, /abs\\n", base_dir="/c"))
    ['/c/a', '/c/b', '/abs']
    """
    entry = cfg.entry(SYSTEM_SECTION, "modulePath")
    if entry is None:
        return []
    values = entry.value if isinstance(entry.value, list) else [entry.value]
    # ':' separates folders inside one element too ("mods:lib"), relative to the same file.
    return [resolve_path(part.strip(), origin.base_dir)
            for value, origin in zip(values, entry.element_origins(), strict=True)
            for part in value.split(":") if part.strip()]
