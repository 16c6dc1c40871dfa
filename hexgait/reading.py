"""Reading any config file (experiment, hardware, calibration) strictly and at bounded cost,
and reporting its problems one line each: the file, the dotted key, the bad value (shown
shortened, never whole) and what is allowed (docs/config.md). The limits hold whatever a file
holds: only regular files of at most 1 MiB, no more than 32 levels of nesting or 20,000
values (aliases counted as expanded), no duplicate keys, integers of at most 30 digits."""

from __future__ import annotations

import math
import os
import stat
from collections.abc import Mapping
from datetime import date
from itertools import islice
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError


class ConfigError(Exception):
    """A config that cannot be used; `problems` holds one line per problem."""

    def __init__(self, problems: list[str]):
        self.problems = problems
        super().__init__("\n".join(problems))


# ---------------------------------------------------------------------------------------------
# Reading limits: what any config file (experiment, hardware, calibration) may hold. They keep
# the cost of reading and of reporting a bad file bounded whatever the file says.

#: The largest file read, bytes.
MAX_FILE_BYTES = 1 << 20
#: The deepest nesting of mappings and lists.
MAX_DEPTH = 32
#: The most values (scalars, mappings, lists) a file may hold, each alias counted as the
#: values it stands for: a few hundred bytes of nested aliases cannot expand to millions.
MAX_VALUES = 20_000
#: The most digits of an integer (YAML text or a value given to `config_from_mapping`).
MAX_INT_DIGITS = 30
#: The most problem lines reported for one file (then one line saying how many more).
MAX_PROBLEMS = 50
#: The longest problem line; longer ones are cut (the cut ends in "...").
MAX_LINE = 360
#: Bad values are shown cut to this many characters.
MAX_SHOWN = 60

_INT_TAG = "tag:yaml.org,2002:int"
_MERGE_TAG = "tag:yaml.org,2002:merge"


def read_yaml_mapping(path: str | Path, *, empty: str | None = None) -> dict[str, Any]:
    """A YAML file's top-level mapping, or ConfigError with one line naming the file.
    `empty`: the message for an empty file; None: an empty file is an empty mapping.
    Only a regular file of at most MAX_FILE_BYTES is read (a device, FIFO or socket is
    refused before it is opened), and the YAML is read within the limits above."""
    path = Path(path)
    source = str(path)
    data = parse_yaml(_read_text(path, source), source)
    if data is None:
        if empty is not None:
            raise ConfigError([_one_line(f"{source}: {empty}")])
        return {}
    if not isinstance(data, Mapping):
        raise ConfigError([f"{source}: the top level is a {type(data).__name__}, "
                           "expected a mapping of keys"])
    return dict(data)


def _file_kind(mode: int) -> str:
    for test, name in ((stat.S_ISCHR, "character device"), (stat.S_ISBLK, "block device"),
                       (stat.S_ISFIFO, "FIFO (named pipe)"), (stat.S_ISSOCK, "socket")):
        if test(mode):
            return name
    return "special file"


def _check_regular(st: os.stat_result, source: str) -> None:
    if stat.S_ISDIR(st.st_mode):
        raise ConfigError([_one_line(f"{source}: is a folder, expected a YAML file")])
    if not stat.S_ISREG(st.st_mode):
        raise ConfigError([_one_line(f"{source}: is a {_file_kind(st.st_mode)}, not a regular "
                                     "file; expected a YAML file")])
    if st.st_size > MAX_FILE_BYTES:
        raise ConfigError([_one_line(f"{source}: is {st.st_size} bytes; a config file may be "
                                     f"at most 1 MiB ({MAX_FILE_BYTES} bytes)")])


def _read_text(path: Path, source: str) -> str:
    """The file's text: a regular file (after following links) of at most MAX_FILE_BYTES."""
    try:
        _check_regular(os.stat(path), source)  # before opening: a FIFO must not block
        flags = (os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
                 | getattr(os, "O_BINARY", 0))
        fd = os.open(path, flags)
        try:
            _check_regular(os.fstat(fd), source)  # the file may have been swapped meanwhile
            chunks: list[bytes] = []
            size = 0
            while size <= MAX_FILE_BYTES:
                chunk = os.read(fd, MAX_FILE_BYTES + 1 - size)
                if not chunk:
                    break
                chunks.append(chunk)
                size += len(chunk)
        finally:
            os.close(fd)
    except (FileNotFoundError, NotADirectoryError):
        raise ConfigError([_one_line(f"{source}: no such file")]) from None
    except OSError as exc:
        raise ConfigError([_one_line(f"{source}: cannot be read ({exc.strerror or exc})")]
                          ) from None
    except ValueError as exc:  # a path no system call takes (a NUL character)
        raise ConfigError([_one_line(f"{source}: cannot be read ({exc})")]) from None
    if size > MAX_FILE_BYTES:
        raise ConfigError([_one_line(f"{source}: is more than 1 MiB ({MAX_FILE_BYTES} bytes), "
                                     "the most a config file may be")])
    try:
        return b"".join(chunks).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError([_one_line(f"{source}: cannot be read as UTF-8 text ({exc})")]
                          ) from None


class _LimitError(yaml.MarkedYAMLError):
    """A file past a reading limit, or a value YAML cannot construct; `key` is its dotted key
    ("" when unknown)."""

    def __init__(self, problem: str, mark: Any, key: str = ""):
        super().__init__(problem=problem, problem_mark=mark)
        self.key = key


class _BoundedLoader(yaml.SafeLoader):
    """SafeLoader within the reading limits: nesting depth, values counted with aliases
    expanded (a recursive alias is refused), duplicate keys, integer digits; a scalar its
    constructor cannot read is a YAML error at its line instead of a ValueError."""

    def __init__(self, stream: str):
        super().__init__(stream)
        self._path: list[Any] = []
        self._sizes: dict[int, int] = {}  # id(node) -> values it stands for, expanded
        self._values = 0

    def _key(self, *more: Any) -> str:
        return _dotted(tuple(p for p in (*self._path, *more) if p is not None))

    def _count(self, n: int, mark: Any) -> None:
        self._values += n
        if self._values > MAX_VALUES:
            raise _LimitError(f"holds more than {MAX_VALUES} values (aliases counted as the "
                              "values they repeat)", mark, self._key())

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            target = self.anchors.get(event.anchor)
            if target is not None:
                size = self._sizes.get(id(target))
                if size is None:
                    raise _LimitError(f"the alias *{_cut(event.anchor, 40)} refers to a value "
                                      "that contains it", event.start_mark, self._key())
                self._count(size, event.start_mark)
            return super().compose_node(parent, index)
        if parent is None:
            label = None  # the document
        elif isinstance(index, int):
            label = index
        elif isinstance(index, yaml.ScalarNode):
            label = index.value
        elif index is None:
            label = None  # a mapping key
        else:
            label = "<key>"
        self._path.append(label)
        try:
            mark = self.peek_event().start_mark
            if len(self._path) > MAX_DEPTH + 1:
                raise _LimitError(f"nested deeper than {MAX_DEPTH} levels", mark,
                                  _cut(self._key(), 80))
            self._count(1, mark)
            node = super().compose_node(parent, index)
        finally:
            self._path.pop()
        if isinstance(node, yaml.SequenceNode):
            size = 1 + sum(self._sizes[id(child)] for child in node.value)
        elif isinstance(node, yaml.MappingNode):
            size = 1 + sum(self._sizes[id(k)] + self._sizes[id(v)] for k, v in node.value)
        else:
            size = 1
        self._sizes[id(node)] = size
        return node

    def compose_scalar_node(self, anchor: Any) -> Any:
        node = super().compose_scalar_node(anchor)
        if node.tag == _INT_TAG:
            digits = node.value.lstrip("+-").replace("_", "")
            if len(digits) > MAX_INT_DIGITS:
                raise _LimitError(f"an integer of {len(digits)} digits; at most "
                                  f"{MAX_INT_DIGITS} are allowed", node.start_mark,
                                  self._key())
        return node

    def compose_mapping_node(self, anchor: Any) -> Any:
        node = super().compose_mapping_node(anchor)
        first: dict[tuple[str, str], int] = {}
        for key_node, _ in node.value:
            if not isinstance(key_node, yaml.ScalarNode) or key_node.tag == _MERGE_TAG:
                continue
            key = (key_node.tag, key_node.value)
            if key in first:
                raise _LimitError(f"duplicate key at line {key_node.start_mark.line + 1} "
                                  f"(first at line {first[key] + 1}); each key may appear once",
                                  key_node.start_mark, self._key(key_node.value))
            first[key] = key_node.start_mark.line
        return node

    def construct_object(self, node: Any, deep: bool = False) -> Any:
        try:
            return super().construct_object(node, deep=deep)
        except (ValueError, TypeError, KeyError, AttributeError, OverflowError,
                IndexError) as exc:
            tag = str(node.tag).rsplit(":", 1)[-1]
            raise _LimitError(f"{_shown(node.value)} cannot be read as {_cut(tag, 40)} "
                              f"({type(exc).__name__})", node.start_mark) from None


def parse_yaml(text: str, source: str) -> Any:
    """The YAML document in `text`, read within the limits, or ConfigError naming `source`."""
    try:
        loader = _BoundedLoader(text)  # the reader checks the characters here
        try:
            return loader.get_single_data()
        finally:
            loader.dispose()
    except _LimitError as exc:
        mark = exc.problem_mark
        line = f"line {mark.line + 1}" if mark else ""
        where = f"{exc.key}: " if exc.key and exc.key != "<top level>" else ""
        if not where:
            message = f"{line}: {exc.problem}"
        elif "line" in str(exc.problem):
            message = f"{where}{exc.problem}"
        else:
            message = f"{where}{exc.problem} ({line})"
        raise ConfigError([_one_line(f"{source}: {message}")]) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or (str(exc).splitlines() or ["?"])[0]
        raise ConfigError([_one_line(f"{source}: not valid YAML{where}: {problem}")]
                          ) from None
    except RecursionError:
        raise ConfigError([f"{source}: not valid YAML: nested too deeply to read (at most "
                           f"{MAX_DEPTH} levels)"]) from None


def validate_model(model: type[BaseModel], data: Mapping[str, Any], source: str
                   ) -> tuple[Any, list[str]]:
    """(the validated object, []) or (None, one line per problem naming file and key)."""
    problems = _input_problems(data, source)
    if problems:
        return None, problems
    try:
        return model.model_validate(data), []
    except ValidationError as exc:
        errors = exc.errors(include_url=False)
        lines = [_format_error(model, source, err) for err in errors[:MAX_PROBLEMS]]
        return None, bounded_problems(lines, source, exc.error_count())
    except (RecursionError, ValueError, OverflowError) as exc:
        return None, [_one_line(f"{source}: cannot be validated ({type(exc).__name__}: "
                                f"{_cut(str(exc), 80)})")]


def _input_problems(data: Any, source: str) -> list[str]:
    """Problems of plain data that the models must never see: nesting past MAX_DEPTH, a value
    that contains itself, more than MAX_VALUES values, integers past MAX_INT_DIGITS. Looks at
    no more than MAX_VALUES values."""
    problems: list[str] = []
    budget = [MAX_VALUES]
    ancestors: set[int] = set()

    def walk(value: Any, loc: tuple[Any, ...]) -> None:
        if problems and len(problems) >= 5:
            return
        budget[0] -= 1
        if budget[0] < 0:
            if budget[0] == -1:
                problems.append(_one_line(f"{source}: {_cut(_dotted(loc), 80)}: holds more "
                                          f"than {MAX_VALUES} values"))
            return
        if isinstance(value, int) and not isinstance(value, bool):
            if value.bit_length() > MAX_INT_DIGITS * 3.33:
                problems.append(_one_line(f"{source}: {_dotted(loc)}: {_shown(value)}; at most "
                                          f"{MAX_INT_DIGITS} digits are allowed"))
            return
        if isinstance(value, Mapping):
            items: Any = value.items()
        elif isinstance(value, list | tuple | set | frozenset):
            items = enumerate(value)
        else:
            return
        if len(loc) >= MAX_DEPTH:
            problems.append(_one_line(f"{source}: {_cut(_dotted(loc), 80)}: nested deeper "
                                      f"than {MAX_DEPTH} levels"))
            return
        if id(value) in ancestors:
            problems.append(_one_line(f"{source}: {_dotted(loc)}: contains itself"))
            return
        ancestors.add(id(value))
        try:
            for key, item in items:
                if budget[0] < 0 or len(problems) >= 5:
                    break
                if isinstance(value, Mapping):
                    walk(key, (*loc, "<key>"))
                walk(item, (*loc, key))
        finally:
            ancestors.discard(id(value))

    walk(data, ())
    return problems


def bounded_problems(lines: list[str], source: str, total: int | None = None) -> list[str]:
    """At most MAX_PROBLEMS single lines, then one saying how many more there are."""
    total = len(lines) if total is None else total
    out = [_one_line(line) for line in lines[:MAX_PROBLEMS]]
    if total > len(out):
        out.append(_one_line(f"{source}: ... and {total - len(out)} more problems"))
    return out


def _one_line(text: str, limit: int = MAX_LINE) -> str:
    """`text` as one printable line of at most `limit` characters: line breaks and other
    unprintable characters escaped, the end cut off ("...") past the limit."""
    if len(text) <= limit and text.isprintable():
        return text
    out: list[str] = []
    size = 0
    for ch in islice(text, limit):
        piece = ch if ch.isprintable() else ch.encode("unicode_escape").decode("ascii")
        out.append(piece)
        size += len(piece)
        if size > limit:
            break
    line = "".join(out)
    return line if size <= limit and len(text) <= limit else line[:limit - 3] + "..."


def _cut(text: str, limit: int) -> str:
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _shown(value: Any, limit: int = MAX_SHOWN, level: int = 2) -> str:
    """A short description of a bad value, costing the same whatever its size: the repr of a
    small value, the start of a long string or list, or its type and size. Never calls repr
    on a collection or on an object of an unknown type."""
    if value is None or isinstance(value, bool | float | date):
        return _cut(repr(value), limit)
    if isinstance(value, int):
        if value.bit_length() > MAX_INT_DIGITS * 3.33:
            digits = (len(str(abs(value))) if value.bit_length() < 10_000
                      else f"about {int(value.bit_length() * math.log10(2)) + 1}")
            return f"an integer of {digits} digits"
        return _cut(repr(value), limit)
    if isinstance(value, str | bytes):
        return _cut(repr(value[:limit]), limit)
    if isinstance(value, Mapping | list | tuple | set | frozenset):
        n = len(value)
        if level <= 0 or n == 0 or (n > 4 and level < 2):
            brackets = {dict: "{}", list: "[]", tuple: "()"}.get(type(value), "<>")
            return (brackets if n == 0 else
                    f"{brackets[0]}...{n} item{'s' if n != 1 else ''}...{brackets[1]}")
        if isinstance(value, Mapping):
            pieces = [f"{_shown(k, 20, level - 1)}: {_shown(v, 30, level - 1)}"
                      for k, v in islice(value.items(), 4)]
            opening, closing = "{", "}"
        else:
            pieces = [_shown(v, 30, level - 1) for v in islice(value, 4)]
            opening, closing = ("(", ")") if isinstance(value, tuple) else ("[", "]")
        if n > 4:
            return _cut(f"a {type(value).__name__} of {n} items: {opening}"
                        + ", ".join(pieces) + ", ...", limit)
        return _cut(opening + ", ".join(pieces) + closing, limit)
    return f"<{type(value).__name__}>"


def _part(part: Any) -> str:
    if isinstance(part, str):
        return _cut(part, 40)
    return _shown(part, 40, level=0)


def _dotted(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int) and not isinstance(part, bool):
            out += f"[{_shown(part, 40)}]"
        else:
            out += ("." if out else "") + _part(part)
    return out or "<top level>"


def _model_at(root: type[BaseModel], loc: tuple[Any, ...]) -> type[BaseModel] | None:
    """The pydantic model that holds the last key of `loc` (for listing allowed keys)."""
    model: Any = root
    for part in loc[:-1]:
        if isinstance(part, int) or not hasattr(model, "model_fields"):
            continue
        field = model.model_fields.get(part) if isinstance(part, str) else None
        if field is None:
            continue  # a key of a mapping (servos.L1_swing): the model stays
        model = _inner_model(field.annotation)
        if model is None:
            return None
    return model if hasattr(model, "model_fields") else None


def _inner_model(annotation: Any) -> Any:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in getattr(annotation, "__args__", ()) or ():
        found = _inner_model(arg)
        if found is not None:
            return found
    return None


def _format_error(root: type[BaseModel], source: str, err: Mapping[str, Any]) -> str:
    loc = tuple(err.get("loc", ()))
    key = _dotted(loc)
    kind = err.get("type", "")
    value = err.get("input")
    if kind == "extra_forbidden":
        model = _model_at(root, loc)
        allowed = ", ".join(model.model_fields) if model else "see `hexgait config`"
        return _one_line(f"{source}: {key}: unknown key; allowed keys here: {allowed}")
    if kind == "missing":
        return _one_line(f"{source}: {key}: required key is missing")
    message = _cut(str(err.get("msg", "invalid value")), 160)
    return _one_line(f"{source}: {key}: {message} (got {_shown(value)})")


#: The environment variable that caps hexgait's batch-physics threads.
THREADS_ENV = "HEXGAIT_THREADS"
MAX_THREADS = 1024


def thread_limit() -> int | None:
    """The process's cap on batch-physics threads (HEXGAIT_THREADS), or None: no cap.
    ConfigError (one line naming the variable, its value and what is allowed) otherwise."""
    raw = os.environ.get(THREADS_ENV, "").strip()
    if not raw:
        return None
    if not raw.isdigit() or not 1 <= int(raw) <= MAX_THREADS:
        raise ConfigError([f"{THREADS_ENV}={_cut(raw, 40)!r}: expected an integer 1..{MAX_THREADS}"
                           " (or unset: every core)"])
    return int(raw)
