"""Reading and validating the YAML files a person edits (scenarios, sea states, training runs).

One way for every file of the project (pure core, no rclpy):

* ``read_yaml_file`` reads a file no larger than a stated limit (checked *before* parsing), with
  a safe loader that refuses a key given twice in one mapping;
* ``validate`` checks the parsed data against a pydantic model and turns the first problem into
  a ``ConfigError`` that names the file, the field (dotted, with ``[i]`` for list items) and the
  problem, quoting an offending value cut to ``QUOTE_LIMIT`` characters (a YAML file of nested
  aliases must not produce a message of megabytes).

The pydantic models themselves live beside the concept they describe (``kcs_guidance.paths``,
``training.config``); the phrases of the messages are chosen here, once.
"""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Dict, Optional, Sequence, Type, TypeVar, Union

import yaml

DEFAULT_MAX_BYTES = 1_000_000   #: largest YAML file read by default [bytes] (1 MB)
QUOTE_LIMIT = 80                #: longest quoted value in an error message [characters]
#: Deepest nesting of lists and mappings in a file a person edits (the project's need 4): the
#: YAML composer and pydantic recurse per level, and Python's stack ends near 1,000 levels.
MAX_NESTING = 100

PathLike = Union[str, os.PathLike]
M = TypeVar("M")


class ConfigError(ValueError):
    """A configuration file that cannot be used: the file, the field and the problem."""

    def __init__(self, source: str, field_name: str, problem: str) -> None:
        self.source = str(source)
        self.field = field_name
        self.problem = problem
        super().__init__(f"{self.source}: field '{field_name}': {problem}")


def quote(value: Any, limit: int = QUOTE_LIMIT) -> str:
    """``repr(value)`` cut to ``limit`` characters (with the full length named when cut).

    Containers are walked only as far as the limit needs, so a value with millions of shared
    references (YAML aliases) costs no more than a short one.
    """
    text = _bounded_repr(value, limit + 1, depth=0)
    if len(text) <= limit:
        return text
    return text[:limit] + f"... ({type(value).__name__}, cut)"


def _bounded_repr(value: Any, budget: int, depth: int) -> str:
    """repr of ``value`` that stops once ``budget`` characters are written."""
    if depth > 20:
        return "..."
    if isinstance(value, dict):
        parts, used = [], 2
        for k, v in value.items():
            part = f"{_bounded_repr(k, budget - used, depth + 1)}: " \
                   f"{_bounded_repr(v, budget - used, depth + 1)}"
            parts.append(part)
            used += len(part) + 2
            if used >= budget:
                break
        return "{" + ", ".join(parts) + "}"
    if isinstance(value, (list, tuple)):
        parts, used = [], 2
        for v in value:
            part = _bounded_repr(v, budget - used, depth + 1)
            parts.append(part)
            used += len(part) + 2
            if used >= budget:
                break
        return "[" + ", ".join(parts) + "]"
    return repr(value)[:budget]


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that refuses a key given twice in one mapping (a typical hand-editing slip)."""


def _construct_unique_mapping(loader: yaml.SafeLoader, node: yaml.MappingNode) -> dict:
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {quote(key)}", key_node.start_mark)
        seen.add(key)
    return loader.construct_mapping(node)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG,
                                 _construct_unique_mapping)


def _check_nesting(text: str, source: str, max_depth: int) -> None:
    """``ConfigError`` when lists and mappings nest deeper than ``max_depth`` in ``text``.

    Read from the parser's event stream, which keeps its own stack (no recursion), so that a
    file nested thousands of levels deep is refused before anything recurses over it.
    """
    depth = 0
    for event in yaml.parse(text, Loader=yaml.SafeLoader):
        if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            depth += 1
            if depth > max_depth:
                raise ConfigError(source, "<file>", f"lists and mappings nested more than "
                                  f"{max_depth} levels deep (line {event.start_mark.line + 1})")
        elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            depth -= 1


def parse_yaml(text: str, source: str, max_depth: int = MAX_NESTING) -> Any:
    """Parse YAML text with the safe, duplicate-refusing loader; ``ConfigError`` on bad YAML
    or on lists and mappings nested more than ``max_depth`` levels deep."""
    try:
        _check_nesting(text, source, max_depth)
        return yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise ConfigError(source, "<file>", f"not valid YAML: {str(exc)[:400]}") from None


def read_yaml_file(path: PathLike, max_bytes: int = DEFAULT_MAX_BYTES) -> Any:
    """Read and parse a YAML file of at most ``max_bytes`` bytes (checked before reading it)."""
    src = os.fspath(path)
    try:
        size = Path(src).stat().st_size
        if size > max_bytes:
            raise ConfigError(src, "<file>", f"file is {size} bytes, larger than the limit of "
                                             f"{max_bytes} bytes for this kind of file")
        text = Path(src).read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(src, "<file>", f"cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(src, "<file>", f"not UTF-8 text: {exc.reason}") from None
    return parse_yaml(text, src)


# --------------------------------------------------------------------------------------------
# pydantic errors in the project's words
# --------------------------------------------------------------------------------------------
def field_path(loc: Sequence[Union[str, int]], prefix: str = "") -> str:
    """Dotted field name of a pydantic error location: ``('path', 'waypoints_L', 1)`` ->
    ``path.waypoints_L[1]``. Union/function tags pydantic adds are skipped."""
    out = prefix
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif "[" in part or part.startswith("function-"):
            continue                     # a union member's or validator's tag, not a field
        else:
            out = f"{out}.{part}" if out else part
    return out or "<top level>"


def _problem(err: Dict[str, Any], allowed: Optional[Sequence[str]]) -> str:
    """The problem of one pydantic error in the project's phrases."""
    kind, value = err["type"], err.get("input")
    if kind == "missing":
        return "missing"
    if kind == "extra_forbidden":
        return "unknown key" + (f" (allowed: {', '.join(allowed)})" if allowed else "")
    if kind in ("float_type", "float_parsing", "int_type", "int_parsing", "bool_type"):
        if isinstance(value, float) and kind.startswith("int") and math.isfinite(value):
            return f"must be an integer, got {quote(value)}"
        what = "an integer" if kind.startswith("int") else "a number"
        return f"must be {what}, got {quote(value)}"
    if kind == "finite_number":
        return f"must be finite, got {quote(value)}"
    if kind in ("string_type", "string_too_short"):
        return f"must be a non-empty string, got {quote(value)}"
    if kind in ("dict_type", "model_type", "model_attributes_type"):
        return f"must be a mapping, got {type(value).__name__}"
    if kind in ("list_type", "tuple_type"):
        return f"must be a list, got {type(value).__name__}"
    if kind == "value_error":
        return str(err.get("ctx", {}).get("error", err["msg"]))
    return f"{err['msg']}, got {quote(value)}"


def validate(model: Type[M], data: Any, source: str, prefix: str = "") -> M:
    """``model.model_validate(data)``; the first problem raised as a ``ConfigError``.

    Strict models (``strict=True``) refuse a bool or text for a number; an integer passes for
    a float.

    ``prefix`` is put before every field name (a section inside a larger file).
    """
    from pydantic import ValidationError

    if not isinstance(data, dict):
        raise ConfigError(source, prefix or "<top level>",
                          f"must be a mapping, got {type(data).__name__}")
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        errors = exc.errors(include_url=False)
        # An unknown key first: it is usually a misspelt known one, which explains a "missing".
        err = min(errors, key=lambda e: e["type"] != "extra_forbidden")
        loc = err["loc"]
        allowed = _allowed_keys(model, loc[:-1]) if err["type"] == "extra_forbidden" else None
        raise ConfigError(source, field_path(loc, prefix), _problem(err, allowed)) from None


def _allowed_keys(model: Any, loc: Sequence[Union[str, int]]) -> Optional[Sequence[str]]:
    """Field names of the (sub-)model at ``loc``, for an 'unknown key' message."""
    for part in loc:
        if isinstance(part, int) or not hasattr(model, "model_fields"):
            return None
        fld = model.model_fields.get(part)
        if fld is None:
            return None
        model = fld.annotation
    fields = getattr(model, "model_fields", None)
    if not fields:
        return None
    return [f.alias or name for name, f in fields.items()]
