"""The configuration subsystem (thesis 3.2.4, figure 3.2).

Syntax, rule by rule:

- ``#`` starts a comment, except inside single or double quotes.
- ``[section]`` opens a section; section names and keys are case-insensitive,
  values keep their case. A section may be opened again; its options merge.
- ``key = value``. Whitespace inside a key is removed (``option 2`` is the key
  ``option2``). A value is trimmed at both ends and keeps its inner spaces;
  quoted text is kept exactly, quotes removed.
- ``a, "b c", 'd'``: unquoted commas separate list elements.
- ``key += value`` appends and turns the option into a list.
- ``source FILE`` includes FILE, resolved relative to the including file; includes
  nest at most :data:`MAX_INCLUDE_DEPTH` levels.
- Booleans: ``1 true True TRUE on On ON yes Yes YES`` are true (figure 3.2),
  ``0 false False FALSE off Off OFF no No NO`` are false; a typed getter refuses
  any other word (:func:`parse_bool`).
- A redefinition takes the later value and logs a warning naming both
  locations; an option before any section is ignored with a warning.
- Every entry remembers the file and line it was written at, and the folder that
  relative paths in it resolve against (:func:`resolve_path`): the folder of that
  file, or the working directory for ``--set``.
- Every other fault raises :class:`ConfigError` with ``file:line``.
"""

from __future__ import annotations

import contextlib
import logging
import os
import typing
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import ConfigError

log = logging.getLogger("bvs.config")

#: The boolean words, the one list every command derives from: figure 3.2's true
#: words, and their opposites in the same three spellings.
TRUE_WORDS = frozenset({"1", "true", "True", "TRUE", "on", "On", "ON", "yes", "Yes", "YES"})
FALSE_WORDS = frozenset({"0", "false", "False", "FALSE", "off", "Off", "OFF", "no", "No", "NO"})
#: The accepted words as shown in error messages and docs.
BOOL_WORDS_TEXT = ("true: 1 true True TRUE on On ON yes Yes YES; "
                   "false: 0 false False FALSE off Off OFF no No NO")

#: ``source`` nesting limit: a deeper chain is a ConfigError, not a RecursionError.
MAX_INCLUDE_DEPTH = 64

Value = str | list[str]


@dataclass(frozen=True)
class Origin:
    """Where a value (or one list element) was written."""

    file: str
    line: int
    base_dir: str = ""  #: folder that relative paths in the value resolve against

    @property
    def where(self) -> str:
        return f"{self.file}:{self.line}" if self.line else self.file


@dataclass
class Entry:
    """One resolved option: its value and where it was (last) set.

    ``origins`` holds one :class:`Origin` per list element when ``+=`` built the list
    from several lines (or files); otherwise every element comes from ``file:line``.
    """

    value: Value
    file: str
    line: int
    base_dir: str = ""
    origins: list[Origin] | None = None

    @property
    def where(self) -> str:
        return f"{self.file}:{self.line}" if self.line else self.file

    def element_origins(self) -> list[Origin]:
        """One :class:`Origin` per element of the value (one for a plain string)."""
        if self.origins is not None:
            return self.origins
        n = len(self.value) if isinstance(self.value, list) else 1
        return [Origin(self.file, self.line, self.base_dir)] * n


# ---------------------------------------------------------------------------
# lexical helpers


def _scan_unquoted(text: str, char: str) -> tuple[int, str]:
    """Index of the first ``char`` outside quotes (-1 if none) and the quote left open."""
    quote = ""
    for i, ch in enumerate(text):
        if quote:
            if ch == quote:
                quote = ""
        elif ch in "\"'":
            quote = ch
        elif ch == char:
            return i, ""
    return -1, quote


def _strip_comment(text: str, where: str) -> str:
    """Cut at the first ``#`` outside quotes; reject an unterminated quote."""
    i, open_quote = _scan_unquoted(text, "#")
    if open_quote:
        raise ConfigError(f"{where}: unterminated {open_quote} quote in {text.strip()!r}")
    return text if i < 0 else text[:i]


def _find_unquoted(text: str, char: str) -> int:
    return _scan_unquoted(text, char)[0]


def parse_value(text: str, where: str = "<value>") -> Value:
    """Parse the right-hand side of an option into a string or a list of strings.

    Parameters
    ----------
    text : str
        The value text, comments already removed.
    where : str
        Location used in error messages.

    Returns
    -------
    str or list of str
        A list when the text holds unquoted commas, else a string.

    Examples
    --------
    >>> parse_value('  a b  ')
    'a b'
    >>> parse_value('elementOne, "element Two", \\'element Three\\'')
    ['elementOne', 'element Two', 'element Three']
    """
    elements: list[str] = []
    segments: list[tuple[str, bool]] = []  # (text, quoted) of the element being read
    buf: list[str] = []
    quote = ""

    def flush_unquoted() -> None:
        if buf:
            segments.append(("".join(buf), False))
            buf.clear()

    def end_element() -> None:
        flush_unquoted()
        if segments and not segments[0][1]:
            segments[0] = (segments[0][0].lstrip(), False)
        if segments and not segments[-1][1]:
            segments[-1] = (segments[-1][0].rstrip(), False)
        elements.append("".join(s for s, _ in segments))
        segments.clear()

    for ch in text:
        if quote:
            if ch == quote:
                segments.append(("".join(buf), True))
                buf.clear()
                quote = ""
            else:
                buf.append(ch)
        elif ch in "\"'":
            flush_unquoted()
            quote = ch
        elif ch == ",":
            end_element()
        else:
            buf.append(ch)
    if quote:
        raise ConfigError(f"{where}: unterminated {quote} quote in {text.strip()!r}")
    end_element()
    return elements[0] if len(elements) == 1 else elements


# ---------------------------------------------------------------------------
# conversion


def to_bool(text: str) -> bool:
    """Figure 3.2's literal rule: only the listed words are true, any other text false.

    Options and typed getters use the strict :func:`parse_bool` instead.
    """
    return text.strip() in TRUE_WORDS


def parse_bool(text: str, what: str = "value") -> bool:
    """A boolean word of :data:`TRUE_WORDS` or :data:`FALSE_WORDS`; anything else is an error.

    Examples
    --------
    >>> parse_bool("On"), parse_bool("no")
    (True, False)
    >>> parse_bool("maybe", "option a.b")
    Traceback (most recent call last):
    ...
    bvs.errors.ConfigError: option a.b: 'maybe' is not a boolean; accepted words: true: ...
    """
    word = text.strip()
    if word in TRUE_WORDS:
        return True
    if word in FALSE_WORDS:
        return False
    raise ConfigError(f"{what}: {text!r} is not a boolean; accepted words: {BOOL_WORDS_TEXT}")


def resolve_path(text: str, base_dir: str | None) -> str:
    """A relative path made absolute against ``base_dir`` (``~`` expanded).

    Empty text, absolute paths, URLs (``scheme://...``) and a missing ``base_dir``
    leave the text as it is.

    Examples
    --------
    >>> resolve_path("data/x.png", "/cfg")
    '/cfg/data/x.png'
    >>> resolve_path("/abs/x.png", "/cfg"), resolve_path("", "/cfg")
    ('/abs/x.png', '')
    """
    if not text or not base_dir or "://" in text:
        return text
    path = os.path.expanduser(text)
    return path if os.path.isabs(path) else os.path.normpath(os.path.join(base_dir, path))


def convert(value: Value, tp: Any, what: str = "option") -> Any:
    """Convert a raw config value to ``tp`` (str, int, float, bool or ``list[T]``).

    Raises
    ------
    ConfigError
        When the text does not convert; the message names ``what`` and the text.

    Examples
    --------
    >>> convert("3", int)
    3
    >>> convert(["1", "2"], list[float])
    [1.0, 2.0]
    >>> convert("on", bool)
    True
    """
    origin = typing.get_origin(tp)
    if origin in (list, tuple) or tp in (list, tuple):
        args = typing.get_args(tp)
        inner = args[0] if args else str
        items = value if isinstance(value, list) else ([] if value == "" else [value])
        return [convert(v, inner, what) for v in items]
    if isinstance(value, list):
        if tp is str:
            return ", ".join(value)
        raise ConfigError(f"{what}: expected one {tp.__name__}, got a list {value!r}")
    if not isinstance(value, str):
        # Already a Python value (programmatic options): check, do not parse.
        if tp is float and isinstance(value, int | float) and not isinstance(value, bool):
            return float(value)
        if tp is object or isinstance(value, tp):
            return value
        if tp is str and isinstance(value, int | float):
            return str(value)
        raise ConfigError(f"{what}: expected {tp.__name__}, got {value!r}")
    if tp is bool:
        return parse_bool(value, what)
    try:
        if tp is int:
            return int(value.strip(), 0) if value.strip().lower().startswith("0x") else int(value)
        if tp is float:
            return float(value)
        if tp is str or tp is object:
            return value
        return tp(value)
    except (ValueError, TypeError) as exc:
        name = getattr(tp, "__name__", str(tp))
        raise ConfigError(f"{what}: cannot convert {value!r} to {name}") from exc


# ---------------------------------------------------------------------------
# the config store


class Config:
    """Options by ``(section, key)``, both lowercase, with their source locations.

    Build one with :meth:`from_file`, :meth:`from_string` or empty, then apply
    command-line overrides with :meth:`set`.

    Parameters
    ----------
    tolerant : bool
        Collect every faulty line in :attr:`errors` and go on parsing, instead of
        raising at the first (``bvs config --check`` reports them all).

    Examples
    --------
    >>> cfg = Config.from_string("[Cam]\\nWidth = 640\\nlist = a\\nlist += b\\n")
    >>> cfg.get("cam", "width", int)
    640
    >>> cfg.get("CAM", "list", list[str])
    ['a', 'b']
    """

    def __init__(self, tolerant: bool = False) -> None:
        self._entries: dict[tuple[str, str], Entry] = {}
        self.files: list[str] = []
        self.errors: list[ConfigError] | None = [] if tolerant else None

    # -- construction -------------------------------------------------------

    @classmethod
    def from_file(cls, path: str | os.PathLike[str], tolerant: bool = False) -> Config:
        cfg = cls(tolerant)
        cfg.load_file(path)
        return cfg

    @classmethod
    def from_string(cls, text: str, name: str = "<string>", base_dir: str | None = None,
                    tolerant: bool = False) -> Config:
        cfg = cls(tolerant)
        cfg.load_string(text, name, base_dir)
        return cfg

    def load_file(self, path: str | os.PathLike[str], _stack: tuple[str, ...] = (),
                  _where: str | None = None) -> None:
        """Parse a config file into this store (later values win)."""
        prefix = f"{_where}: " if _where else ""
        try:
            resolved = os.path.realpath(path)
        except (OSError, ValueError) as exc:  # ValueError: embedded NUL byte
            raise ConfigError(f"{prefix}cannot read config file {str(path)!r}: {exc}") from exc
        if resolved in _stack:
            chain = " -> ".join([*_stack, resolved])
            raise ConfigError(f"{_where or path}: source loop: {chain}")
        if len(_stack) >= MAX_INCLUDE_DEPTH:
            raise ConfigError(f"{prefix}includes (source) nested deeper than "
                              f"{MAX_INCLUDE_DEPTH} levels ({_stack[0]} -> ... -> {_stack[-1]} "
                              f"-> {resolved})")
        try:
            text = Path(path).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            raise ConfigError(f"{prefix}cannot read config file {str(path)!r}: {exc}") from exc
        self.files.append(str(path))
        self._parse(text, str(path), os.path.dirname(os.path.abspath(path)), (*_stack, resolved))

    def load_string(self, text: str, name: str = "<string>", base_dir: str | None = None) -> None:
        self._parse(text, name, os.path.abspath(base_dir or os.getcwd()), ())

    def _parse(self, text: str, name: str, base_dir: str, stack: tuple[str, ...]) -> None:
        state: list[str | None] = [None]  # the current section, shared with _parse_line
        for lineno, raw in enumerate(text.splitlines(), start=1):
            try:
                self._parse_line(raw, name, lineno, base_dir, stack, state)
            except ConfigError as exc:
                if self.errors is None:
                    raise
                self.errors.append(exc)

    def _parse_line(self, raw: str, name: str, lineno: int, base_dir: str,
                    stack: tuple[str, ...], state: list[str | None]) -> None:
        where = f"{name}:{lineno}"
        line = _strip_comment(raw, where).strip()
        if not line:
            return
        if line.startswith("["):
            end = _find_unquoted(line, "]")
            if end < 0:
                raise ConfigError(f"{where}: missing ']' in section header {line!r}")
            if line[end + 1:].strip():
                raise ConfigError(f"{where}: text after section header {line!r}")
            section = "".join(line[1:end].split()).lower()
            if not section:
                raise ConfigError(f"{where}: empty section name")
            state[0] = section
            return
        eq = _find_unquoted(line, "=")
        if eq < 0:
            words = line.split(None, 1)
            if words[0].lower() == "source" and len(words) == 2:
                target = parse_value(words[1], where)
                if isinstance(target, list):
                    raise ConfigError(f"{where}: source takes one file, got {target!r}")
                path = target if os.path.isabs(target) else os.path.join(base_dir, target)
                self.load_file(path, stack, where)
                return
            raise ConfigError(f"{where}: expected 'key = value', '[section]' or "
                              f"'source FILE', got {line!r}")
        append = eq > 0 and line[eq - 1] == "+"
        key = "".join(line[: eq - 1 if append else eq].split()).lower()
        if not key:
            raise ConfigError(f"{where}: option without a name: {line!r}")
        value = parse_value(line[eq + 1:], where)
        if state[0] is None:
            log.warning("%s: option %r before any section is ignored", where, key)
            return
        self._store(state[0], key, value, append, name, lineno, base_dir)

    def _store(self, section: str, key: str, value: Value, append: bool,
               file: str, line: int, base_dir: str = "") -> None:
        old = self._entries.get((section, key))
        if append:
            items = value if isinstance(value, list) else [value]
            origin = Origin(file, line, base_dir)
            if old is None:
                self._entries[(section, key)] = Entry(list(items), file, line, base_dir,
                                                      [origin] * len(items))
                return
            # In place, so that N appends cost O(N) in all (a copy each time was O(N^2)).
            origins = list(old.element_origins()) if old.origins is None else old.origins
            if not isinstance(old.value, list):
                old.value = [old.value]
            old.value.extend(items)
            origins.extend([origin] * len(items))
            old.origins, old.file, old.line, old.base_dir = origins, file, line, base_dir
            return
        if old is not None:
            log.warning("%s:%d: redefinition of %s.%s (first set at %s); the later value wins",
                        file, line, section, key, old.where)
        self._entries[(section, key)] = Entry(value, file, line, base_dir)

    # -- overrides ----------------------------------------------------------

    def set(self, assignment: str, origin: str = "--set") -> tuple[str, str]:
        """Apply ``section.option=value`` (lists as ``a,b,c``); returns the key pair.

        The entry's location reads ``ORIGIN section.option=value``, and relative
        paths in it resolve against the working directory.
        """
        eq = assignment.find("=")
        dot = assignment.find(".")
        if eq < 0 or dot < 0 or dot > eq:
            raise ConfigError(f"{origin}: expected section.option=value, got {assignment!r}")
        section = "".join(assignment[:dot].split()).lower()
        key = "".join(assignment[dot + 1: eq].split()).lower()
        if not section or not key:
            raise ConfigError(f"{origin}: expected section.option=value, got {assignment!r}")
        self._entries[(section, key)] = Entry(parse_value(assignment[eq + 1:], origin),
                                              f"{origin} {assignment.strip()}", 0, os.getcwd())
        return section, key

    def apply_overrides(self, assignments: Iterable[str], origin: str = "--set") -> None:
        for a in assignments:
            self.set(a, origin)

    # -- access -------------------------------------------------------------

    def entry(self, section: str, key: str) -> Entry | None:
        return self._entries.get((section.lower(), "".join(key.split()).lower()))

    def has(self, section: str, key: str) -> bool:
        return self.entry(section, key) is not None

    def get(self, section: str, key: str, tp: Any = str, default: Any = None) -> Any:
        """Typed getter; ``default`` is returned (unconverted) when the option is absent."""
        e = self.entry(section, key)
        if e is None:
            return default
        return convert(e.value, tp, f"{e.where}: option {section.lower()}.{key.lower()}")

    def raw(self, section: str, key: str) -> Value | None:
        e = self.entry(section, key)
        return None if e is None else e.value

    def section(self, section: str) -> dict[str, Entry]:
        s = section.lower()
        return {k: e for (sec, k), e in self._entries.items() if sec == s}

    @contextlib.contextmanager
    def hidden(self, section: str, keys: Iterable[str]) -> Iterator[None]:
        """Within the block the entries ``keys`` of ``section`` are absent (as though
        never written), e.g. to build a module around option values known to be bad."""
        s = section.lower()
        taken = {(s, k.lower()): self._entries.pop((s, k.lower()))
                 for k in keys if (s, k.lower()) in self._entries}
        try:
            yield
        finally:
            self._entries.update(taken)

    def sections(self) -> list[str]:
        return list(dict.fromkeys(sec for sec, _ in self._entries))

    def items(self) -> Iterator[tuple[str, str, Entry]]:
        for (sec, key), e in self._entries.items():
            yield sec, key, e

    def as_dict(self) -> dict[str, Value]:
        """``{"section.option": value}``, the shape of ``bvs config --json``."""
        return {f"{sec}.{key}": e.value for (sec, key), e in self._entries.items()}
