"""Bounded reading of the files a user names: one reader for every loader.

Scenarios, suites, hyperparameter files and the ``config.yml`` beside a trained model are read
by :func:`read_text` and parsed by :func:`load_yaml`, an occupancy grid's image by
:func:`read_bytes`; the rules (docs/reliability.md):

* only a regular file is read (``os.stat`` before the open, ``os.fstat`` after it: a FIFO, a
  device, a socket or a directory is refused in one line, and the open itself cannot block);
* at most ``limit`` bytes (:data:`MAX_YAML_BYTES` by default): a larger file is refused from its
  size, a file that grows while read is refused at ``limit + 1`` bytes;
* UTF-8 text: a bad byte is one error naming its offset;
* YAML through libyaml's event stream, building plain Python objects: at most
  :data:`MAX_VALUES` values (an alias counts as every value it stands for, so an alias bomb is
  refused before anything reads it), :data:`MAX_DEPTH` levels of nesting, an alias only to a
  finished anchor (no recursive documents), a key at most once per mapping, only the standard
  tags (no ``!!python/...``);
* every text from the file that reaches an error message goes through :func:`shown`: control
  and other non-printable characters escaped, at most a short excerpt.

Errors are :class:`InputError` (a ``ValueError``) with ``field`` and ``reason``; each loader turns
them into its own error type with the file's name in front.
"""

from __future__ import annotations

import math
import os
import re
import stat
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml
import yaml.constructor
import yaml.resolver

try:
    import yaml.cyaml
except ImportError:  # PyYAML without libyaml: the pure-Python parser, slower
    pass

__all__ = [
    "MAX_YAML_BYTES",
    "MAX_IMAGE_BYTES",
    "MAX_VALUES",
    "MAX_DEPTH",
    "MAX_ALIASES",
    "InputError",
    "read_text",
    "read_bytes",
    "load_yaml",
    "read_yaml",
    "shown",
    "printable",
]

MAX_YAML_BYTES = 4 * 2**20  # 4 MiB: a traced 5,000 m^2 floor at 5 cm is about 1 MB of YAML
# 64 MiB: an occupancy grid's image; a 5,000 m^2 floor at 5 cm (2 million cells) is 2 MB as a
# binary PGM, 8 MB at most as a plain (P2) one
MAX_IMAGE_BYTES = 64 * 2**20
MAX_VALUES = 500_000  # scalars, lists and mappings, aliases expanded (166k vertices, ~4 MB)
MAX_DEPTH = 64  # nesting levels (a scenario needs 4: obstacles, polygon, vertex, number)
MAX_ALIASES = 10_000  # aliases in one document (each also counts as all it stands for)
_EXCERPT = 40  # characters of file text an error message may show


class InputError(ValueError):
    """A file that cannot be read or parsed: ``str()`` is ``"FIELD: reason"``."""

    def __init__(self, field: str, reason: str):
        self.field, self.reason = printable(field, 80), printable(reason)
        super().__init__(f"{self.field}: {self.reason}")


# --- text shown in messages ------------------------------------------------------------------


def printable(text: str, limit: int | None = None) -> str:
    """``text`` with every non-printable character (terminal escapes, newlines, NUL, bidi
    controls) written as a Python escape, cut to ``limit`` characters (with ``...``)."""
    text = str(text)
    if limit is not None and len(text) > limit:
        text = text[:limit] + "..."
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii")
                   for c in text)


def shown(value: Any, limit: int = _EXCERPT) -> str:
    """``repr(value)`` for an error message: escaped, integers of more than 20 digits shortened
    (``12345678...6789 (100 digits)``), and at most about ``limit`` characters."""
    if isinstance(value, int) and not isinstance(value, bool):
        digits = len(str(abs(value))) if abs(value) < 10**4000 else None
        if digits is None or digits > 20:
            text = str(value) if digits is not None else None
            return (f"{text[:8]}...{text[-4:]} ({digits} digits)" if text
                    else "an integer of more than 4,000 digits")
        return str(value)
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    import reprlib

    short = reprlib.Repr()
    (short.maxlevel, short.maxlist, short.maxtuple, short.maxdict, short.maxstring,
     short.maxother, short.maxlong) = 3, 6, 6, 6, limit, limit, 24
    return printable(short.repr(value), limit + 20)


# --- reading -------------------------------------------------------------------------------------


def read_text(path: str | os.PathLike, limit: int = MAX_YAML_BYTES) -> str:
    """The UTF-8 text of the regular file ``path`` (symlinks followed), at most ``limit`` bytes;
    :class:`InputError` on field ``file`` otherwise (no such file, not a regular file, too large,
    unreadable, not UTF-8)."""
    data = read_bytes(path, limit)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError("file", f"not UTF-8 text (byte 0x{data[exc.start]:02x} at offset "
                                 f"{exc.start})") from None


def read_bytes(path: str | os.PathLike, limit: int = MAX_YAML_BYTES) -> bytes:
    """The bytes of the regular file ``path`` (symlinks followed), at most ``limit`` bytes (an
    occupancy grid's image reads with :data:`MAX_IMAGE_BYTES`); :class:`InputError` on field
    ``file`` otherwise (no such file, not a regular file, too large, unreadable)."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise InputError("file", "no such file") from None
    except OSError as exc:
        raise InputError("file", f"cannot read ({exc.strerror or exc})") from None
    _check_regular(st.st_mode, st.st_size, limit)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(path, flags | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise InputError("file", f"cannot read ({exc.strerror or exc})") from None
    try:
        st = os.fstat(fd)  # the file opened may not be the one stat'ed (a swap in between)
        _check_regular(st.st_mode, st.st_size, limit)
        chunks, size = [], 0
        while size <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as exc:
        raise InputError("file", f"cannot read ({exc.strerror or exc})") from None
    finally:
        os.close(fd)
    if size > limit:
        raise InputError("file", f"larger than the limit of {_bytes(limit)} (it grew while read)")
    return b"".join(chunks)


def _check_regular(mode: int, size: int, limit: int) -> None:
    if stat.S_ISDIR(mode):
        raise InputError("file", "is a directory, not a file")
    if not stat.S_ISREG(mode):
        kind = ("a FIFO" if stat.S_ISFIFO(mode) else "a device" if stat.S_ISCHR(mode)
                or stat.S_ISBLK(mode) else "a socket" if stat.S_ISSOCK(mode) else "special")
        raise InputError("file", f"is {kind}, not a regular file (only regular files are read)")
    if size > limit:
        raise InputError("file", f"is {_bytes(size)}, larger than the limit of {_bytes(limit)}")


def _bytes(n: int) -> str:
    return f"{n / 2**20:.1f} MiB" if n >= 2**20 else f"{n} bytes"


def read_yaml(path: str | os.PathLike, limit: int = MAX_YAML_BYTES, **limits: int) -> Any:
    """:func:`load_yaml` of :func:`read_text`."""
    return load_yaml(read_text(path, limit), **limits)


# --- YAML ----------------------------------------------------------------------------------------

# plain scalars that PyYAML's resolver and constructor turn into exactly float(text) / int(text)
_PLAIN_FLOAT = re.compile(r"[-+]?(?:[0-9]+\.[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?\Z")
_PLAIN_INT = re.compile(r"[-+]?(?:0|[1-9][0-9]*)\Z")
_E_FLOAT = re.compile(r"[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+\Z")
_STD = "tag:yaml.org,2002:"
_SCALAR_TAGS = {f"{_STD}{t}" for t in ("null", "bool", "int", "float", "str", "timestamp",
                                       "binary")}
_Parser = getattr(getattr(yaml, "cyaml", None), "CParser", None)  # libyaml, where installed
_MERGE = object()  # a plain ``<<`` key: YAML's merge


class _Scalars(yaml.SafeLoader):
    """PyYAML's safe resolver and constructors for the scalars of the fast path's slow cases,
    plus floats in YAML 1.2 / JSON form (``1e3``, ``2.5E-1``)."""

    def __init__(self):  # no stream: only resolve() and the scalar constructors are used
        yaml.resolver.Resolver.__init__(self)
        yaml.constructor.SafeConstructor.__init__(self)


_Scalars.add_implicit_resolver(f"{_STD}float", _E_FLOAT, list("-+.0123456789"))


class _Frame:
    __slots__ = ("kind", "value", "anchor", "key", "has_key", "keys", "merges", "path", "size",
                 "line")

    def __init__(self, kind, anchor, path, line):
        self.kind, self.anchor, self.path, self.line = kind, anchor, path, line
        self.value: Any = [] if kind == "seq" else {}
        self.key, self.has_key, self.keys, self.merges, self.size = None, False, set(), [], 1


def load_yaml(text: str, max_values: int = MAX_VALUES, max_depth: int = MAX_DEPTH,
              max_aliases: int = MAX_ALIASES) -> Any:
    """The first YAML document of ``text`` as plain Python objects (dict, list, str, int, float,
    bool, None, date), with the limits of the module docstring; :class:`InputError` naming the
    field (a dotted path) and the line otherwise."""
    parser = (_Parser if _Parser is not None else yaml.SafeLoader)(text)
    try:
        return _build(parser, max_values, max_depth, max_aliases)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = exc.problem or str(exc).splitlines()[0]
        raise InputError("<yaml>", f"not valid YAML{where}: {printable(problem, 80)}") from None
    except yaml.YAMLError as exc:
        raise InputError("<yaml>", f"not valid YAML: {printable(str(exc).splitlines()[0], 80)}"
                         ) from None
    finally:
        dispose = getattr(parser, "dispose", None)
        if dispose is not None:
            dispose()


def _build(parser, max_values: int, max_depth: int, max_aliases: int) -> Any:
    """Objects from the event stream of ``parser`` (no node graph: memory is the result's)."""
    scalars = _Scalars()
    anchors: dict[str, tuple[Any, int]] = {}
    stack: list[_Frame] = []
    total, n_aliases, result = 0, 0, None
    alias_event, scalar_event = yaml.AliasEvent, yaml.ScalarEvent
    float_match, int_match = _PLAIN_FLOAT.match, _PLAIN_INT.match
    while True:
        event = parser.get_event()
        if type(event) is scalar_event:  # the fast path: most events are plain numbers
            value, size = None, 1
            if event.tag is None and event.implicit[0] and event.anchor is None:
                text = event.value
                if float_match(text):
                    value = float(text)
                elif int_match(text) and len(text) < 4000:
                    value = int(text)
            if value is None:
                value = _scalar(scalars, event, stack)
                if event.anchor is not None:
                    anchors[event.anchor] = (value, size)
        elif isinstance(event, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
            _start(event, stack, max_depth)
            continue
        elif isinstance(event, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
            frame = stack.pop()
            if frame.kind == "map":
                _apply_merges(frame)
            value, size = frame.value, frame.size
            if frame.anchor is not None:
                anchors[frame.anchor] = (value, size)
        elif isinstance(event, yaml.AliasEvent):
            n_aliases += 1
            value, size = _alias(event, anchors, stack, n_aliases, max_aliases)
        elif isinstance(event, yaml.StreamEndEvent):
            return result
        elif isinstance(event, yaml.DocumentEndEvent):
            break
        else:  # stream and document starts
            continue
        total += size if type(event) is alias_event else 1  # a closed list: its items counted
        if total > max_values:
            raise InputError(_child_path(stack) or "<root>",
                             f"more than {max_values:,} values (aliases counted as what they "
                             f"stand for) at line {_line(event)}")
        if stack:
            _add(stack[-1], value, size, event)
        else:
            result = value
    if isinstance(parser.get_event(), yaml.DocumentStartEvent):
        raise InputError("<yaml>", "more than one YAML document (--- starts a second one)")
    return result


def _line(event) -> int:
    return event.start_mark.line + 1 if event.start_mark else 0


def _start(event, stack: list[_Frame], max_depth: int) -> None:
    kind = "seq" if isinstance(event, yaml.SequenceStartEvent) else "map"
    path = _child_path(stack)
    _check_tag(event.tag, f"{_STD}{kind}", path)
    if len(stack) >= max_depth:
        raise InputError(path or "<root>",
                         f"nested more than {max_depth} levels deep (line {_line(event)})")
    stack.append(_Frame(kind, event.anchor, path, _line(event)))


def _alias(event, anchors, stack: list[_Frame], n_aliases: int, max_aliases: int):
    """The value and size of the anchor an alias names (a finished one)."""
    if event.anchor not in anchors:
        open_ = any(f.anchor == event.anchor for f in stack)
        raise InputError(_child_path(stack) or "<root>",
                         f"alias *{printable(event.anchor, 20)} refers to "
                         + ("its own enclosing value (a recursive document)" if open_
                            else "no anchor defined before it") + f" (line {_line(event)})")
    if n_aliases > max_aliases:
        raise InputError(_child_path(stack) or "<root>",
                         f"more than {max_aliases} aliases (line {_line(event)})")
    return anchors[event.anchor]


def _child_path(stack: list[_Frame]) -> str:
    if not stack:
        return ""
    top = stack[-1]
    if top.kind == "seq":
        return f"{top.path}[{len(top.value)}]"
    if not top.has_key:
        return top.path
    key = top.key if isinstance(top.key, str) else "<<" if top.key is _MERGE else repr(top.key)
    return f"{top.path}.{key}" if top.path else key


def _add(frame: _Frame, value: Any, size: int, event) -> None:
    frame.size += size
    if frame.kind == "seq":
        frame.value.append(value)
        return
    if not frame.has_key:
        frame.key, frame.has_key = value, True
        frame.line = _line(event)
        return
    key, frame.has_key = frame.key, False
    if key is _MERGE:
        frame.merges.append((value, frame.path, frame.line))
        return
    try:
        hash(key)
    except TypeError:
        raise InputError(frame.path or "<root>",
                         f"a key is a {type(key).__name__}, not a value (line {frame.line})"
                         ) from None
    if key in frame.keys:
        shown_key = key if isinstance(key, str) else repr(key)
        field = f"{frame.path}.{shown_key}" if frame.path else str(shown_key)
        raise InputError(field, f"key given twice (again at line {frame.line})")
    frame.keys.add(key)
    frame.value[key] = value


def _apply_merges(frame: _Frame) -> None:
    """``<<: *anchor`` (or a list of them): the anchored mappings' keys that the mapping does
    not give itself, the first merged mapping first (YAML's merge key)."""
    if not frame.merges:
        return
    merged: dict = {}
    for value, path, line in frame.merges:
        for m in value if isinstance(value, list) else [value]:
            if not isinstance(m, Mapping):
                raise InputError(f"{path}.<<" if path else "<<",
                                 f"a merge takes a mapping or a list of them (line {line})")
            for k, v in m.items():
                merged.setdefault(k, v)
    merged.update(frame.value)
    frame.value = merged


def _check_tag(tag: str | None, default: str, path: str) -> None:
    if tag is None or tag in ("!", default):
        return
    raise InputError(path or "<root>", f"tag {printable(tag, 40)} is not allowed here "
                                       "(only plain YAML values are read)")


def _scalar(scalars: _Scalars, event, stack: list[_Frame]) -> Any:
    """A scalar the fast path of :func:`_build` left: PyYAML's safe resolution of it."""
    value, tag = event.value, event.tag
    path = _child_path(stack)
    if event.implicit[0] and tag is None:
        if _PLAIN_INT.match(value) and len(value) >= 4000:
            raise InputError(path or "<root>", "an integer of 4,000 digits or more")
        if value == "<<":
            return _MERGE
        tag = scalars.resolve(yaml.ScalarNode, value, event.implicit)
    elif tag is None or tag == "!":
        tag = f"{_STD}str"
    if tag not in _SCALAR_TAGS:
        raise InputError(path or "<root>", f"tag {printable(tag, 40)} is not allowed "
                                           "(only plain YAML values are read)")
    node = yaml.ScalarNode(tag, value, event.start_mark, event.end_mark, event.style)
    try:
        return scalars.yaml_constructors[tag](scalars, node)
    except ValueError as exc:  # an int of more than 4,300 digits, a bad date
        raise InputError(path or "<root>",
                         f"value cannot be read ({printable(str(exc).split(';')[0], 60)})"
                         ) from None


def is_inside(path: str | os.PathLike, directory: str | os.PathLike) -> bool:
    """Whether ``path`` resolves (symlinks followed) to a point inside ``directory``."""
    p, d = Path(os.path.realpath(path)), Path(os.path.realpath(directory))
    return p == d or d in p.parents
