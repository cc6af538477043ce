"""One validation vocabulary: every declared constraint (configs, search spaces, run settings,
strategy parameters, the evaluator, scenario specs and noise) refuses the invalid values it
generates itself, each with one line that names the file (where there is one) and the key
(evo/schema.py)."""

from __future__ import annotations

import copy
import dataclasses

import pytest

from evo.errors import EvoError
from evo.estimator.climber.config import SCHEMA, from_dict, to_dict, ClimberEstimatorConfig
from evo.estimator.climber.space import DEFAULT_SPACE, SPACE_SCHEMA, ClimberSpace
from evo.fitness.scenario import NOISE_CONSTRAINTS, SPEC_CONSTRAINTS, NoiseSpec, ScenarioSpec
from evo.fitness.scenarios import scenario_set
from evo.schema import Interval, IsBool, ListOf, NumberOrRange, OneOf
from evo.search.base import BASE_PARAMETERS
from evo.search.parallel import EVALUATOR_CONSTRAINTS, Evaluator
from evo.search.registry import STRATEGIES
from evo.search.settings import RUN_CONSTRAINTS, RunSettings

#: Run settings whose default is None ("not given": validation resolves to its default) take None.
RUN_DEFAULTS = {f.name: f.default for f in dataclasses.fields(RunSettings)}

SPACE = DEFAULT_SPACE.genes
SPECS = scenario_set("train", "fast", count=1, duration=1.0)


def refuses(make, value, *needles: str) -> None:
    with pytest.raises(EvoError) as info:
        make()
    msg = str(info.value)
    assert "\n" not in msg, msg
    for n in needles:
        assert n in msg, (msg, n, value)


def cases(constraints: dict, skip=()) -> list[tuple[str, object]]:
    out = [(key, bad) for key, c in constraints.items() for bad in c.invalid_examples()]
    return [(k, v) for k, v in out if (k, v) not in skip]


def test_every_constraint_generates_values_it_refuses():
    for c in (Interval(0, 1), Interval(1, 10, integer=True), Interval(0, 1, lo_open=True, hi_open=True),
              OneOf(("a", "b")), IsBool, ListOf(Interval(0, 1), 3), NumberOrRange(Interval(0, 5))):
        for bad in c.invalid_examples():
            assert c.error(bad), (c, bad)


@pytest.mark.parametrize("section, key, bad", [
    (s, k, bad) for s, keys in SCHEMA.items() for k, c in keys.items() for bad in c.invalid_examples()])
def test_config_files(section, key, bad):
    data = to_dict(ClimberEstimatorConfig().with_term("gyro", weight=1.0))  # [gyro] is written when on
    data[section][key] = bad
    refuses(lambda: from_dict(data, "cfg.toml"), bad, "cfg.toml", f"[{section}] {key}")


@pytest.mark.parametrize("section, key, bad", [
    (s, k, bad) for s, keys in SPACE_SCHEMA.items() for k, (c, _) in keys.items() for bad in c.invalid_examples()])
def test_space_files(section, key, bad):
    data = copy.deepcopy(ClimberSpace(gyro=True).to_dict())  # [gyro] is written for a gyro space
    if section == "exponents" and key == "choices":
        data["exponents"] = {}
    if section == "components" and key != "search":
        data["components"]["search"] = True
    data[section][key] = bad
    refuses(lambda: ClimberSpace.from_dict(data, "space.toml"), bad, "space.toml", f"[{section}]", key)


@pytest.mark.parametrize("key, bad", [(k, bad) for k, bad in cases(RUN_CONSTRAINTS)
                                      if not (bad is None and RUN_DEFAULTS.get(k, 0) is None)])
def test_run_settings(key, bad):
    refuses(lambda: RunSettings(**{"name": "x", key: bad}), bad, "name" if key == "name" else key)


@pytest.mark.parametrize("strategy, key, bad", [
    (n, p.name, bad) for n, cls in STRATEGIES.items() for p in (*cls.parameters, *BASE_PARAMETERS)
    for bad in p.constraint.invalid_examples() if not (bad is None and p.default is None)])
def test_strategy_parameters(strategy, key, bad):
    refuses(lambda: STRATEGIES[strategy](SPACE, **{key: bad}), bad, f"{strategy}: {key}")


@pytest.mark.parametrize("key, bad", cases(EVALUATOR_CONSTRAINTS))
def test_evaluator(key, bad):
    refuses(lambda: Evaluator(SPECS, **{key: bad}), bad, key)


@pytest.mark.parametrize("key, bad", cases(NOISE_CONSTRAINTS))
def test_noise(key, bad):
    refuses(lambda: NoiseSpec(**{key: bad}), bad, f"noise: {key}")


@pytest.mark.parametrize("key, bad", cases(SPEC_CONSTRAINTS, skip=[("movement_time", None)]))
def test_scenario_specs(key, bad):
    refuses(lambda: ScenarioSpec(**{key: bad}), bad, key)


def test_a_huge_scenario_is_refused_before_allocating():
    refuses(lambda: ScenarioSpec(duration=86_400.0, dt=1e-4), None, "frames", "GiB")


@pytest.mark.parametrize("key, bad", cases(__import__("evo.mocap.scenario", fromlist=["x"]).MOCAP_CONSTRAINTS,
                                           skip=[("start", None), ("end", None), ("smoothing", None)]))
def test_mocap_specs(key, bad):
    from evo.mocap.scenario import MocapSpec

    refuses(lambda: MocapSpec(**{"clip": "cmu_02_09_swordplay", key: bad}), bad, key)
