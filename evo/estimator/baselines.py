"""The thesis's two baselines as estimators of the family protocol (thesis: Appendix A,
"Experimental results": "an answer of only zeroes" and "taking just the gravity vector into
consideration"; SPEC §5 "Baselines").

A :class:`BaselineConfig` names one; ``make`` gives a :class:`ZerosEstimator` or the climber
with :func:`gravity_only`, so a baseline runs, scores and compares through the same path as
any configuration. As a file: ``family = "baseline"`` and ``name = "zeros"``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from evo.arm.geometry import ArmGeometry
from evo.errors import ConfigError
from evo.estimator.climber.estimator import Estimator, gravity_only
from evo.estimator.family import Family
from evo.schema import OneOf, check_value

BASELINES: tuple[str, ...] = ("zeros", "gravity")


@dataclass(frozen=True)
class BaselineConfig:
    """A baseline by name: "zeros" (the predefined answer) or "gravity" (static term alone)."""

    name: str
    provenance: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        msg = OneOf(BASELINES).error(self.name)
        if msg:
            raise ValueError(f"unknown baseline {self.name!r}; known: {', '.join(BASELINES)}")

    def without_provenance(self) -> "BaselineConfig":
        return BaselineConfig(self.name)


class ZerosEstimator:
    """The all-zeros answer: every frame, every angle 0."""

    def reset(self) -> None:
        pass

    def step(self, t: float, readings: np.ndarray, gyro: np.ndarray | None = None) -> np.ndarray:
        return np.zeros(7)

    def run(self, t: np.ndarray, readings: np.ndarray, gyro: np.ndarray | None = None) -> np.ndarray:
        return np.zeros((len(t), 7))


def make(config: BaselineConfig, geometry: ArmGeometry) -> Any:
    return ZerosEstimator() if config.name == "zeros" else Estimator(gravity_only(), geometry)


def load(data: dict[str, Any], source: str) -> BaselineConfig:
    unknown = set(data) - {"family", "name", "provenance"}
    if unknown:
        raise ConfigError(f"{source}: unknown key {sorted(unknown)[0]!r} (known: family, name, provenance)")
    if "name" not in data:
        raise ConfigError(f"{source}: missing key 'name'")
    check_value(data["name"], OneOf(BASELINES), f"{source}: name")
    return BaselineConfig(data["name"], tuple((str(k), str(v)) for k, v in data.get("provenance", {}).items()))


def dump(config: BaselineConfig) -> dict[str, Any]:
    out: dict[str, Any] = {"family": "baseline", "name": config.name}
    if config.provenance:
        out["provenance"] = dict(config.provenance)
    return out


FAMILY = Family(name="baseline", config_type=BaselineConfig, load=load, dump=dump, make=make,
                summary="the thesis's baselines: zeros (the predefined answer) and gravity (static term alone)")
