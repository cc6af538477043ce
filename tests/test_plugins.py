"""A new strategy and a new estimator family each take one module and one registry line
(docs/search.md "Adding a strategy", "Adding an estimator family"): the worked example of the
docs, registered here, runs through ``evo evolve``, ``evo export``, ``evo evaluate`` and the
shared strategy contract (evo/search/registry.py, evo/estimator/registry.py)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from evo.cli import main
from evo.errors import ConfigError
from evo.estimator import FAMILIES, load_config
from evo.estimator.family import Family
from evo.schema import Interval, check_sections
from evo.search.base import Param, Strategy
from evo.search.genes import Gene, GeneSpace
from evo.search.registry import STRATEGIES


# --- the toy strategy: (1 + λ) hill climbing in unit coordinates -------------------------------

class HillClimb(Strategy):
    name = "hill"
    summary = "(1 + λ) hill climbing: λ Gaussian steps around the best genome so far"
    parameters = (Param("population", 4, Interval(1, 1000, integer=True), "steps per generation"),
                  Param("sigma", 0.1, Interval(0.0, 1.0, lo_open=True), "step size in unit coordinates"))

    def _setup(self) -> None:
        self.center: np.ndarray | None = None

    def _batch_size(self) -> int:
        return self.population

    def _internal_ask(self, n: int) -> np.ndarray:
        if self.center is None:
            return self.space.sample(n, self.rng)
        u = np.clip(self.space.to_unit(self.center) + self.rng.normal(0.0, self.sigma, (n, self.space.dim)), 0, 1)
        return self.space.from_unit(u)

    def _internal_tell(self, genomes: np.ndarray, scores: np.ndarray) -> None:
        self.center = np.array(self.best.genome)

    def _internal_state(self) -> dict[str, Any]:
        return {"center": None if self.center is None else self.center.tolist()}

    def _load_internal_state(self, state: dict[str, Any]) -> None:
        self.center = None if state["center"] is None else np.array(state["center"])


# --- the toy estimator family: the arm held still at one pose --------------------------------

@dataclass(frozen=True)
class StillConfig:
    a2: float = 1.5707963267948966
    provenance: tuple[tuple[str, str], ...] = ()

    def without_provenance(self) -> "StillConfig":
        return StillConfig(self.a2)


class StillEstimator:
    def __init__(self, config: StillConfig, geometry: Any) -> None:
        self.pose = np.array([0.0, config.a2, 0, 0, 0, 0, 0])

    def reset(self) -> None:
        pass

    def step(self, t: float, readings: np.ndarray) -> np.ndarray:
        return self.pose.copy()

    def run(self, t: np.ndarray, readings: np.ndarray) -> np.ndarray:
        return np.tile(self.pose, (len(t), 1))


@dataclass(frozen=True)
class StillSpace:
    low: float = 0.0
    high: float = 3.14

    @property
    def genes(self) -> GeneSpace:
        return GeneSpace((Gene("a2", "real", self.low, self.high),))

    def decode(self, genome) -> StillConfig:
        return StillConfig(float(self.genes.check_genome(genome)[0]))

    def encode(self, config: StillConfig) -> np.ndarray:
        return np.array([config.a2])

    def key(self, genome) -> str:
        return repr(float(genome[0]))

    def to_dict(self) -> dict:
        return {"family": "still", "a2": {"low": self.low, "high": self.high}}

    def seeds(self) -> list:
        return [np.array([1.5707963267948966])]


def load_still(data: dict, source: str) -> StillConfig:
    check_sections({k: v for k, v in data.items() if k != "family"}, {}, source, allowed_extra=("a2", "provenance"))
    return StillConfig(float(data["a2"]), tuple(data.get("provenance", {}).items()))


def dump_still(c: StillConfig) -> dict:
    return {"family": "still", "a2": c.a2, **({"provenance": dict(c.provenance)} if c.provenance else {})}


STILL = Family(name="still", config_type=StillConfig, load=load_still, dump=dump_still, make=StillEstimator,
               space_from_dict=lambda data, source: StillSpace(data["a2"]["low"], data["a2"]["high"]),
               default_space=StillSpace, summary="the arm held still (a toy family)")


@pytest.fixture
def registered(monkeypatch):
    # the "one registry line" of each, undone after the test
    monkeypatch.setitem(STRATEGIES, HillClimb.name, HillClimb)
    monkeypatch.setitem(FAMILIES, STILL.name, STILL)


def test_evolve_export_and_evaluate_a_toy_family_with_a_toy_strategy(registered, tmp_path, capsys):
    def args(name: str, generations: int) -> list[str]:
        return ["evolve", "--name", name, "--estimator", "still", "--strategy", "hill", "--population", "3",
                "--generations", str(generations), "--regime", "slow", "--scenarios-count", "1",
                "--scenario-duration", "3", "--runs-dir", str(tmp_path), "--n-jobs", "1", "--quiet"]

    assert main(args("toy", 4)) == 0
    run = tmp_path / "toy"
    settings = (run / "settings.toml").read_text()
    assert 'estimator = "still"' in settings and "[strategy.hill]" in settings and "sigma = 0.1" in settings
    best = load_config(run / "best.toml")
    assert isinstance(best, StillConfig) and 0.0 <= best.a2 <= 3.14
    ck = json.loads((run / "checkpoint.json").read_text().split("\n", 1)[1])
    assert ck["strategy"]["strategy"] == "hill" and ck["strategy"]["internal"]["center"] == [best.a2]
    # resumed to 6 generations it equals a run of 6
    assert main(["evolve", "--resume", str(run), "--generations", "6", "--quiet"]) == 0
    assert main(args("six", 6)) == 0
    assert (run / "evaluations.csv").read_bytes() == (tmp_path / "six" / "evaluations.csv").read_bytes()
    # exported, the config loads and evaluates like any other
    out = tmp_path / "still.toml"
    assert main(["export", str(run), "-o", str(out)]) == 0
    assert dict(load_config(out).provenance)["family"] == "still"
    capsys.readouterr()
    assert main(["evaluate", "--config", str(out), "--regimes", "slow", "--count", "1", "--duration", "3"]) == 0
    assert "still" in capsys.readouterr().out


def test_a_strategy_parameter_of_another_strategy_is_refused(registered, tmp_path, capsys):
    assert main(["evolve", "--name", "x", "--strategy", "random", "--sigma", "0.2", "--runs-dir", str(tmp_path)]) == 2
    assert "--sigma is not a parameter of strategy 'random'" in capsys.readouterr().err
    assert main(["evolve", "--name", "x", "--strategy", "nope", "--runs-dir", str(tmp_path)]) == 2
    assert "unknown strategy 'nope'; known: ga, random, cma, niche, hill" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_a_space_of_one_family_is_refused_for_another(registered, tmp_path, capsys):
    space = tmp_path / "still.toml"
    space.write_text('family = "still"\n[a2]\nlow = 0.0\nhigh = 1.0\n')
    assert main(["evolve", "--name", "x", "--space", str(space), "--runs-dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert str(space) in err and "estimator family 'still'" in err and "'climber'" in err
    with pytest.raises(ConfigError, match="unknown estimator family 'nope'"):
        from evo.estimator.registry import config_from_dict
        config_from_dict({"family": "nope"}, "k.toml")
