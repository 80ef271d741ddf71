"""Strict parsing of user documents (JSON, YAML): unknown keys and wrong types are one-line errors.

YAML is always read with ``yaml.safe_load``, so a config file can never execute code.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml

E = TypeVar("E", bound=ValueError)


def load_document(text: str, fmt: str, error: type[E]) -> Any:
    """Parse ``text`` as ``"json"`` or ``"yaml"``; syntax errors become ``error`` with one line."""
    try:
        if fmt == "json":
            return json.loads(text)
        if fmt == "yaml":
            return yaml.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise error(f"malformed {fmt.upper()}: {first}") from None
    raise error(f"unknown document format {fmt!r}; expected 'json' or 'yaml'")


def read_text(path: str | Path, error: type[E]) -> str:
    """Read a file, turning OS errors into ``error``."""
    try:
        return Path(path).read_text()
    except OSError as exc:
        raise error(f"cannot read {path}: {exc.strerror}") from None


def load_file(path: str | Path, error: type[E], fmt: str | None = None) -> Any:
    """Read and parse a document file (``fmt``: ``"json"`` or ``"yaml"``, by default from its suffix); an
    unreadable or malformed file is ``error`` naming it (``"a.json: malformed JSON: …"``)."""
    text = read_text(path, error)
    try:
        return load_document(text, fmt_of(path) if fmt is None else fmt, error)
    except error as exc:
        raise error(f"{path}: {exc}") from None


def fmt_of(path: str | Path) -> str:
    """Document format from a file suffix (``.json`` or ``.yaml``/``.yml``)."""
    return "json" if str(path).lower().endswith(".json") else "yaml"


def check_keys(doc: Any, required: set[str], optional: set[str], where: str, error: type[E]) -> Mapping[str, Any]:
    """Check that ``doc`` is a mapping with exactly the allowed keys."""
    if not isinstance(doc, Mapping):
        raise error(f"{where}: expected a mapping, got {type(doc).__name__}")
    unknown = sorted(set(map(str, doc)) - required - optional)
    if unknown:
        raise error(f"{where}: unknown key {unknown[0]!r} (allowed: {', '.join(sorted(required | optional))})")
    missing = sorted(required - set(doc))
    if missing:
        raise error(f"{where}: missing required key {missing[0]!r}")
    return doc


def as_int(value: Any, field: str, error: type[E]) -> int:
    """An integer (bools are rejected: ``true`` is not a module index)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise error(f"{field}: expected an integer, got {type(value).__name__} {value!r}")
    return value


def as_float(value: Any, field: str, error: type[E]) -> float:
    """A finite real number."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise error(f"{field}: expected a number, got {type(value).__name__} {value!r}")
    if value != value or value in (float("inf"), float("-inf")):
        raise error(f"{field}: expected a finite number, got {value!r}")
    return float(value)


def as_list(value: Any, field: str, error: type[E], item: Callable[[Any, str], Any]) -> list:
    """A list whose items are each checked by ``item(value, field_name)``."""
    if not isinstance(value, (list, tuple)):
        raise error(f"{field}: expected a list, got {type(value).__name__} {value!r}")
    return [item(v, f"{field}[{i}]") for i, v in enumerate(value)]


def as_vector(value: Any, field: str, error: type[E], length: int) -> tuple[float, ...]:
    """A list of ``length`` finite numbers."""
    vec = as_list(value, field, error, lambda v, f: as_float(v, f, error))
    if len(vec) != length:
        raise error(f"{field}: expected {length} numbers, got {len(vec)}")
    return tuple(vec)


def flat_dataclass(cls: type, doc: Any, where: str, error: type[E]) -> Any:
    """Build a dataclass of numbers, booleans and strings from a mapping with its fields (those with a default
    may be left out) and no others."""
    fields = {f.name: f for f in dataclasses.fields(cls)}
    optional = {n for n, f in fields.items() if f.default is not dataclasses.MISSING}
    doc = check_keys({} if doc is None else doc, set(fields) - optional, optional, where, error)
    kwargs: dict[str, Any] = {}
    for name, value in doc.items():
        kind = fields[name].type
        field = f"{where}.{name}"
        if kind in (bool, "bool"):
            if not isinstance(value, bool):
                raise error(f"{field}: expected true or false, got {value!r}")
            kwargs[name] = value
        elif kind in (int, "int"):
            kwargs[name] = as_int(value, field, error)
        elif kind in (str, "str"):
            if not isinstance(value, str):
                raise error(f"{field}: expected a string, got {value!r}")
            kwargs[name] = value
        else:
            kwargs[name] = as_float(value, field, error)
    try:
        return cls(**kwargs)
    except ValueError as exc:
        raise error(f"{where}.{exc}") from None
