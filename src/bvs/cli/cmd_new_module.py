"""``bvs new-module NAME``: write a working module skeleton, test and config."""

from __future__ import annotations

import keyword
import os
from importlib import resources
from string import Template

from ..errors import BVSError


def register(sub) -> None:
    p = sub.add_parser("new-module", help="create a module skeleton with a test and a config")
    p.add_argument("name", help="library and class name, e.g. EdgeDetector")
    p.add_argument("--dir", default=".", help="target directory (default: current)")
    p.set_defaults(func=run)


def create(name: str, directory: str = ".") -> list[str]:
    """Write ``NAME.py``, ``test_NAME.py`` and ``NAME.conf`` into ``directory``.

    Raises
    ------
    BVSError
        For an invalid name or when a target file exists (nothing is written).
    """
    if not name.isidentifier() or keyword.iskeyword(name) or name.startswith("_"):
        raise BVSError(f"invalid module name {name!r}: use a Python identifier such as "
                       "'EdgeDetector'")
    if not name[0].isupper():
        raise BVSError(f"invalid module name {name!r}: module libraries start with a capital "
                       f"letter (e.g. {name[:1].upper() + name[1:]!r})")
    files = {f"{name}.py": "module.py.tmpl", f"test_{name}.py": "test_module.py.tmpl",
             f"{name}.conf": "module.conf.tmpl"}
    targets = {os.path.join(directory, f): t for f, t in files.items()}
    existing = [p for p in targets if os.path.exists(p)]
    if existing:
        raise BVSError(f"refusing to overwrite existing file(s): {', '.join(existing)}")
    os.makedirs(directory, exist_ok=True)
    lower = name[0].lower() + name[1:]
    tmpl_dir = resources.files("bvs") / "templates"
    for path, tmpl in targets.items():
        text = Template((tmpl_dir / tmpl).read_text(encoding="utf-8"))
        with open(path, "x", encoding="utf-8") as fh:
            fh.write(text.substitute(name=name, lower=lower))
    return list(targets)


def run(args) -> int:
    for path in create(args.name, args.dir):
        print(f"wrote {path}")
    print(f"try it: cd {args.dir} && bvs run {args.name}.conf")
    return 0
