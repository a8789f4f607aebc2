"""Plain YAML data -> the schema's dataclasses, type by type, with errors that name the full key path."""

from __future__ import annotations

import dataclasses
import difflib
import re
import types
import typing
from typing import Any, Literal

from decentral.errors import UserError


def type_name(tp: Any) -> str:
    if tp is type(None):
        return "null"
    origin = typing.get_origin(tp)
    if origin is Literal:
        return " | ".join(repr(a) for a in typing.get_args(tp))
    if origin in (list, dict):
        return f"{origin.__name__}[{', '.join(type_name(a) for a in typing.get_args(tp))}]"
    if origin in (typing.Union, types.UnionType):
        return " | ".join(type_name(a) for a in typing.get_args(tp))
    if dataclasses.is_dataclass(tp):
        return "mapping"
    return getattr(tp, "__name__", str(tp))


QUOTE_MAX_CHARS = 200  # an error message quotes at most this much of a value (a huge list, a long string)


def quote(value: Any, limit: int = QUOTE_MAX_CHARS) -> str:
    """`repr(value)`, cut to about `limit` characters; bounded work even for a huge or deeply shared value."""
    import reprlib

    short = reprlib.Repr()
    short.maxlevel, short.maxstring, short.maxother, short.maxlong = 3, limit, limit, limit
    short.maxlist = short.maxdict = short.maxtuple = short.maxset = 20
    try:
        text = short.repr(value)
    except ValueError:  # an int too long for str() (sys.get_int_max_str_digits)
        text = f"an integer of {_digits(value)} digits" if isinstance(value, int) else type(value).__name__
    return text if len(text) <= limit else text[: limit - 3] + "..."


MAX_INT = 2**63 - 1
"""An integer key takes at most int64's magnitude (what numpy and torch take); a float key at most a float's
(1.8e308). Checked while converting: a 400-digit integer would otherwise raise OverflowError in `float()` or
deep inside numpy."""


def _too_large(value: int, key: str, what: str) -> "_ConfigValueError":
    return _ConfigValueError(key, f"`{key}` expects {what}, got an integer of {_digits(value)} digits")


def _digits(value: int) -> str:
    if value.bit_length() < 14_000:  # str() of a longer int is itself refused (sys.get_int_max_str_digits)
        return f"{len(str(abs(value))):,}"
    return f"about {int(value.bit_length() * 0.30103) + 1:,}"


_FLOAT_RE = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")


class _ConfigValueError(Exception):
    def __init__(self, key: str, message: str):
        super().__init__(message)
        self.key = key


def _convert(value: Any, tp: Any, key: str, source: str) -> Any:
    """Convert `value` to type `tp`, raising `_ConfigValueError` naming `key` on mismatch."""
    origin = typing.get_origin(tp)

    def fail() -> typing.NoReturn:
        raise _ConfigValueError(key, f"`{key}` expects {type_name(tp)}, got {quote(value)}")

    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            fail()
        return build_dataclass(tp, value, key, source)
    if origin is Literal:
        if value not in typing.get_args(tp):
            fail()
        return value
    if origin in (typing.Union, types.UnionType):  # `int | None`: null, or the first member that takes the value
        members = typing.get_args(tp)
        if value is None and type(None) in members:
            return None
        for member in members:
            if member is not type(None):
                try:
                    return _convert(value, member, key, source)
                except _ConfigValueError:
                    pass
        fail()
    if origin is list:
        if not isinstance(value, list):
            fail()
        (item_tp,) = typing.get_args(tp)
        return [_convert(v, item_tp, f"{key}[{i}]", source) for i, v in enumerate(value)]
    if origin is dict:
        if not isinstance(value, dict):
            fail()
        key_tp, val_tp = typing.get_args(tp)
        return {
            _convert(k, key_tp, f"{key}.{k}", source): _convert(v, val_tp, f"{key}.{k}", source)
            for k, v in value.items()
        }
    if tp is bool:
        if not isinstance(value, bool):
            fail()
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            fail()
        if abs(value) > MAX_INT:
            raise _too_large(value, key, "an integer of magnitude at most 2**63 - 1")
        return value
    if tp is float:
        # PyYAML reads `1e-3` (no dot) as a string; accept what Python reads as a number.
        if isinstance(value, str) and _FLOAT_RE.fullmatch(value.strip()):
            return float(value)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            fail()
        try:
            return float(value)
        except OverflowError:  # an integer beyond a float's range (about 1.8e308)
            raise _too_large(value, key, "a number of magnitude at most 1.8e308") from None
    if tp is str:
        if not isinstance(value, str):
            fail()
        return value
    raise TypeError(f"unsupported config field type {tp!r} at {key}")


def build_dataclass(cls: type, data: dict, prefix: str, source: str) -> Any:
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    kwargs = {}
    for name, value in data.items():
        key = f"{prefix}.{name}" if prefix else str(name)
        if name not in hints:
            close = difflib.get_close_matches(str(name), names, n=1, cutoff=0.5)
            hint = f"; did you mean `{prefix + '.' if prefix else ''}{close[0]}`?" if close else (
                f"; valid keys: {', '.join(names)}"
            )
            raise UserError(f"unknown key `{key}` in {source}{hint}")
        try:
            kwargs[name] = _convert(value, hints[name], key, source)
        except _ConfigValueError as error:
            raise UserError(f"{error} in {source}") from None
    return cls(**kwargs)


def merge_mappings(base: dict, update: dict) -> dict:
    """Recursively merge mapping `update` into a copy of `base` (lists and scalars are replaced)."""
    out = dict(base)
    for key, value in update.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict) and key != "weights":
            out[key] = merge_mappings(out[key], value)
        else:
            out[key] = value
    return out
