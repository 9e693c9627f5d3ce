"""Stage settings: frozen dataclasses parsed once from a config section (a plain mapping).

The dataclass fields are the single source of defaults; the config schema repeats them for users, and a test keeps
the two equal (tests/test_settings_schema.py).
"""

from __future__ import annotations

import dataclasses
import typing
from typing import Any, Mapping, TypeVar

from ringcap.errors import ConfigError

T = TypeVar("T")


def parse_settings(cls: type[T], values: Mapping[str, Any] | None, where: str) -> T:
    """Build ``cls`` from ``values``; nested dataclass fields take nested mappings; lists become tuples.

    Unknown keys raise :class:`ConfigError` naming ``where`` (the config section, e.g. ``"association"``).
    """
    values = dict(values or {})
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(values) - set(fields))
    if unknown:
        raise ConfigError(f"config section {where!r}: unknown key(s) {', '.join(unknown)}; "
                          f"known: {', '.join(fields)}")
    hints = typing.get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    for name, value in values.items():
        hint = hints[name]
        if isinstance(hint, type) and dataclasses.is_dataclass(hint) and isinstance(value, Mapping):
            value = parse_settings(hint, value, f"{where}.{name}")
        elif isinstance(value, list):
            value = tuple(value)
        kwargs[name] = value
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise ConfigError(f"config section {where!r}: {exc}") from exc


def settings_defaults(cls: type) -> dict[str, Any]:
    """The defaults of a settings dataclass as plain data (nested dataclasses as dicts, tuples as lists)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if f.default is not dataclasses.MISSING:
            value = f.default
        elif f.default_factory is not dataclasses.MISSING:
            value = f.default_factory()
        else:
            continue
        out[f.name] = settings_defaults(type(value)) if dataclasses.is_dataclass(value) else _plain(value)
    return out


def _plain(value: Any) -> Any:
    """A default value as config data: dataclass instances as dicts, tuples as lists (recursively)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    return value
