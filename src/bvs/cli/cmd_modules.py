"""``bvs modules``: list the module libraries the loader can find."""

from __future__ import annotations

import argparse
import os

from ..config import Config
from ..connector import type_name
from ..loader import Loader


def register(sub) -> None:
    p = sub.add_parser("modules", help="list module libraries, or describe one")
    p.add_argument("--describe", metavar="LIBRARY", help="connectors and options of a library")
    p.add_argument("--module-path", action="append", default=[], metavar="DIR",
                   help="also search DIR (like [bvs] modulePath)")
    p.add_argument("--conf", metavar="CONF", help="take modulePath from this config")
    p.set_defaults(func=run)


def _loader(args: argparse.Namespace) -> Loader:
    dirs = list(args.module_path)
    if args.conf:
        cfg = Config.from_file(args.conf)
        base = os.path.dirname(os.path.abspath(args.conf))
        e = cfg.raw("bvs", "modulePath")
        for v in ([e] if isinstance(e, str) else e or []):
            dirs += [p if os.path.isabs(p) else os.path.join(base, p)
                     for p in v.split(":") if p.strip()]
    return Loader(dirs)


def describe(cls) -> str:
    doc = (cls.__doc__ or "").strip().splitlines()
    lines = [f"{cls.__name__}: {doc[0] if doc else ''}"]
    lines.append("  connectors:")
    try:  # an instance with default options also shows connectors made in __init__
        ports = list(cls("describe").describe_connectors())
    except Exception:
        ports = cls.declared_connectors()
    for c in ports:
        lines.append(f"    {c.name:<16} {c.direction:<7} {type_name(c.type):<22} {c.doc}")
    lines.append("  options:")
    for o in cls.declared_options():
        lines.append(f"    {o.name:<20} {o.type_name():<10} default={o.default!r:<12} {o.doc}")
    return "\n".join(lines)


def run(args) -> int:
    loader = _loader(args)
    if args.describe:
        print(describe(loader.load_class(args.describe)))
        return 0
    for ref in loader.available():
        print(f"{ref.name:<20} {ref.kind:<10} {ref.origin}")
    return 0
