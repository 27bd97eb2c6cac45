"""``bvs new-module NAME``: write a working module skeleton, test and config."""

from __future__ import annotations

import importlib
import keyword
import os
import pkgutil
from importlib import resources
from string import Template

from ..errors import BVSError


def register(sub) -> None:
    p = sub.add_parser("new-module", help="create a module skeleton with a test and a config")
    p.add_argument("name", help="library and class name, e.g. EdgeDetector")
    p.add_argument("--dir", default=".", help="target directory (default: current)")
    p.add_argument("--force", action="store_true",
                   help="allow a name of a built-in module library (the built-in one is what "
                        "configs load, so the new module would be shadowed)")
    p.set_defaults(func=run)


def builtin_libraries() -> list[str]:
    """The names of the built-in module libraries (``bvs/modules/<Name>.py``)."""
    from ..loader import BUILTIN_PACKAGE

    pkg = importlib.import_module(BUILTIN_PACKAGE)
    return sorted(i.name for i in pkgutil.iter_modules(pkg.__path__) if not i.name.startswith("_"))


def create(name: str, directory: str = ".", force: bool = False) -> list[str]:
    """Write ``NAME.py``, ``test_NAME.py`` and ``NAME.conf`` into ``directory``.

    Raises
    ------
    BVSError
        For an invalid name, a name of a built-in library (unless ``force``), or when a
        target file exists (nothing is written).
    """
    if not name.isidentifier() or keyword.iskeyword(name) or name.startswith("_"):
        raise BVSError(f"invalid module name {name!r}: use a Python identifier such as "
                       "'EdgeDetector'")
    if not name[0].isupper():
        raise BVSError(f"invalid module name {name!r}: module libraries start with a capital "
                       f"letter (e.g. {name[:1].upper() + name[1:]!r})")
    same = [b for b in builtin_libraries() if b.lower() == name.lower()]
    if same and not force:
        raise BVSError(f"module name {name!r} is the built-in module library {same[0]!r}: "
                       "configs would load the built-in one, never this module; pick another "
                       "name (or pass --force)")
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
    for path in create(args.name, args.dir, args.force):
        print(f"wrote {path}")
    # paths in a config resolve against its folder, so this runs from here as it stands
    print(f"try it: bvs run {os.path.join(args.dir, args.name + '.conf')}; test it: "
          f"python -m pytest {os.path.join(args.dir, 'test_' + args.name + '.py')}")
    return 0
