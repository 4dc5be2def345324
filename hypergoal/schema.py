"""Typed file schemas: frozen dataclasses whose fields carry their own limits, one parser, one JSON Schema writer.

Every file format hypergoal reads (the bundle manifest, goal.json, the config files) is a tree of dataclasses::

    @dataclass(frozen=True)
    class Control:
        rate_hz: float = spec("control rate [Hz]", gt=0, le=1000)

:func:`parse` turns a mapping read from YAML or JSON into that tree or raises one sentence naming the key, what it
must be and what was given; :func:`json_schema` writes the same tree as JSON Schema (draft 2020-12) for clients in
other languages (``python docs/schemas/make_schemas.py`` writes them all). Field types understood: ``bool``,
``int``, ``float`` (always finite; text that reads as a number is taken, as PyYAML reads ``1e-6`` as text),
``str``, ``Literal[...]``, unions (``X | None``), ``tuple[X, ...]``, ``dict[str, X]``, nested schema dataclasses
and ``Any`` (free JSON-like values, bounded in depth and size); ``tuple[tuple[str, X], ...]`` with ``pairs=True`` is
an ordered mapping in the file (``{joint_pos: 7, gripper: 1}``) and ordered ``(name, value)`` pairs in Python.
A class sets ``EXTRA_KEYS = True`` to keep keys it does not know (they are ignored, not refused), and may define
``check(self)`` for rules across fields, raising :class:`Invalid`.
Pure Python: the robot side imports it without pydantic.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import sys
import types
import typing
from typing import Any, Literal

from hypergoal.errors import HypergoalError

#: a free (``Any``) value may nest this deep and hold this many nodes; deeper or larger is refused, not recursed into
MAX_FREE_DEPTH = 32
MAX_FREE_NODES = 100_000
_MISSING = dataclasses.MISSING


class Invalid(Exception):
    """A value breaks its schema: ``path`` (``goal.epsilon``) and what it must be."""

    def __init__(self, path: str, message: str):
        super().__init__(f"{path} {message}" if path else message)
        self.path, self.message = path, message


def spec(doc: str = "", *, default: Any = _MISSING, default_factory: Any = _MISSING, gt: float | None = None,
         ge: float | None = None, lt: float | None = None, le: float | None = None, min_items: int | None = None,
         max_items: int | None = None, pattern: str | None = None, items_gt: float | None = None,
         items_ge: float | None = None, pairs: bool = False) -> Any:
    """A schema field: its description and limits (``gt``/``ge``/``lt``/``le`` on a number, ``items_gt``/``items_ge``
    on every number of a list or mapping, ``min_items``/``max_items`` on a list or mapping, ``pattern`` on a string or
    a mapping's keys; ``pairs`` reads a mapping into ordered pairs). A ``default`` (or a ``default_factory``, called
    for each instance and once for the JSON Schema) makes the field optional."""
    limits = {k: v for k, v in dict(gt=gt, ge=ge, lt=lt, le=le, min_items=min_items, max_items=max_items,
                                    pattern=pattern, items_gt=items_gt, items_ge=items_ge).items() if v is not None}
    if isinstance(default, (list, dict, set)):
        raise TypeError("schema defaults must be immutable (use a tuple or a default_factory)")
    return dataclasses.field(default=default, default_factory=default_factory,
                             metadata={"doc": doc, **limits, **({"pairs": True} if pairs else {})})


def _item_meta(meta: dict) -> dict:
    """The limits a list's or mapping's field sets on each of its numbers."""
    return {k: meta[f"items_{k}"] for k in ("gt", "ge") if f"items_{k}" in meta}


def _has_default(f: dataclasses.Field) -> bool:
    return f.default is not _MISSING or f.default_factory is not _MISSING


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _hints(cls: type) -> dict[str, Any]:
    module = sys.modules.get(cls.__module__)
    return typing.get_type_hints(cls, vars(module) if module else None)


_PLAIN_KEY = re.compile(r"[A-Za-z0-9_-]{1,64}")


def _join(path: str, key: Any) -> str:
    """``path.key``; a key that is not a plain name is quoted, so a file's own text never breaks the sentence."""
    if key == "":
        return path
    key = str(key) if isinstance(key, int) or _PLAIN_KEY.fullmatch(str(key)) else _short(key)
    return f"{path}.{key}" if path else key


def _check_free(value: Any, path: str, depth: int = 0, budget: list[int] | None = None) -> Any:
    budget = budget if budget is not None else [MAX_FREE_NODES]
    budget[0] -= 1
    if budget[0] < 0:
        raise Invalid(path, f"holds more than {MAX_FREE_NODES} values")
    if depth > MAX_FREE_DEPTH:
        raise Invalid(path, f"nests deeper than {MAX_FREE_DEPTH} levels")
    if value is None or isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise Invalid(path, f"must be a finite number, got {_short(value)}")
        return value
    if isinstance(value, (list, tuple)):
        return [_check_free(v, _join(path, i), depth + 1, budget) for i, v in enumerate(value)]
    if isinstance(value, dict):
        return {str(k): _check_free(v, _join(path, k), depth + 1, budget) for k, v in value.items()}
    raise Invalid(path, f"must be a plain value (number, text, list or mapping), got {type(value).__name__}")


def _number(value: Any, path: str, kind: type, meta: dict) -> int | float:
    if kind is float and isinstance(value, str):  # PyYAML reads 1e-6 (no dot) and nan as text
        try:
            value = float(value)
        except ValueError:
            raise Invalid(path, f"must be a number, got {_short(value)}") from None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise Invalid(path, f"must be {'a whole number' if kind is int else 'a number'}, got {_short(value)}")
    if kind is int and isinstance(value, float):
        if not (math.isfinite(value) and value.is_integer()):
            raise Invalid(path, f"must be a whole number, got {_short(value)}")
        value = int(value)
    if kind is float:
        value = float(value)
        if not math.isfinite(value):
            raise Invalid(path, f"must be a finite number, got {_short(value)}")
    for key, ok, words in (("gt", lambda a, b: a > b, "above"), ("ge", lambda a, b: a >= b, "at least"),
                           ("lt", lambda a, b: a < b, "below"), ("le", lambda a, b: a <= b, "at most")):
        if key in meta and not ok(value, meta[key]):
            bound = "positive" if (key, meta[key]) == ("gt", 0) else f"{words} {meta[key]}"
            raise Invalid(path, f"must be {bound}, got {_short(value)}")
    return value


def _value(tp: Any, value: Any, path: str, meta: dict) -> Any:
    """``value`` converted to the type ``tp`` (tuples for lists), or :class:`Invalid`."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is Any:
        return _check_free(value, path)
    if origin is Literal:
        if isinstance(value, bool) or value not in args:
            raise Invalid(path, f"must be one of {', '.join(map(repr, args))}, got {_short(value)}")
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for option in (a for a in args if a is not type(None)):
            try:
                return _value(option, value, path, meta)
            except Invalid as err:
                errors.append(err)
        raise errors[0] if len(errors) == 1 else Invalid(path, f"has the wrong kind of value {_short(value)}")
    if tp in (int, float):
        return _number(value, path, tp, meta)
    if tp is bool:
        if not isinstance(value, bool):
            raise Invalid(path, f"must be true or false, got {_short(value)}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise Invalid(path, f"must be text, got {_short(value)}")
        if "pattern" in meta and not re.fullmatch(meta["pattern"], value):
            raise Invalid(path, f"must match {meta['pattern']}, got {_short(value)}")
        return value
    if origin is tuple and meta.get("pairs"):
        return tuple(_value(dict[str, typing.get_args(args[0])[1]], value, path, meta).items())
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise Invalid(path, f"must be a list, got {_short(value)}")
        _count(value, path, meta)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_value(args[0], v, _join(path, i), _item_meta(meta)) for i, v in enumerate(value))
        if len(value) != len(args):
            raise Invalid(path, f"must hold {len(args)} values, got {len(value)}")
        return tuple(_value(a, v, _join(path, i), {}) for i, (a, v) in enumerate(zip(args, value)))
    if origin is dict:
        if not isinstance(value, dict):
            raise Invalid(path, f"must be a mapping, got {_short(value)}")
        _count(value, path, meta)
        out = {}
        for key, item in value.items():
            if not isinstance(key, str) or ("pattern" in meta and not re.fullmatch(meta["pattern"], key)):
                raise Invalid(_join(path, key), f"is not an allowed name (names match {meta.get('pattern', 'text')})")
            out[key] = _value(args[1], item, _join(path, key), _item_meta(meta))
        return out
    if dataclasses.is_dataclass(tp):
        return _parse(tp, value, path)
    raise TypeError(f"schema type {tp!r} at {path} is not supported")


def _count(value: Any, path: str, meta: dict) -> None:
    if "min_items" in meta and len(value) < meta["min_items"]:
        raise Invalid(path, f"must hold at least {meta['min_items']} values, got {len(value)}")
    if "max_items" in meta and len(value) > meta["max_items"]:
        raise Invalid(path, f"must hold at most {meta['max_items']} values, got {len(value)}")


def _parse(cls: type, raw: Any, path: str) -> Any:
    if not isinstance(raw, dict):
        raise Invalid(path, f"must be a mapping, got {_short(raw)}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(str(k) for k in raw if k not in fields)
    if unknown and not getattr(cls, "EXTRA_KEYS", False):
        raise Invalid(_join(path, unknown[0]), f"is not a known key (known: {', '.join(fields)})")
    hints, values = _hints(cls), {}
    for name, f in fields.items():
        if name not in raw:
            if not _has_default(f):
                raise Invalid(_join(path, name), "is missing")
            continue
        values[name] = _value(hints[name], raw[name], _join(path, name), dict(f.metadata))
    obj = cls(**values)
    if hasattr(obj, "check"):
        try:
            obj.check()
        except Invalid as err:
            raise Invalid(_join(path, err.path), err.message) from None
    return obj


def parse(cls: type, raw: Any, *, what: str, hint: str, error: type[HypergoalError] = HypergoalError) -> Any:
    """``raw`` (a mapping from YAML/JSON) as an instance of the schema dataclass ``cls``; anything else raises
    ``error``: "<what>: <key> must be ..., got ...; <hint>." """
    try:
        return _parse(cls, raw, "")
    except Invalid as err:
        raise error(f"{what}: {err}; {hint}.") from None
    except RecursionError:
        raise error(f"{what} nests too deeply to be read; {hint}.") from None


def to_plain(obj: Any) -> Any:
    """A schema instance as plain YAML/JSON values (tuples become lists), the inverse of :func:`parse`."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_plain(dict(value) if f.metadata.get("pairs") else value)
                for f in dataclasses.fields(obj) for value in [getattr(obj, f.name)]}
    if isinstance(obj, (list, tuple)):
        return [to_plain(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_plain(v) for k, v in obj.items()}
    return obj


# -- JSON Schema ---------------------------------------------------------------------------------------------------
def _type_schema(tp: Any, meta: dict, defs: dict) -> dict:
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is Any:
        return {}
    if origin is Literal:
        return {"enum": list(args)}
    if origin in (typing.Union, types.UnionType):
        return {"anyOf": [_type_schema(a, meta, defs) if a is not type(None) else {"type": "null"} for a in args]}
    if tp in (int, float):
        out: dict[str, Any] = {"type": "integer" if tp is int else "number"}
        for key, name in (("gt", "exclusiveMinimum"), ("ge", "minimum"), ("lt", "exclusiveMaximum"),
                          ("le", "maximum")):
            if key in meta:
                out[name] = meta[key]
        return out
    if tp is bool:
        return {"type": "boolean"}
    if tp is str:
        return {"type": "string", **({"pattern": f"^(?:{meta['pattern']})$"} if "pattern" in meta else {})}
    if origin is tuple and meta.get("pairs"):
        return _type_schema(dict[str, typing.get_args(args[0])[1]], meta, defs)
    if origin is tuple:
        out = {"type": "array"}
        if len(args) == 2 and args[1] is Ellipsis:
            out["items"] = _type_schema(args[0], _item_meta(meta), defs)
        else:
            out.update(prefixItems=[_type_schema(a, {}, defs) for a in args], items=False,
                       minItems=len(args), maxItems=len(args))
        out.update({name: meta[key] for key, name in (("min_items", "minItems"), ("max_items", "maxItems"))
                    if key in meta})
        return out
    if origin is dict:
        out = {"type": "object", "additionalProperties": _type_schema(args[1], _item_meta(meta), defs)}
        if "pattern" in meta:
            out["propertyNames"] = {"pattern": f"^(?:{meta['pattern']})$"}
        out.update({name: meta[key] for key, name in (("min_items", "minProperties"), ("max_items", "maxProperties"))
                    if key in meta})
        return out
    if dataclasses.is_dataclass(tp):
        if tp.__name__ not in defs:
            defs[tp.__name__] = {}  # placeholder against recursion
            defs[tp.__name__] = _object_schema(tp, defs)
        return {"$ref": f"#/$defs/{tp.__name__}"}
    raise TypeError(f"schema type {tp!r} is not supported")


def _object_schema(cls: type, defs: dict) -> dict:
    hints, props, required = _hints(cls), {}, []
    for f in dataclasses.fields(cls):
        prop = _type_schema(hints[f.name], dict(f.metadata), defs)
        if f.metadata.get("doc"):
            prop = {"description": f.metadata["doc"], **prop}
        if _has_default(f):
            default = f.default if f.default is not _MISSING else f.default_factory()
            prop["default"] = to_plain(dict(default) if f.metadata.get("pairs") else default)
        else:
            required.append(f.name)
        props[f.name] = prop
    doc = (cls.__doc__ or "").strip().split("\n\n")[0].replace("\n", " ")
    return {"type": "object", **({"description": doc} if doc else {}), "properties": props, "required": required,
            "additionalProperties": bool(getattr(cls, "EXTRA_KEYS", False))}


def json_schema(cls: type, *, title: str, schema_id: str) -> dict:
    """The JSON Schema (draft 2020-12) of the schema dataclass ``cls``."""
    defs: dict[str, Any] = {}
    top = _object_schema(cls, defs)
    defs.pop(cls.__name__, None)
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "$id": schema_id, "title": title, **top,
            **({"$defs": dict(sorted(defs.items()))} if defs else {})}


def render(document: dict) -> str:
    """The committed text of a JSON Schema file."""
    return json.dumps(document, indent=2, sort_keys=False) + "\n"
