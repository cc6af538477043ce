"""The estimator families evo knows, by name, and the paths every command shares through
them (SPEC §5; docs/search.md "Adding an estimator family"): config and space files of any
family, and :func:`estimate`, the one way a configuration (or a baseline) meets a stream.

Adding a family is one package (a :class:`~evo.estimator.family.Family` record) plus one
line in :data:`FAMILIES` below, or a call to :func:`register_family`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from evo.arm.geometry import ArmGeometry
from evo.errors import ConfigError
from evo.estimator import baselines
from evo.estimator.climber import family as climber
from evo.estimator.kalman import family as kalman
from evo.estimator.family import Codec, Family, StreamEstimator
from evo.tomlfile import dumps_toml, read_toml, write_toml

#: name -> family. The first is the default of files without a ``family`` key.
FAMILIES: dict[str, Family] = {f.name: f for f in (
    climber.FAMILY,
    kalman.FAMILY,
    baselines.FAMILY,
)}
DEFAULT_FAMILY = "climber"


def register_family(family: Family) -> Family:
    """Add a family (for plug-ins and tests); a name may be registered once."""
    if family.name in FAMILIES and FAMILIES[family.name] is not family:
        raise ConfigError(f"estimator family {family.name!r} is registered already")
    FAMILIES[family.name] = family
    return family


def get_family(name: str) -> Family:
    try:
        return FAMILIES[name]
    except KeyError:
        raise ConfigError(f"unknown estimator family {name!r}; known: {', '.join(FAMILIES)}") from None


def family_of(config: Any) -> Family:
    """The family whose config type ``config`` is."""
    for f in FAMILIES.values():
        if type(config) is f.config_type:
            return f
    raise ConfigError(f"{type(config).__name__} is not the config of any registered estimator family")


def searchable_families() -> tuple[str, ...]:
    return tuple(n for n, f in FAMILIES.items() if f.searchable)


# --- configs ----------------------------------------------------------------------------

def config_from_dict(data: Any, source: str = "<config>") -> Any:
    """A validated config of the family the data names (default: the climber)."""
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: expected a table of sections")
    name = data.get("family", DEFAULT_FAMILY)
    if not isinstance(name, str) or name not in FAMILIES:
        raise ConfigError(f"{source}: family: unknown estimator family {name!r}; known: {', '.join(FAMILIES)}")
    return FAMILIES[name].load(data, source)


def config_to_dict(config: Any) -> dict[str, Any]:
    return family_of(config).dump(config)


def load_config(path: Path | str) -> Any:
    """Read a config file of any family (``family = ...`` at its top; none: the climber), or
    the preset of that name where no such file exists (:func:`evo.presets.config_path`)."""
    from evo.presets import config_path

    path = config_path(path)
    return config_from_dict(read_toml(path, "config file"), str(path))


def dumps_config(config: Any, header: str = "") -> str:
    return dumps_toml(config_to_dict(config), header)


def save_config(config: Any, path: Path | str, header: str = "") -> None:
    """Write a config as TOML, atomically."""
    write_toml(path, config_to_dict(config), header)


# --- spaces -----------------------------------------------------------------------------

def space_from_dict(data: Any, source: str = "<space>", family: str | None = None) -> Codec:
    """A family's search space from plain data; ``family`` (if given) must match the data's."""
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: expected a table of sections")
    named = data.get("family", DEFAULT_FAMILY)
    f = get_family(named) if isinstance(named, str) else None
    if f is None or not f.searchable:
        raise ConfigError(f"{source}: family: {named!r} is not a searchable estimator family "
                          f"(known: {', '.join(searchable_families())})")
    if family is not None and family != named:
        raise ConfigError(f"{source}: a search space of estimator family {named!r}, but the run searches {family!r}")
    return f.space_from_dict(data, source)  # type: ignore[misc]


def default_space(family: str = DEFAULT_FAMILY, gyro: bool = False) -> Codec:
    """A family's default space; with ``gyro``, its space for streams with gyros."""
    f = get_family(family)
    if not f.searchable:
        raise ConfigError(f"estimator family {family!r} has no search space")
    if gyro:
        if f.gyro_space is None:
            raise ConfigError(f"estimator family {family!r} has no gyro genes; give a --space file "
                              f"to train it on a +gyro set")
        return f.gyro_space()
    return f.default_space()  # type: ignore[misc]


def load_space(path: Path | str, family: str | None = None) -> Codec:
    """Read a search-space file (of ``family``, if given); errors name the file and the key."""
    return space_from_dict(read_toml(path, "search-space file"), str(path), family)


def save_space(space: Codec, path: Path | str) -> None:
    write_toml(path, space.to_dict(), inline_arrays=False)


# --- estimation -------------------------------------------------------------------------

def make_estimator(target: Any, geometry: ArmGeometry) -> StreamEstimator:
    """An estimator for ``target``: a config of any family, or a baseline's name."""
    if isinstance(target, str):
        target = baselines.BaselineConfig(target)
    return family_of(target).make(target, geometry)


def estimate(target: Any, scenario: Any) -> np.ndarray:
    """Angles (N, 7) of ``target`` (a config or a baseline name) over a scenario's stream:
    anything with ``frames.t``, ``frames.observed`` and the ``geometry`` the estimator assumes.
    The one path of the fitness, ``evo estimate``, ``evaluate``, ``compare`` and the live tools."""
    return estimate_frames(target, scenario.frames, scenario.geometry)


def estimate_frames(target: Any, frames: Any, geometry: ArmGeometry) -> np.ndarray:
    """Angles (N, 7) of a stream of frames (its readings and, if it has them, its gyro: a
    family that knows no gyros still runs every stream without them)."""
    est = make_estimator(target, geometry)
    gyro = getattr(frames, "gyro", None)
    return est.run(frames.t, frames.observed) if gyro is None else est.run(frames.t, frames.observed, gyro)
