"""bench/studies/kalman_eval.py's pure parts (docs/model.md "What the slow target would take"): its
``--noise`` overrides reach every scenario's noise model, its ``--noise`` and ``--with``
overrides refuse unknown keys and bad values in one line, and its ``--bank-oracle`` figure is
a per-frame choice among the bank's own filters."""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np
import pytest

from bench_scripts import load_bench
from evo.errors import ConfigError
from evo.estimator.kalman import KalmanConfig, KalmanEstimator
from evo.fitness.aligned import aligned_frame_errors


@pytest.fixture(scope="module")
def bench():
    return load_bench("studies/kalman_eval")


def test_noise_overrides_parse_and_name_what_is_wrong(bench):
    assert bench.noise_override("zero_offset=0") == ("zero_offset", 0.0)
    assert bench.noise_override("quantise=false") == ("quantise", False)
    for bad, named in (("foo=1", "foo"), ("zero_offset", "KEY=VALUE"), ("quantise=maybe", "quantise"),
                       ("mount_tilt=x", "mount_tilt")):
        with pytest.raises(argparse.ArgumentTypeError, match=named):
            bench.noise_override(bad)


def test_config_overrides_parse_toml_values_and_name_what_is_wrong(bench):
    assert bench.config_override("pull=[0, 0, 0, 0, 0.5, 1, 4]") == ("pull", [0, 0, 0, 0, 0.5, 1, 4])
    assert bench.config_override("hypotheses=8") == ("hypotheses", 8)
    for bad, named in (("pul=1", "pul"), ("hypotheses", "KEY=VALUE"), ("pull=[0, 0", "pull")):
        with pytest.raises(argparse.ArgumentTypeError, match=named):
            bench.config_override(bad)
    changed = bench.with_changes(KalmanConfig(), [bench.config_override("hypotheses=8")], "k.toml --with")
    assert changed == replace(KalmanConfig(), hypotheses=8)
    with pytest.raises(ConfigError, match=r"k\.toml --with: .*hypotheses"):
        bench.with_changes(KalmanConfig(), [("hypotheses", 0)], "k.toml --with")


def test_noise_overrides_reach_every_scenario(bench):
    plain = bench.scenarios_of("train-noisy/slow", count=2, duration=3.0)
    calm = bench.scenarios_of("train-noisy/slow", count=2, duration=3.0,
                              noise=[("zero_offset", 0.0), ("mount_tilt", 0.0)])
    for a, b in zip(plain, calm):
        assert a.spec.noise.zero_offset > 0 and b.spec.noise.zero_offset == 0.0 and b.spec.noise.mount_tilt == 0.0
        assert b.spec.noise.idle_noise == a.spec.noise.idle_noise
        assert np.array_equal(a.frames.angles, b.frames.angles)  # the same motion, other readings
        assert not np.array_equal(a.frames.observed, b.frames.observed)


def test_the_bank_oracle_chooses_among_the_banks_filters(bench):
    sc = bench.scenarios_of("train-noisy/slow", count=1, duration=12.0)[0]
    own = lambda angles: aligned_frame_errors(sc.frames.angles, angles, sc.geometry)[0].mean(axis=1)
    bank = KalmanEstimator(replace(KalmanConfig(), hypotheses=3), sc.geometry)
    angles, best = bench.run_watching_bank(bank, sc)
    assert np.array_equal(angles, KalmanEstimator(bank.config, sc.geometry).run(sc.frames.t, sc.frames.observed))
    assert np.all(best <= own(angles)) and np.any(best < own(angles) - 0.01)
    single = KalmanEstimator(KalmanConfig(), sc.geometry)
    angles, best = bench.run_watching_bank(single, sc)
    assert np.array_equal(best, own(angles))  # no bank: nothing else to choose
