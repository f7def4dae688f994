"""Typed config loading: YAML nodes → frozen dataclasses, with file, line and key in every error.

Each config section is a frozen dataclass. A field's ``metadata`` may carry ``ge``/``le``/``gt``
bounds, ``choices`` (a registry of names), ``min_items``, a ``check`` function and ``doc`` (used by
docs/configuration.md). Loading walks the YAML node tree (composed within the bounds of
:mod:`runtime.yaml_bounds`, with the safe loader's tags only), so every value keeps its line, and
builds the dataclasses from their type hints: an unknown key, a wrong type, a number that is not
finite, a value out of range or a name outside its registry is a :class:`ConfigError` naming
``file:line``, the key path and the allowed values.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from dataclasses import MISSING, fields
from typing import Any, Literal, TypeVar, Union, get_args, get_origin, get_type_hints

import yaml
from yaml.constructor import SafeConstructor

from runtime.yaml_bounds import YamlBoundsError, compose_bounded

T = TypeVar("T")

_STANDARD_TAGS = {"tag:yaml.org,2002:" + t for t in ("map", "seq", "str", "int", "float", "bool", "null")}


class ConfigError(ValueError):
    """A config that cannot be used; the message is one line: ``file:line: key: problem``."""

    def __init__(self, source: str, line: int | None, path: str, problem: str):
        where = f"{source}:{line}" if line is not None else source
        path, problem = _one_line(path, 200), _one_line(problem, 600)
        super().__init__(f"{where}: {path or '<top>'}: {problem}")
        self.source, self.line, self.path, self.problem = source, line, path, problem


def _one_line(text: str, limit: int) -> str:
    """``text`` without line breaks and at most ``limit`` characters (keys come from the file too)."""
    text = text.replace("\r", "\\r").replace("\n", "\\n")
    return text if len(text) <= limit else text[: limit - 1] + "…"


#: Integers a config may hold (what every consumer, numpy and the message schema included, can take).
INT_RANGE = (-(2**63), 2**63 - 1)


@dataclasses.dataclass
class Located:
    """A plain value from YAML with the line it came from (1-based; None for defaults)."""

    value: Any
    line: int | None
    origin: str | None = None  # where the value came from when not the file (a --set flag)


_BOOL_TAG = "tag:yaml.org,2002:bool"


def nodes_to_located(
    node: yaml.Node, source: str, path: str = "", constructor: SafeConstructor | None = None
) -> Located:
    """Turn a composed YAML node into nested dicts/lists of :class:`Located` leaves."""
    constructor = constructor if constructor is not None else SafeConstructor()
    line = node.start_mark.line + 1
    if node.tag not in _STANDARD_TAGS:
        raise ConfigError(source, line, path, f"YAML tag {_show(node.tag)} is not allowed (plain YAML only)")
    if isinstance(node, yaml.MappingNode):
        out: dict[str, Located] = {}
        for k, v in node.value:
            key = k.value if isinstance(k, yaml.ScalarNode) else None
            if not isinstance(key, str):
                raise ConfigError(source, k.start_mark.line + 1, path, "keys must be plain strings")
            sub = f"{path}.{key}" if path else key
            if key in out:
                raise ConfigError(source, k.start_mark.line + 1, sub, "key given twice")
            out[key] = nodes_to_located(v, source, sub, constructor)
        return Located(out, line)
    if isinstance(node, yaml.SequenceNode):
        items = [nodes_to_located(v, source, f"{path}[{i}]", constructor) for i, v in enumerate(node.value)]
        return Located(items, line)
    if (
        isinstance(node, yaml.ScalarNode)
        and node.tag == _BOOL_TAG
        and not node.style
        and node.value.lower() not in ("true", "false")
    ):
        # YAML 1.2: only true and false are booleans; ``off``, ``no``, ``on``, ``yes`` are words
        # (``policy: off`` means the policy named off, not false).
        return Located(node.value, line)
    try:
        return Located(constructor.construct_object(node, deep=True), line)
    except (yaml.YAMLError, ValueError, KeyError) as err:  # ``!!int x``, ``!!map 1``, 5,000 digits
        kind = node.tag.rsplit(":", 1)[-1]
        reason = _one_line(str(getattr(err, "problem", None) or err), 80)
        raise ConfigError(
            source,
            line,
            path,
            f"got {_show(node.value)}: not a readable {kind} ({reason}); allowed: a YAML {kind}",
        ) from err


def parse_yaml(text: str, source: str) -> Located:
    """The one YAML document in ``text`` as located values, within :mod:`runtime.yaml_bounds`."""
    try:
        node = compose_bounded(text)
    except YamlBoundsError as err:
        line = err.problem_mark.line + 1 if err.problem_mark is not None else None
        allowed = f"; allowed: {err.allowed}" if err.allowed else ""
        raise ConfigError(source, line, "", f"{err.problem}{allowed}") from err
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        line = mark.line + 1 if mark is not None else None
        problem = _one_line(str(getattr(err, "problem", None) or err), 200)
        raise ConfigError(source, line, "", f"not valid YAML ({problem}); allowed: plain YAML") from err
    if node is None:
        return Located({}, 1)
    return nodes_to_located(node, source)


def _show(value: Any, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters: a message stays one short line whatever the file
    holds (and an integer of thousands of digits is not converted to text at all)."""
    if isinstance(value, int) and value.bit_length() > 4 * limit:
        return f"an integer of {value.bit_length()} bits"
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _describe(tp: Any) -> str:
    origin = get_origin(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(tp))
    if origin in (Union, types.UnionType):
        return " or ".join(_describe(a) for a in get_args(tp))
    if origin in (tuple,):
        args = get_args(tp)
        return f"a list of {len(args)} numbers" if args and args[-1] is not Ellipsis else "a list"
    if origin is list:
        return f"a list of {_describe(get_args(tp)[0])}"
    if origin is dict:
        return "a mapping"
    if dataclasses.is_dataclass(tp):
        return f"a mapping with keys {', '.join(f.name for f in fields(tp))}"
    if tp is type(None):
        return "null"
    return {int: "an integer", float: "a number", bool: "true or false", str: "a string"}.get(tp, str(tp))


def build(tp: Any, loc: Located, source: str, path: str, finite: bool = True) -> Any:
    """Convert a located YAML value to type ``tp``, or raise ConfigError.

    ``finite``: numbers must be finite (NaN and infinity are refused); a key's metadata
    ``nonfinite=True`` allows them.
    """
    value, line = loc.value, loc.line
    if loc.origin is not None:
        source = loc.origin

    def fail(problem: str) -> typing.NoReturn:
        raise ConfigError(source, line, path, problem)

    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        args = get_args(tp)
        if value is None and type(None) in args:
            return None
        errors = []
        for a in args:
            if a is type(None):
                continue
            try:
                return build(a, loc, source, path, finite)
            except ConfigError as err:
                errors.append(err)
        if len(errors) == 1:
            raise errors[0]
        fail(f"got {_show(value)}; expected {_describe(tp)}")
    if origin is Literal:
        if value not in get_args(tp):
            fail(f"got {_show(value)}; allowed: {', '.join(repr(a) for a in get_args(tp))}")
        return value
    if dataclasses.is_dataclass(tp):
        if value is None:
            value = {}
        if not isinstance(value, dict):
            fail(f"got {_show(value)}; expected {_describe(tp)}")
        return build_dataclass(tp, value, source, path, line)  # type: ignore[arg-type]
    if origin is list:
        if not isinstance(value, list):
            fail(f"got {_show(value)}; expected {_describe(tp)}")
        (item,) = get_args(tp)
        return [build(item, v, source, f"{path}[{i}]", finite) for i, v in enumerate(value)]
    if origin is tuple:
        args = get_args(tp)
        if not isinstance(value, list):
            fail(f"got {_show(value)}; expected {_describe(tp)}")
        if args and args[-1] is Ellipsis:
            return tuple(build(args[0], v, source, f"{path}[{i}]", finite) for i, v in enumerate(value))
        if len(value) != len(args):
            fail(f"got {len(value)} values; expected {_describe(tp)}")
        return tuple(
            build(a, v, source, f"{path}[{i}]", finite)
            for i, (a, v) in enumerate(zip(args, value, strict=False))
        )
    if origin is dict:
        if not isinstance(value, dict):
            fail(f"got {_show(value)}; expected a mapping")
        _, vt = get_args(tp)
        return {k: build(vt, v, source, f"{path}.{k}", finite) for k, v in value.items()}
    if tp is bool:
        if not isinstance(value, bool):
            fail(f"got {_show(value)}; expected true or false")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            fail(f"got {_show(value)}; expected an integer")
        if not INT_RANGE[0] <= value <= INT_RANGE[1]:
            fail(f"got {_show(value)}; allowed: an integer from -2**63 to 2**63 - 1")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            fail(f"got {_show(value)}; expected a number")
        try:
            number = float(value)
        except OverflowError:  # an integer literal of more than 308 digits
            number = math.copysign(math.inf, value)
        if finite and not math.isfinite(number):
            fail(f"got {_show(value)}; allowed: a finite number")
        return number
    if tp is str:
        if not isinstance(value, str):
            fail(f"got {_show(value)}; expected a string")
        return value
    if tp is Any:
        return located_to_plain(loc)
    fail(f"unsupported type {tp}")


def located_to_plain(loc: Located) -> Any:
    """The plain values of a located tree (lines dropped)."""
    if isinstance(loc.value, dict):
        return {k: located_to_plain(v) for k, v in loc.value.items()}
    if isinstance(loc.value, list):
        return [located_to_plain(v) for v in loc.value]
    return loc.value


def _check_bounds(f: dataclasses.Field[Any], value: Any, source: str, line: int | None, path: str) -> None:
    """The key's metadata bounds: ``choices``, ``ge``/``gt``/``le``, ``min_items`` (lists) and
    ``check`` (a function of the value returning a problem ``"...; allowed: ..."`` or ``None``)."""
    meta = f.metadata
    if value is None or isinstance(value, bool):
        return
    if isinstance(value, list) and len(value) < meta.get("min_items", 0):
        raise ConfigError(
            source, line, path, f"got {len(value)} items; allowed: at least {meta['min_items']}"
        )
    problem = meta["check"](value) if "check" in meta else None
    if problem is not None:
        raise ConfigError(source, line, path, problem)
    if "choices" in meta and value not in meta["choices"]:
        allowed = ", ".join(repr(c) for c in meta["choices"])
        raise ConfigError(source, line, path, f"got {_show(value)}; allowed: {allowed}")
    if not isinstance(value, int | float):
        return
    lo_ge, lo_gt, hi_le = meta.get("ge"), meta.get("gt"), meta.get("le")
    rng = []
    if lo_ge is not None:
        rng.append(f">= {lo_ge}")
    if lo_gt is not None:
        rng.append(f"> {lo_gt}")
    if hi_le is not None:
        rng.append(f"<= {hi_le}")
    bad = (
        (lo_ge is not None and value < lo_ge)
        or (lo_gt is not None and value <= lo_gt)
        or (hi_le is not None and value > hi_le)
    )
    if bad:
        raise ConfigError(source, line, path, f"got {_show(value)}; allowed: {' and '.join(rng)}")


def build_dataclass(cls: type[T], mapping: dict[str, Located], source: str, path: str, line: int | None) -> T:
    hints = get_type_hints(cls)
    known = {f.name: f for f in fields(cls)}  # type: ignore[arg-type]
    for key, loc in mapping.items():
        if key not in known:
            sub = f"{path}.{key}" if path else key
            raise ConfigError(
                loc.origin or source, loc.line, sub, f"unknown key; allowed: {', '.join(known)}"
            )
    kwargs: dict[str, Any] = {}
    for name, f in known.items():
        sub = f"{path}.{name}" if path else name
        if name in mapping:
            loc = mapping[name]
            value = build(hints[name], loc, source, sub, not f.metadata.get("nonfinite", False))
            _check_bounds(f, value, loc.origin or source, loc.line, sub)
            kwargs[name] = value
        elif f.default is MISSING and f.default_factory is MISSING:
            raise ConfigError(source, line, sub, f"missing; expected {_describe(hints[name])}")
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as err:
        raise ConfigError(source, line, path, str(err)) from err


def located_from_plain(value: Any, line: int | None = None, origin: str | None = None) -> Located:
    if isinstance(value, dict):
        return Located({k: located_from_plain(v, line, origin) for k, v in value.items()}, line, origin)
    if isinstance(value, list):
        return Located([located_from_plain(v, line, origin) for v in value], line, origin)
    return Located(value, line, origin)


def to_plain(obj: Any) -> Any:
    """A dataclass tree as plain JSON-able values."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_plain(getattr(obj, f.name)) for f in fields(obj)}
    if isinstance(obj, list | tuple):
        return [to_plain(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_plain(v) for k, v in obj.items()}
    return obj
