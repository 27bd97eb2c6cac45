"""The loader (thesis 3.3.1): find module libraries, import them, reload them.

A library name resolves, in this order:

1. a built-in module, ``bvs/modules/<name>.py`` defining class ``<name>``;
2. an installed entry point of group ``bvs.modules`` called ``<name>``
   (pointing at a ``bvs.Module`` subclass, or at a Python module holding a
   class ``<name>``);
3. a file ``<name>.py`` in one of the ``[bvs] modulePath`` directories,
   defining a ``bvs.Module`` subclass ``<name>``.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.machinery
import importlib.metadata
import importlib.util
import logging
import os
import pkgutil
import sys
import types
from dataclasses import dataclass

from .errors import LoaderError
from .module import Module
from .suggest import did_you_mean

log = logging.getLogger("bvs.loader")

BUILTIN_PACKAGE = "bvs.modules"
ENTRY_POINT_GROUP = "bvs.modules"
_FILE_PREFIX = "bvs_user_modules"


@dataclass
class LibraryRef:
    """Where a library was found: ``kind`` is builtin, entrypoint or file."""

    name: str
    kind: str
    origin: str


class Loader:
    """Resolve and (re)load module classes.

    Parameters
    ----------
    module_path : list of str
        Directories searched for ``<library>.py`` files (already absolute or
        relative to the working directory).
    """

    def __init__(self, module_path: list[str] | None = None) -> None:
        self.module_path = [os.path.abspath(p) for p in (module_path or [])]
        self._file_modules: dict[str, types.ModuleType] = {}
        self._warned_shadowed: set[str] = set()
        self._eps: dict[str, importlib.metadata.EntryPoint] | None = None

    # -- discovery ------------------------------------------------------------

    def search_path(self) -> str:
        dirs = ", ".join(self.module_path) or "(no modulePath set)"
        return (f"built-in package {BUILTIN_PACKAGE}; entry points of group "
                f"{ENTRY_POINT_GROUP!r}; modulePath: {dirs}")

    def _entry_points(self) -> dict[str, importlib.metadata.EntryPoint]:
        # Read once per loader: scanning the installed distributions costs about a
        # millisecond, paid by every load of a module otherwise.
        if self._eps is None:
            self._eps = {ep.name: ep
                         for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)}
        return self._eps

    def find(self, library: str) -> LibraryRef:
        """Locate a library without importing it."""
        if library.isidentifier():
            spec = importlib.util.find_spec(f"{BUILTIN_PACKAGE}.{library}")
            if spec is not None:
                self._warn_shadowed(library)
                return LibraryRef(library, "builtin", spec.origin or "")
        eps = self._entry_points()
        if library in eps:
            return LibraryRef(library, "entrypoint", eps[library].value)
        for d in self.module_path:
            path = os.path.join(d, f"{library}.py")
            if os.path.isfile(path):
                return LibraryRef(library, "file", path)
        names = [r.name for r in self.available()]
        raise LoaderError(f"module library {library!r} not found; searched: "
                          f"{self.search_path()}{did_you_mean(library, names)}")

    def _warn_shadowed(self, library: str) -> None:
        """A user library named like a built-in one is never loaded: say so, once."""
        shadowed = [os.path.join(d, f"{library}.py") for d in self.module_path
                    if os.path.isfile(os.path.join(d, f"{library}.py"))]
        if library in self._entry_points():
            shadowed.append(f"entry point {library!r}")
        if shadowed and library not in self._warned_shadowed:
            self._warned_shadowed.add(library)
            log.warning("%s shadow(s) the built-in module library %r, which is the one "
                        "loaded; rename the user module", ", ".join(shadowed), library)

    def available(self) -> list[LibraryRef]:
        """Every library the loader can find, built-ins first."""
        refs: dict[str, LibraryRef] = {}
        pkg = importlib.import_module(BUILTIN_PACKAGE)
        for info in pkgutil.iter_modules(pkg.__path__):
            if not info.name.startswith("_"):
                refs.setdefault(info.name, LibraryRef(info.name, "builtin",
                                                      f"{BUILTIN_PACKAGE}.{info.name}"))
        for name, ep in self._entry_points().items():
            refs.setdefault(name, LibraryRef(name, "entrypoint", ep.value))
        for d in self.module_path:
            if os.path.isdir(d):
                for fn in sorted(os.listdir(d)):
                    if fn.endswith(".py") and not fn.startswith("_"):
                        refs.setdefault(fn[:-3], LibraryRef(fn[:-3], "file",
                                                            os.path.join(d, fn)))
        return sorted(refs.values(), key=lambda r: (r.kind != "builtin", r.name.lower()))

    # -- loading --------------------------------------------------------------

    def load_class(self, library: str) -> type[Module]:
        """Import a library and return its module class."""
        ref = self.find(library)
        return self._import(ref, reload=False)

    def reload_class(self, library: str) -> type[Module]:
        """Re-import a library's source and return the fresh class.

        The old code stays in place when the import fails (the error is raised
        as :class:`LoaderError` for the caller to log).
        """
        ref = self.find(library)
        return self._import(ref, reload=True)

    def _import(self, ref: LibraryRef, reload: bool) -> type[Module]:
        try:
            if ref.kind == "builtin":
                name = f"{BUILTIN_PACKAGE}.{ref.name}"
                mod = sys.modules.get(name)
                if mod is None:
                    mod = importlib.import_module(name)
                elif reload:
                    mod = _reload_copy(mod, name)
                obj = getattr(mod, ref.name, None)
            elif ref.kind == "entrypoint":
                ep = self._entry_points()[ref.name]
                obj = ep.load()
                if reload:
                    modname = ep.module
                    fresh = _reload_copy(sys.modules[modname], modname)
                    attr = ep.attr or ref.name
                    obj = fresh if not ep.attr else getattr(fresh, attr, None)
                if isinstance(obj, types.ModuleType):
                    obj = getattr(obj, ref.name, None)
            else:
                obj = getattr(self._import_file(ref, reload), ref.name, None)
        except LoaderError:
            raise
        except (Exception, SystemExit) as exc:  # sys.exit() at import must not end the process
            what = (f"the module called sys.exit({exc.code!r})" if isinstance(exc, SystemExit)
                    else f"{type(exc).__name__}: {exc}")
            raise LoaderError(f"cannot import module library {ref.name!r} from {ref.origin}: "
                              f"{what}") from exc
        if not (isinstance(obj, type) and issubclass(obj, Module)):
            raise LoaderError(f"module library {ref.name!r} ({ref.origin}) defines no bvs.Module "
                              f"subclass named {ref.name!r}")
        return obj

    def _import_file(self, ref: LibraryRef, reload: bool) -> types.ModuleType:
        if not reload and ref.origin in self._file_modules:
            return self._file_modules[ref.origin]
        modname = f"{_FILE_PREFIX}.{ref.name}"
        spec = importlib.util.spec_from_file_location(modname, ref.origin)
        if spec is None or spec.loader is None:
            raise LoaderError(f"cannot load {ref.origin}")
        if reload:
            # The bytecode cache is validated by mtime (seconds) and size only: an edit
            # of the same size within the same second would load the stale code.
            cache = importlib.util.cache_from_source(ref.origin)
            with contextlib.suppress(OSError):  # read-only places keep their cache
                os.remove(cache)
        mod = importlib.util.module_from_spec(spec)
        # Register only after a successful exec: a broken file keeps the old one.
        previous = sys.modules.get(modname)
        sys.modules[modname] = mod
        try:
            spec.loader.exec_module(mod)
        except BaseException:
            if previous is not None:
                sys.modules[modname] = previous
            else:
                sys.modules.pop(modname, None)
            raise
        self._file_modules[ref.origin] = mod
        return mod


def _reload_copy(old: types.ModuleType, name: str) -> types.ModuleType:
    """Execute a module's current source into a fresh module object.

    Unlike ``importlib.reload`` this leaves the old module untouched when the
    new source fails, so the running code keeps working.
    """
    spec = importlib.util.find_spec(name)
    if spec is None or spec.loader is None:
        raise LoaderError(f"cannot find the source of {name}")
    importlib.invalidate_caches()
    fresh = importlib.util.module_from_spec(spec)
    if spec.origin and spec.origin.endswith(".py"):
        # Force a recompile from source even within the same second.
        cache = importlib.util.cache_from_source(spec.origin)
        with contextlib.suppress(OSError):  # read-only installs keep their cache
            os.remove(cache)
    spec.loader.exec_module(fresh)
    sys.modules[name] = fresh
    return fresh
