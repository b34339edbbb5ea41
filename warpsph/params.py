"""Typed, validated configuration fields.

Every configuration dataclass declares its fields with :func:`param`, which
records the unit, the allowed range or choices and a one-line description.
:func:`from_dict` maps a TOML table onto the dataclass one to one: unknown keys,
wrong types and out-of-range values raise :class:`ConfigError` naming the field
(its dotted path in the scene file), the value and what is allowed.
:func:`to_toml` writes a dataclass back as commented TOML.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from dataclasses import MISSING, field


class ConfigError(ValueError):
    """A scene or configuration value is invalid; the message names the field."""


def param(default=MISSING, *, unit: str = "", doc: str = "", gt=None, ge=None, lt=None,
          le=None, choices=None, length=None, default_factory=MISSING):
    """A dataclass field with validation metadata.

    ``gt``/``ge``/``lt``/``le`` bound numbers (and every entry of a number list),
    ``choices`` restricts strings, ``length`` fixes a list's length (an int or a
    tuple of allowed lengths).
    """
    meta = dict(unit=unit, doc=doc, gt=gt, ge=ge, lt=lt, le=le, choices=choices, length=length)
    if default_factory is not MISSING:
        return field(default_factory=default_factory, metadata=meta)
    return field(default=default, metadata=meta)


def _range_text(meta) -> str:
    parts = []
    if meta.get("gt") is not None:
        parts.append(f"> {meta['gt']}")
    if meta.get("ge") is not None:
        parts.append(f">= {meta['ge']}")
    if meta.get("lt") is not None:
        parts.append(f"< {meta['lt']}")
    if meta.get("le") is not None:
        parts.append(f"<= {meta['le']}")
    return " and ".join(parts)


def _fail(path, value, allowed, meta=None):
    unit = f" [{meta['unit']}]" if meta and meta.get("unit") else ""
    raise ConfigError(f"{path} = {value!r}{unit}: {allowed}")


def check_number(path: str, value, meta: dict):
    """Check a number against the bounds in ``meta``; raise ConfigError if outside."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _fail(path, value, "must be a number", meta)
    try:
        finite = math.isfinite(value)
    except OverflowError:
        finite = False
    if not finite:
        _fail(path, value, "must be finite (and fit a float)", meta)
    ok = True
    if meta.get("gt") is not None and not value > meta["gt"]:
        ok = False
    if meta.get("ge") is not None and not value >= meta["ge"]:
        ok = False
    if meta.get("lt") is not None and not value < meta["lt"]:
        ok = False
    if meta.get("le") is not None and not value <= meta["le"]:
        ok = False
    if not ok:
        _fail(path, value, f"must be {_range_text(meta)}", meta)


def _convert(path: str, tp, value, meta: dict):
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return _convert(path, inner[0], value, meta)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            _fail(path, value, f"must be a table ({tp.__name__})")
        return from_dict(tp, value, path)
    if origin is list:
        if not isinstance(value, (list, tuple)):
            _fail(path, value, "must be a list", meta)
        n = meta.get("length")
        if n is not None:
            allowed = (n,) if isinstance(n, int) else tuple(n)
            if len(value) not in allowed:
                _fail(path, value, f"must have {' or '.join(map(str, allowed))} entries", meta)
        (item,) = args
        return [_convert(f"{path}[{i}]", item, v, meta) for i, v in enumerate(value)]
    if tp is bool:
        if not isinstance(value, bool):
            _fail(path, value, "must be true or false", meta)
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            _fail(path, value, "must be an integer", meta)
        check_number(path, value, meta)
        return value
    if tp is float:
        check_number(path, value, meta)
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            _fail(path, value, "must be a string", meta)
        choices = meta.get("choices")
        if choices is not None and value not in choices:
            _fail(path, value, f"must be one of {', '.join(map(repr, choices))}", meta)
        return value
    raise TypeError(f"{path}: unsupported field type {tp}")


def from_dict(cls, data: dict, path: str):
    """Build dataclass ``cls`` from a dict, validating every field.

    Raises ConfigError for unknown keys, missing required keys, wrong types and
    out-of-range values; the message starts with the dotted ``path`` of the field.
    """
    if not isinstance(data, dict):
        _fail(path, data, f"must be a table ({cls.__name__})")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"{path or 'scene file'}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(fields)}")
    kwargs = {}
    for name, f in fields.items():
        sub = f"{path}.{name}" if path else name
        if name in data:
            kwargs[name] = _convert(sub, hints[name], data[name], dict(f.metadata))
        elif f.default is MISSING and f.default_factory is MISSING:
            raise ConfigError(f"{sub}: required key is missing")
    obj = cls(**kwargs)
    check = getattr(obj, "validate", None)
    if check is not None:
        check(path)
    return obj


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        r = repr(v)
        return r if ("e" in r or "." in r or "inf" in r or "nan" in r) else r + ".0"
    if isinstance(v, str):
        out = []
        for ch in v:
            if ch == "\\" or ch == '"':
                out.append("\\" + ch)
            elif ord(ch) < 0x20 or ord(ch) == 0x7F:
                out.append(f"\\u{ord(ch):04x}")
            else:
                out.append(ch)
        return '"' + "".join(out) + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} as TOML")


def _comment(f) -> str:
    meta = f.metadata
    bits = []
    if meta.get("doc"):
        bits.append(meta["doc"])
    if meta.get("unit"):
        bits.append(f"[{meta['unit']}]")
    rng = _range_text(meta)
    if rng:
        bits.append(f"({rng})")
    if meta.get("choices"):
        bits.append("(" + " | ".join(meta["choices"]) + ")")
    return "  # " + " ".join(bits) if bits else ""


def to_toml(obj, table: str = "", array: bool = False) -> str:
    """Write a dataclass as commented TOML; nested dataclasses become tables.

    Fields of list-of-dataclass type become arrays of tables (``[[name]]``);
    ``None`` values are left out.
    """
    lines, subs = [], []
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if v is None:
            continue
        name = f"{table}.{f.name}" if table else f.name
        if dataclasses.is_dataclass(v):
            subs.append(to_toml(v, name))
        elif isinstance(v, list) and v and dataclasses.is_dataclass(v[0]):
            subs.extend(to_toml(item, name, array=True) for item in v)
        else:
            lines.append(f"{f.name} = {_toml_value(v)}{_comment(f)}")
    head = []
    if table:
        head = [f"[[{table}]]" if array else f"[{table}]"]
    body = "\n".join(head + lines)
    return "\n\n".join([s for s in [body] + subs if s.strip()]) + "\n"
