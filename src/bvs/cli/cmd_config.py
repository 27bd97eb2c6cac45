"""``bvs config FILE``: print the resolved options or the parsed module specs."""

from __future__ import annotations

import json

from ..modulespec import specs_from_config
from .common import add_config_arguments, load_config


def register(sub) -> None:
    p = sub.add_parser("config", help="show a config as resolved (options or module specs)")
    add_config_arguments(p)
    p.add_argument("--modules", action="store_true", help="show the parsed [bvs] modules")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    cfg = load_config(args)
    if args.modules:
        specs = specs_from_config(cfg)
        if args.json:
            print(json.dumps([s.to_json() for s in specs], indent=2))
        else:
            for s in specs:
                print(s.verbose())
        return 0
    if args.json:
        print(json.dumps(cfg.as_dict(), indent=2))
    else:
        for sec, key, e in cfg.items():
            print(f"{sec}.{key} = {e.value!r}    # {e.where}")
    return 0
