"""Reading YAML/JSON input and checking fields, each rule in one place.

Every check raises `InputError(source, field, expected)`; callers pass the dotted
field path so the message names exactly what is wrong.
"""

from __future__ import annotations

import json
import math
from decimal import Decimal, InvalidOperation
from fractions import Fraction
from pathlib import Path
from typing import Any

import yaml

from certificates.errors import InputError

# Beyond this magnitude a number in a spec is almost surely a typo, and it breaks
# the conditioning of every proof downstream.
MAX_MAGNITUDE = 1e12
MAX_FILE_BYTES = 10_000_000


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that rejects duplicate keys (YAML silently keeps the last one)."""


def _construct_mapping(loader, node, deep=False):
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r}", key_node.start_mark)
        seen.add(key)
    return loader.construct_mapping(node, deep)


class SpecFloat(float):
    """A float read from a spec file that keeps the text it was written as.

    A spec's numbers are the decimals its author wrote: a claimed rate of
    1.0000000000001, or 1.00000000000000000001 (which no float distinguishes from
    1), is compared exactly, never through the nearest float (`exact_value`).
    """

    text: str

    def __new__(cls, value: float, text: str):
        obj = super().__new__(cls, value)
        obj.text = text
        return obj

    def __reduce__(self):  # pickles (process pools) as itself
        return (SpecFloat, (float(self), self.text))


def _construct_float(loader, node):
    value = yaml.constructor.SafeConstructor.construct_yaml_float(loader, node)
    return SpecFloat(value, str(node.value))


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
_StrictLoader.add_constructor("tag:yaml.org,2002:float", _construct_float)


def _json_float(text: str) -> SpecFloat:
    return SpecFloat(float(text), text)


def exact_value(value: int | float) -> Fraction:
    """The exact rational a spec number stands for: the decimal as written.

    A `SpecFloat` is read from its text (``0.1 -> 1/10``, ``1e-3 -> 1/1000``); a
    plain float (built in Python, not read from a file) is its shortest repr,
    the decimal Python prints for it. Infinite or NaN values raise ValueError.
    """
    if isinstance(value, bool):
        raise ValueError("a boolean is not a number")
    if isinstance(value, int):
        return Fraction(value)
    text = getattr(value, "text", None)
    if text is not None:
        try:
            d = Decimal(text.replace("_", "").strip())
        except InvalidOperation:
            d = None  # YAML 1.1 sexagesimal (1:30.5) and the like: the float is exact there
        if d is not None and d.is_finite():
            return Fraction(d)
    if not math.isfinite(value):
        raise ValueError(f"{value} is not a finite number")
    return Fraction(repr(float(value)))


def load_mapping(path: str | Path) -> dict:
    """Load a YAML (or JSON) file whose top level must be a mapping."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "", "file not found")
    if path.stat().st_size > MAX_FILE_BYTES:
        raise InputError(path, "", f"file larger than {MAX_FILE_BYTES} bytes")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(path, "", f"cannot read file ({err.__class__.__name__})") from None
    try:
        if path.suffix.lower() == ".json":
            data = json.loads(text, parse_float=_json_float)
        else:
            data = yaml.load(text, Loader=_StrictLoader)  # noqa: S506 (SafeLoader subclass)
    except (yaml.YAMLError, json.JSONDecodeError, RecursionError) as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(err, "problem", None) or str(err).splitlines()[0]
        raise InputError(path, "", f"malformed {_fmt(path)}{where}: {problem}") from None
    except (TypeError, ValueError, OverflowError) as err:
        # YAML constructors raise these: an unhashable key (? [a, b]), a 5000-digit
        # integer, a date like 2001-13-45
        msg = " ".join(str(err).split())[:120]
        raise InputError(path, "", f"malformed {_fmt(path)}: {msg}") from None
    if not isinstance(data, dict):
        raise InputError(path, "", f"expected a mapping at the top level, got {_kind(data)}")
    return data


def _fmt(path: Path) -> str:
    return "JSON" if path.suffix.lower() == ".json" else "YAML"


def _kind(value: Any) -> str:
    if value is None:
        return "nothing"
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string",
            list: "a list", dict: "a mapping"}.get(type(value), type(value).__name__)


def show(value: Any, width: int = 40) -> str:
    """A short, single-line rendering of any user value for an error message.

    Never the full repr of a container: YAML aliases can make a small file hold
    a structure whose repr is gigabytes long.
    """
    if isinstance(value, str):
        r = repr(value)  # escapes newlines and control characters
        return r if len(r) <= width else r[: width - 4] + "...'"
    if value is None or isinstance(value, bool | float):
        return repr(value)
    if isinstance(value, int):
        return repr(value) if abs(value) < 10**30 else "a huge integer"
    return {list: "a list", dict: "a mapping"}.get(type(value), type(value).__name__)


def key_text(key: Any) -> str:
    """A mapping key as it may appear in a dotted field path (one line, short)."""
    if isinstance(key, str) and key.isprintable() and 0 < len(key) <= 40:
        return key
    return show(key)


def check_keys(src, field: str, mapping: Any, allowed: set[str], required: set[str] = frozenset()):
    """`mapping` must be a dict with string keys from `allowed`, including all `required`."""
    if not isinstance(mapping, dict):
        raise InputError(src, field or "(top level)", f"expected a mapping, got {_kind(mapping)}")
    for key in mapping:
        if not isinstance(key, str) or key not in allowed:
            raise InputError(src, join(field, key_text(key)),
                             f"unknown key; expected one of {sorted(allowed)}")
    for key in sorted(required):
        if key not in mapping:
            raise InputError(src, join(field, key), "missing required key")
    return mapping


def join(field: str, key: str | int) -> str:
    if isinstance(key, int):
        return f"{field}[{key}]"
    return f"{field}.{key}" if field else key


def number(src, field: str, value: Any, *, lo: float | None = None, hi: float | None = None,
           lo_open: bool = False, integer: bool = False) -> float:
    """A finite real number (not a bool, not a string) within optional bounds."""
    if isinstance(value, str):
        try:
            float(value)
        except ValueError:
            pass
        else:
            raise InputError(src, field, f"expected a number, got the string {show(value)} "
                             "(YAML reads 1e5 as text: write 1.0e+5)")
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(src, field, f"expected a number, got {_kind(value)}")
    if isinstance(value, float) and not math.isfinite(value):
        raise InputError(src, field, f"expected a finite number, got {value}")
    if abs(value) > MAX_MAGNITUDE:
        raise InputError(src, field, f"expected |value| <= {MAX_MAGNITUDE:g}, got {value:g}")
    if integer and not (isinstance(value, int) or float(value).is_integer()):
        raise InputError(src, field, f"expected an integer, got {value}")
    if lo is not None and (value <= lo if lo_open else value < lo):
        raise InputError(src, field, f"expected a number {'>' if lo_open else '>='} {lo:g}, "
                         f"got {value}")
    if hi is not None and value > hi:
        raise InputError(src, field, f"expected a number <= {hi:g}, got {value}")
    return int(value) if integer else float(value)


def string(src, field: str, value: Any, choices: tuple[str, ...] | None = None) -> str:
    if not isinstance(value, str) or not value:
        raise InputError(src, field, f"expected a non-empty string, got {_kind(value)}")
    if choices is not None and value not in choices:
        raise InputError(src, field, f"expected one of {list(choices)}, got {value!r}")
    return value


def exact_number(src, field: str, value: Any, **bounds) -> Fraction:
    """`number`'s checks, then the exact decimal the file wrote (`exact_value`)."""
    number(src, field, value, **bounds)
    return exact_value(value)


def number_list(src, field: str, value: Any, length: int | None = None, **bounds) -> list[float]:
    if not isinstance(value, list):
        raise InputError(src, field, f"expected a list of numbers, got {_kind(value)}")
    if length is not None and len(value) != length:
        raise InputError(src, field, f"expected {length} numbers, got {len(value)}")
    return [number(src, join(field, i), v, **bounds) for i, v in enumerate(value)]


def matrix(src, field: str, value: Any, shape: tuple[int, int]) -> list[list[float]]:
    rows, cols = shape
    if not isinstance(value, list) or len(value) != rows:
        raise InputError(src, field, f"expected a {rows}x{cols} matrix (list of {rows} rows)")
    return [number_list(src, join(field, i), r, length=cols) for i, r in enumerate(value)]
