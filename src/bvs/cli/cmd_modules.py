"""``bvs modules``: list the module libraries the loader can find."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

from ..config import Config
from ..connector import type_name
from ..system_options import module_path
from .jsonout import emit, stdout_to_stderr

if TYPE_CHECKING:  # the loader is imported by the command, not by every bvs call's parser
    from ..loader import Loader


def register(sub) -> None:
    p = sub.add_parser("modules", help="list module libraries, or describe one")
    p.add_argument("--describe", metavar="LIBRARY", help="connectors and options of a library")
    p.add_argument("--module-path", action="append", default=[], metavar="DIR",
                   help="also search DIR (like [bvs] modulePath)")
    p.add_argument("--conf", metavar="CONF", help="take modulePath from this config")
    p.add_argument("--json", action="store_true",
                   help="print the list (or the description) as JSON on stdout, for scripts")
    p.set_defaults(func=run)


def _loader(args: argparse.Namespace) -> Loader:
    from ..loader import Loader

    dirs = list(args.module_path)
    if args.conf:  # each folder relative to the config file that names it
        dirs += module_path(Config.from_file(args.conf))
    return Loader(dirs)


def _ports(cls) -> list:
    try:  # an instance with default options also shows connectors made in __init__
        return list(cls("describe").describe_connectors())
    except Exception:
        return cls.declared_connectors()


def _jsonable(value: Any) -> Any:
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    return repr(value)


def describe_data(cls) -> dict[str, Any]:
    """The description of a module library as plain data (``bvs modules --describe X
    --json``): ``name``, ``doc``, ``connectors`` and ``options``."""
    options = []
    for o in cls.declared_options():
        entry = {"name": o.name, "type": o.type_name(), "default": _jsonable(o.default),
                 "doc": o.doc}
        if getattr(o, "choices", None):
            entry["choices"] = _jsonable(o.choices)
        for bound in ("min", "max"):
            if getattr(o, bound, None) is not None:
                entry[bound] = _jsonable(getattr(o, bound))
        options.append(entry)
    return {"name": cls.__name__, "doc": (cls.__doc__ or "").strip(),
            "connectors": [{"name": c.name, "direction": c.direction,
                            "type": type_name(c.type), "doc": c.doc} for c in _ports(cls)],
            "dynamic_connectors": _dynamic(cls), "commands": _commands(cls),
            "options": options}


def _dynamic(cls) -> str:
    """A class's ``dynamic_connectors`` text: connectors it makes from its options."""
    return str(getattr(cls, "dynamic_connectors", "") or "")


def _commands(cls) -> dict[str, str]:
    """A class's shell commands (``commands``, see bvs.shell.module_commands)."""
    return {str(k): str(v) for k, v in dict(getattr(cls, "commands", None) or {}).items()}


def describe(cls) -> str:
    doc = (cls.__doc__ or "").strip().splitlines()
    lines = [f"{cls.__name__}: {doc[0] if doc else ''}"]
    lines.append("  connectors:")
    for c in _ports(cls):
        lines.append(f"    {c.name:<16} {c.direction:<7} {type_name(c.type):<22} {c.doc}")
    if _dynamic(cls):
        lines.append(f"    {_dynamic(cls)}")
    if _commands(cls):
        from ..shell.module_commands import declared_commands

        lines.append("  shell commands:")
        for name, cmd in declared_commands(cls).items():
            lines.append(f"    {f'{name} {cmd.usage}'.rstrip():<22} {cmd.help}")
    lines.append("  options:")
    for o in cls.declared_options():
        limits = f" [{o.range_text()}]" if o.range_text() else ""
        lines.append(f"    {o.name:<20} {o.type_name():<10} default={o.default!r:<12} "
                     f"{o.doc}{limits}")
    return "\n".join(lines)


def run(args) -> int:
    with stdout_to_stderr(args.json):   # a module that prints at import: not into the JSON
        loader = _loader(args)
        if args.describe:
            cls = loader.load_class(args.describe)
            data: Any = describe_data(cls) if args.json else None
            text = None if args.json else describe(cls)
        else:
            refs = loader.available()
            data = [{"name": r.name, "kind": r.kind, "origin": r.origin} for r in refs]
    if args.json:
        emit(data)
        return 0
    if args.describe:
        print(text)
        return 0
    for ref in refs:
        print(f"{ref.name:<20} {ref.kind:<10} {ref.origin}")
    return 0
