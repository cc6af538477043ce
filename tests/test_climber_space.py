"""The climber's search space and codec: exact genome round trips of the hand-set configs,
unit coordinates, TOML files and their errors (evo/estimator/climber/space.py, evo/search/genes.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from evo.errors import ConfigError
from evo.estimator.climber.config import ClimberConfig
from evo.estimator.climber.handset import HANDSET
from evo.estimator.registry import load_space, save_space
from evo.estimator.climber.space import DEFAULT_SPACE, ClimberSpace as SearchSpace


@pytest.mark.parametrize("name", sorted(HANDSET))
def test_handset_configs_round_trip_exactly(name):
    config = HANDSET[name][0]
    genome = DEFAULT_SPACE.encode(config)
    assert DEFAULT_SPACE.decode(genome) == config
    # and through unit coordinates, to within rounding of log10/10**x
    back = DEFAULT_SPACE.genes.from_unit(DEFAULT_SPACE.genes.to_unit(genome))
    assert np.allclose(back, genome, rtol=1e-12, atol=0)


def test_weights_span_eight_decades_with_an_off_state():
    lo, hi = DEFAULT_SPACE.weight_range
    assert math.log10(hi / lo) >= 8
    on = DEFAULT_SPACE.genes.gene("dynamic.on")
    assert on.choices == (False, True)
    off = HANDSET["static_smooth"][0]           # dynamic weight 0
    g = DEFAULT_SPACE.encode(off)
    assert g[DEFAULT_SPACE.genes.index("dynamic.on")] == 0.0
    assert DEFAULT_SPACE.decode(g).dynamic.weight == 0.0


def test_every_point_of_the_unit_cube_decodes_to_a_valid_config():
    rng = np.random.default_rng(3)
    u = np.concatenate([rng.random((50, DEFAULT_SPACE.genes.dim)), np.zeros((1, DEFAULT_SPACE.genes.dim)),
                        np.ones((1, DEFAULT_SPACE.genes.dim))])
    for g in DEFAULT_SPACE.genes.from_unit(u):
        c = DEFAULT_SPACE.decode(g)          # ClimberEstimatorConfig validates itself
        assert 1e-6 <= c.smooth0.weight <= 1e3 or c.smooth0.weight == 0.0
        assert 0.25 <= c.dynamic.exponent <= 4.0


def test_log_genes_are_uniform_in_log10():
    space = SearchSpace()
    rng = np.random.default_rng(0)
    w = space.genes.sample(4000, rng)[:, space.genes.index("smooth1.weight")]
    # log-uniform over [1e-6, 1e3]: about 1/9 of the draws per decade
    frac = np.mean((w > 1e-6) & (w < 1e-5))
    assert 0.08 < frac < 0.14


def test_out_of_space_configs_are_refused_naming_the_gene():
    config = HANDSET["base"][0].with_term("smooth1", weight=1e5)
    with pytest.raises(ConfigError, match="smooth1.weight"):
        DEFAULT_SPACE.encode(config)
    narrow = SearchSpace(exponent_choices=(1.0, 2.0), exponent_range=None)
    with pytest.raises(ConfigError, match="dynamic.exponent"):
        narrow.encode(HANDSET["base"][0].with_term("dynamic", exponent=3.0))
    fixed = SearchSpace(halvings=6)
    with pytest.raises(ConfigError, match="climber.halvings"):
        fixed.encode(HANDSET["base"][0])


def test_climber_genes_can_be_switched_on():
    space = SearchSpace(first_step=(0.05, 2 * math.pi), halvings=(2, 16), passes=(1, 3))
    assert {"climber.first_step", "climber.halvings", "climber.passes"} <= set(space.genes.names)
    for name, (config, _) in HANDSET.items():
        assert space.decode(space.encode(config)) == config, name
    g = space.genes.from_unit(np.full(space.genes.dim, 0.999999))
    c = space.decode(g)
    assert c.climber.halvings == 16 and c.climber.passes == 3
    assert isinstance(c.climber, ClimberConfig)


def test_decode_refuses_a_genome_outside_the_space():
    g = DEFAULT_SPACE.encode(HANDSET["base"][0])
    g[DEFAULT_SPACE.genes.index("dynamic.alignment")] = 2.0
    with pytest.raises(ConfigError, match="dynamic.alignment"):
        DEFAULT_SPACE.decode(g)
    with pytest.raises(ConfigError, match="genes"):
        DEFAULT_SPACE.decode(g[:-1])


def test_space_toml_round_trip(tmp_path):
    space = SearchSpace(weight_range=(1e-5, 1e2), exponent_choices=(1.0, 2.0), exponent_range=None,
                        halvings=(4, 12), alignment="centred", stateless=False)
    path = tmp_path / "space.toml"
    save_space(space, path)
    assert load_space(path) == space
    assert load_space(path).genes.names == space.genes.names


@pytest.mark.parametrize("edit, key", [
    (("weights", "low", 1e4), "[weights] low must be below high"),
    (("weights", "high", -1.0), "[weights] high"),
    (("exponents", "high", 9.0), "[exponents] high"),
    (("components", "low", "a"), "[components] low"),
    (("climber", "halvings", [8, 4]), "[climber] halvings"),
    (("climber", "passes", 0), "[climber] passes"),
    (("dynamic", "alignment", "later"), "[dynamic] alignment"),
    (("climber", "typo", 1), "[climber] unknown key 'typo'"),
])
def test_bad_space_files_name_file_and_key(tmp_path, edit, key):
    data = DEFAULT_SPACE.to_dict()
    section, k, v = edit
    data[section][k] = v
    import tomli_w
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(data))
    with pytest.raises(ConfigError) as exc:
        load_space(path)
    assert str(path) in str(exc.value) and key in str(exc.value)


def test_missing_and_invalid_files(tmp_path):
    with pytest.raises(ConfigError, match="no such search-space file"):
        load_space(tmp_path / "none.toml")
    (tmp_path / "x.toml").write_text("[weights\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_space(tmp_path / "x.toml")
