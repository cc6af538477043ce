"""Declarative checks of TOML-shaped data: a schema maps each section to its keys and each
key to a checker (a function returning an error message or None), optionally paired with
whether the key is required. Used by estimator configs (:mod:`evo.estimator.config`) and
search spaces (:mod:`evo.search.space`), so both name the file, section and key alike.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Mapping

from evo.errors import ConfigError

Checker = Callable[[Any], "str | None"]
KeySpec = "Checker | tuple[Checker, bool]"


def is_number(v: Any) -> bool:
    """A finite int or float (a bool is not a number here)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def number_in(lo: float, hi: float, lo_open: bool = False) -> Checker:
    """A checker for a number in [lo, hi] (or (lo, hi] with ``lo_open``)."""
    def check(v: Any) -> str | None:
        if not is_number(v):
            return f"must be a number, got {v!r}"
        if v < lo or (lo_open and v == lo) or v > hi:
            return f"must be in {'(' if lo_open else '['}{lo:g}, {hi:g}], got {v!r}"
        return None
    return check


def check_bool(v: Any) -> str | None:
    return None if isinstance(v, bool) else f"must be true or false, got {v!r}"


def first_item_error(values: Any, item: Checker) -> str | None:
    """The first item's error of a list, as "[i] message", or None."""
    for i, x in enumerate(values):
        msg = item(x)
        if msg:
            return f"[{i}] {msg}"
    return None


def check_sections(data: Any, schema: Mapping[str, Mapping[str, Any]], source: str,
                   allowed_extra: tuple[str, ...] = ()) -> None:
    """Raise :class:`ConfigError` for anything in ``data`` off ``schema``.

    Every schema section must be present as a table; a key is required unless its spec is
    ``(checker, False)``; unknown sections (beyond ``allowed_extra``) and keys are refused.
    """
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: expected a table of sections")
    for key in data:
        if key not in schema and key not in allowed_extra:
            raise ConfigError(f"{source}: unknown key {key!r} (known: {', '.join([*schema, *allowed_extra])})")
    for section, keys in schema.items():
        if section not in data:
            raise ConfigError(f"{source}: missing section [{section}]")
        table = data[section]
        if not isinstance(table, dict):
            raise ConfigError(f"{source}: [{section}] must be a table")
        for key in table:
            if key not in keys:
                raise ConfigError(f"{source}: [{section}] unknown key {key!r} (known: {', '.join(keys)})")
        for key, spec in keys.items():
            check, required = spec if isinstance(spec, tuple) else (spec, True)
            if key not in table:
                if required:
                    raise ConfigError(f"{source}: [{section}] missing key {key!r}")
                continue
            msg = check(table[key])
            if msg:
                raise ConfigError(f"{source}: [{section}] {key} {msg}")
