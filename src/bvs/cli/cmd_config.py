"""``bvs config FILE``: print the resolved options or the parsed module specs, or check
the whole system (``--check``)."""

from __future__ import annotations

import json
import sys

from .common import add_config_arguments, load_config, split_bvs_options


def register(sub) -> None:
    p = sub.add_parser("config", help="show a config as resolved (options or module specs), "
                                      "or check it")
    add_config_arguments(p)
    p.add_argument("--modules", action="store_true", help="show the parsed [bvs] modules")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--check", action="store_true",
                   help="validate everything short of running: parse, resolve every library, "
                        "build every module (no setup()), check every option value and "
                        "connection; print every problem with file:line; exit 0 only when "
                        "there is none, else 1")
    p.set_defaults(func=run)


def run(args) -> int:
    if args.check:
        return _check(args)
    cfg = load_config(args)
    if args.modules:
        from ..modulespec import specs_from_config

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


def _check(args) -> int:
    path = args.conf or args.bvs_config
    if not path:
        print("bvs config: error: no config file given (CONF or --bvs.config=FILE)",
              file=sys.stderr)
        return 2
    from ..check import check_config

    overrides = [a for text in args.bvs_options for a in split_bvs_options(text)]
    problems = check_config(path, [*overrides, *args.overrides])
    if args.json:
        print(json.dumps([{"severity": p.severity, "message": p.message} for p in problems],
                         indent=2))
    else:
        for p in problems:
            print(p)
        errors = sum(p.severity == "error" for p in problems)
        if problems:
            print(f"{path}: {errors} error(s), {len(problems) - errors} warning(s)")
        else:
            print(f"{path}: ok")
    return 1 if problems else 0
