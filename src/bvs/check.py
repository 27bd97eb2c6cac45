"""Validate a system config short of running it (``bvs config CONF --check``).

:func:`check_config` parses the config, resolves every library, builds every module
(without ``setup()``), checks every option value and every connection, and returns
*all* problems, each one line naming ``file:line``. ``bvs run`` runs it before round 0.
The pieces (:func:`system_section_problems`, :func:`unused_section_problems`,
:func:`wiring_problem`) are what the framework itself uses while loading, so the
check and a real start say the same thing.
"""

from __future__ import annotations

import contextlib
import inspect
import logging
import os
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from .config import Config
from .connector import type_name, types_compatible
from .errors import BVSError, ConfigError
from .info import SystemInfo
from .loader import Loader
from .modulespec import ModuleSpec, specs_from_config
from .suggest import did_you_mean
from .system_options import FRAMEWORK_SECTIONS, SYSTEM_KEYS, SYSTEM_OPTIONS, SYSTEM_SECTION
from .system_options import module_path as _module_path

if TYPE_CHECKING:
    from .module import Module

__all__ = ["Problem", "check_config", "raise_or_warn", "system_section_problems",
           "unused_section_problems", "wiring_problem"]


@dataclass(frozen=True)
class Problem:
    """One finding: ``severity`` is ``"error"`` or ``"warning"``; ``message`` is one line
    that starts with ``file:line:`` where the fault has a location."""

    severity: str
    message: str

    def __str__(self) -> str:
        return f"{self.severity}: {self.message}"


def _error(message: str) -> Problem:
    return Problem("error", message)


def _warning(message: str) -> Problem:
    return Problem("warning", message)


def raise_or_warn(problems: Iterable[Problem], logger: logging.Logger | None = None) -> None:
    """Raise the first error as :class:`ConfigError`; log the warnings otherwise (to
    ``logger``, by default ``bvs.config``)."""
    logger = logger or logging.getLogger("bvs.config")
    problems = list(problems)
    for p in problems:
        if p.severity == "error":
            raise ConfigError(p.message)
    for p in problems:
        logger.warning("%s", p.message)


# ---------------------------------------------------------------------------
# the pieces


def system_section_problems(cfg: Config) -> list[Problem]:
    """Unknown ``[bvs]`` keys (warnings, with the closest match) and values that do not
    convert or are out of range (errors)."""
    out: list[Problem] = []
    for key, entry in cfg.section(SYSTEM_SECTION).items():
        opt = SYSTEM_KEYS.get(key)
        if opt is None:
            out.append(_warning(
                f"{entry.where}: unknown option {key!r} in section [{SYSTEM_SECTION}]; known: "
                f"{', '.join(SYSTEM_OPTIONS)}{did_you_mean(key, SYSTEM_OPTIONS)}"))
            continue
        try:
            value = opt.from_entry(entry, f"{entry.where}: option {SYSTEM_SECTION}.{opt.name}")
        except ConfigError as exc:
            out.append(_error(str(exc)))
            continue
        if key == "parallelism":
            from .framework import PARALLELISM

            if value.lower() not in PARALLELISM:
                out.append(_error(f"{entry.where}: parallelism must be one of "
                                  f"{', '.join(PARALLELISM)}, got {value!r}"))
    return out


def unused_section_problems(cfg: Config, specs: Iterable[ModuleSpec]) -> list[Problem]:
    """A warning for every config section that neither a module nor the framework reads
    (a ``--set`` on an unknown section included)."""
    specs = list(specs)
    read = dict.fromkeys(s.config for s in specs)  # as the config spells them, for messages
    known = [*(name.lower() for name in read), *FRAMEWORK_SECTIONS]
    by_id = {s.id.lower(): s for s in specs}
    out: list[Problem] = []
    for section in cfg.sections():
        if section in known:
            continue
        first = next(iter(cfg.section(section).values()))
        spec = by_id.get(section)  # a module id given where its section was meant
        hint = (f"; module {spec.id!r} reads section [{spec.config}]" if spec is not None
                else did_you_mean(section, read))
        out.append(_warning(
            f"{first.where}: section {section!r} is not used by any module; modules read: "
            f"{', '.join(read) or 'none'}{hint}"))
    # [logger] keys name loggers: a module id, "bvs", or a framework logger (bvs.NAME).
    ids = [s.id for s in specs]
    framework = [n[4:] for n in logging.root.manager.loggerDict if n.startswith("bvs.")]
    names = {n.lower() for n in [*ids, "bvs", *framework]}
    for key, entry in cfg.section("logger").items():
        if key not in names:
            out.append(_warning(
                f"{entry.where}: [logger] {key!r} names no module and no bvs logger; module "
                f"ids: {', '.join(ids) or 'none'}{did_you_mean(key, ids)}"))
    return out


def wiring_problem(spec: ModuleSpec, inp: str, me: Module, modules: Mapping[str, Module],
                   type_check: bool = True) -> str | None:
    """Why input ``inp`` of module ``me`` (declared by ``spec``) cannot be connected as
    the spec says, or None when it can.

    ``modules`` maps the ids of the loaded modules to their instances.
    """
    src_id, out = spec.connections[inp]
    where = f"module {spec.id!r} ({spec.text})"
    if spec.where:
        where = f"{spec.where}: {where}"
    port = me.inputs.get(inp)
    if port is None:
        kind = "an output" if inp in me.outputs else "no connector"
        return (f"{where}: {inp!r} is {kind}, not an input; connectors of {spec.id}: "
                f"{me.connector_list()}{did_you_mean(inp, me.inputs)}")
    src = modules.get(src_id)
    if src is None:
        return (f"{where}: input {inp!r} names unknown module {src_id!r}; loaded modules: "
                f"{', '.join(modules) or 'none'}{did_you_mean(src_id, modules)}")
    oport = src.outputs.get(out)
    if oport is None:
        kind = "an input" if out in src.inputs else "no connector"
        return (f"{where}: {src_id}.{out} is {kind}, not an output; connectors of {src_id}: "
                f"{src.connector_list()}{did_you_mean(out, src.outputs)}")
    if type_check and not types_compatible(oport.type, port.type):
        return (f"{where}: type mismatch: {src_id}.{out} sends {type_name(oport.type)}, input "
                f"{inp!r} expects {type_name(port.type)} (disable with [bvs] "
                "connectorTypeMatching = off)")
    return None


@contextlib.contextmanager
def _capture(problems: list[Problem], names: Iterable[str]) -> Iterator[None]:
    """Turn the warnings and errors of the named loggers into problems, and keep them
    (and anything less) off the console while the check runs."""

    class Catch(logging.Filter):
        def filter(self, record: logging.LogRecord) -> bool:
            if record.levelno >= logging.WARNING:
                severity = "error" if record.levelno >= logging.ERROR else "warning"
                problems.append(Problem(severity, record.getMessage()))
            return False

    catch = Catch()
    loggers = [logging.getLogger(n) for n in dict.fromkeys(names)]
    for lg in loggers:
        lg.addFilter(catch)
    try:
        yield
    finally:
        for lg in loggers:
            lg.removeFilter(catch)


def _adds_connectors_in_setup(cls: type) -> bool:
    """Whether ``cls.setup()`` may create connectors (which a check, running no setup(),
    cannot see): its source calls ``add_input``/``add_output``, or cannot be read."""
    from .module import Module

    setup = getattr(cls, "setup", None)
    if setup is Module.setup:
        return False
    try:
        source = inspect.getsource(setup)
    except (OSError, TypeError):
        return True
    return "add_input" in source or "add_output" in source


# ---------------------------------------------------------------------------
# the whole check


def check_config(config: str | os.PathLike[str] | Config,
                 overrides: Iterable[str] = ()) -> list[Problem]:
    """Every problem of a system config, short of running it.

    Parameters
    ----------
    config : str, path or Config
        A config file (parsed here, every faulty line reported) or a parsed config.
    overrides : iterable of str
        ``section.option=value`` assignments, applied as ``--set`` would.

    Returns
    -------
    list of Problem
        In the order found: parse faults, ``[bvs]`` keys and values, module specs,
        libraries, option values and unknown options, constructors, connections,
        unused sections. Empty when the config is clean.

    Examples
    --------
    >>> cfg = Config.from_string("[bvs]\\nmodules = c(Counter)\\nmodule += p(Printer)\\n")
    >>> for p in check_config(cfg):
    ...     print(p)  # doctest: +ELLIPSIS
    warning: <string>:3: unknown option 'module' in section [bvs]; ...did you mean 'modules'?
    """
    problems: list[Problem] = []
    with _capture(problems, ["bvs.config", "bvs.loader", "bvs.system"]):
        if isinstance(config, Config):
            cfg = config
        else:
            cfg = Config(tolerant=True)
            try:
                cfg.load_file(config)
            except ConfigError as exc:
                return [_error(str(exc))]
            problems.extend(_error(str(e)) for e in cfg.errors or ())
        for assignment in overrides:
            try:
                cfg.set(assignment)
            except ConfigError as exc:
                problems.append(_error(str(exc)))
        problems.extend(system_section_problems(cfg))
        spec_errors: list[ConfigError] = []
        specs = specs_from_config(cfg, spec_errors)
        problems.extend(_error(str(e)) for e in spec_errors)
        if not specs and not spec_errors:
            entry = cfg.entry(SYSTEM_SECTION, "modules")
            where = entry.where if entry else (cfg.files[0] if cfg.files else "<config>")
            problems.append(_error(f"{where}: [bvs] modules declares no modules: nothing "
                                   "to run"))
        instances = _build(cfg, specs, problems)
        type_check = _setting(cfg, "connectorTypeMatching", True)
        ids = {s.id for s in specs}
        for spec in specs:
            me = instances.get(spec.id)
            if me is None:
                continue
            for inp, (src_id, out) in spec.connections.items():
                if src_id in ids and src_id not in instances:
                    continue  # its own failure is reported already
                msg = wiring_problem(spec, inp, me, instances, type_check)
                if msg is None:
                    continue
                src = instances.get(src_id)
                mine_missing = inp not in me.inputs and inp not in me.outputs
                src_missing = src is not None and out not in src.outputs and out not in src.inputs
                unseen = (mine_missing and _adds_connectors_in_setup(type(me))) or (
                    src_missing and _adds_connectors_in_setup(type(src)))
                if unseen:  # maybe created in setup(), which a check does not run
                    problems.append(_warning(f"{msg} (connectors created in setup() are not "
                                             "seen by the check)"))
                else:
                    problems.append(_error(msg))
        problems.extend(unused_section_problems(cfg, specs))
    return problems


def _setting(cfg: Config, name: str, default: Any) -> Any:
    entry = cfg.entry(SYSTEM_SECTION, name)
    if entry is None:
        return default
    try:
        return SYSTEM_OPTIONS[name].from_entry(entry, name)
    except ConfigError:
        return default  # reported by system_section_problems


def _build(cfg: Config, specs: list[ModuleSpec], problems: list[Problem]) -> dict[str, Module]:
    """Resolve, import and construct every module (no setup()); report what fails."""
    try:
        loader = Loader(_module_path(cfg))
    except ConfigError as exc:
        problems.append(_error(str(exc)))
        loader = Loader([])
    info = SystemInfo(config=cfg)
    instances: dict[str, Module] = {}
    for spec in specs:
        where = f"{spec.where}: module {spec.id!r}"
        with _capture(problems, [f"bvs.{spec.id}"]):
            try:
                cls = loader.load_class(spec.library)
            except BVSError as exc:
                problems.append(_error(f"{where}: {exc}"))
                continue
            section = cfg.section(spec.config)
            bad: list[str] = []
            for opt in cls.declared_options():
                entry = section.get(opt.name.lower())
                if entry is None:
                    continue
                try:
                    opt.from_entry(entry, f"{entry.where}: option {spec.config.lower()}."
                                          f"{opt.name} of module {spec.id!r}")
                except ConfigError as exc:
                    problems.append(_error(str(exc)))
                    bad.append(opt.name)
            mark = len(problems)
            try:
                # bad values are reported above; build with their defaults so that the
                # module's other problems (unknown options, its connections) show too
                with cfg.hidden(spec.config, bad):
                    instances[spec.id] = cls(spec.id, config=cfg, section=spec.config,
                                             info=info)
            except BVSError as exc:
                problems.append(_error(f"{where} ({spec.library}): {exc}"))
            except (Exception, SystemExit) as exc:
                problems.append(_error(f"{where} ({spec.library}): constructor failed: "
                                       f"{type(exc).__name__}: {exc}"))
        _unknown_overrides_are_errors(problems, mark, section)
    return instances


def _unknown_overrides_are_errors(problems: list[Problem], start: int,
                                  section: Mapping[str, Any]) -> None:
    """An unknown option a file names is a warning; one given with ``--set`` (an entry
    without a line) is a command-line mistake, so an error, as the shell's ``set`` is."""
    overrides = [e.where for e in section.values() if not e.line]
    for i in range(start, len(problems)):
        p = problems[i]
        if p.severity == "warning" and any(
                p.message.startswith(f"{w}: unknown option ") for w in overrides):
            problems[i] = _error(p.message)
