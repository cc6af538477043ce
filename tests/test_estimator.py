"""Estimator: the compiled kernel against the reference, streaming, causality, configs (SPEC §5)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from evo.arm import ArmGeometry
from evo.errors import ConfigError
from evo.estimator import (
    BaselineConfig, ClimberConfig, Estimator, ClimberEstimatorConfig, TermConfig, estimate, gravity_only, load_config,
    make_estimator, save_config, to_dict,
)
from evo.estimator.climber.config import from_dict
from evo.estimator.climber.handset import HANDSET
from evo.fitness.scenario import NoiseSpec, ScenarioSpec, simulate

ROOT = Path(__file__).resolve().parents[1]
N_FRAMES = 150


def _t(w, p, n):
    return TermConfig(w, p, (1.0,) * n)


CASES = {
    "thesis_initial": (HANDSET["thesis_initial"][0], "left"),
    "centred_all_terms": (ClimberEstimatorConfig(static=_t(0.3, 2.0, 3), smooth1=TermConfig(0.05, 2.0, (1, 2, 1, 0.5, 1, 1, 1)),
                                          alignment="centred"), "left"),
    "static_smooth_right_arm": (HANDSET["static_smooth"][0], "right"),
    "stateless": (HANDSET["stateless_static"][0], "left"),
    "odd_exponents": (ClimberEstimatorConfig(static=TermConfig(0.7, 1.5, (1.0, 0.5, 2.0)), dynamic=TermConfig(0.02, 0.75, (1, 1, 3)),
                                      climber=ClimberConfig(first_step=1.0, halvings=10, passes=3)), "left"),
    "gravity_baseline": (gravity_only(), "left"),
}


@pytest.fixture(scope="module")
def scenario():
    return simulate(ScenarioSpec(seed=21, regime="medium", duration=N_FRAMES * 0.03, jitter=0.2,
                                 noise=NoiseSpec(idle_noise=0.7, zero_offset=1.0)))


@pytest.mark.parametrize("case", list(CASES))
def test_kernel_gives_the_reference_angles_on_every_frame(case, scenario):
    config, side = CASES[case]
    geom = replace(scenario.geometry, side=side)
    t, obs = scenario.frames.t[:N_FRAMES], scenario.frames.observed[:N_FRAMES]
    fast = Estimator(config, geom).run(t, obs)
    ref = Estimator(config, geom, backend="reference").run(t, obs)
    assert fast.shape == (len(t), 7)
    assert np.abs(fast - ref).max() <= 1e-6
    assert np.any(np.abs(np.diff(fast, axis=0)) > 1e-3)  # it does move


def test_streaming_equals_batch(short_scenario):
    f = short_scenario.frames
    est = Estimator(ClimberEstimatorConfig(), short_scenario.geometry)
    batch = est.run(f.t, f.observed)
    est.reset()
    stream = np.array([est.step(t, r) for t, r in zip(f.t, f.observed)])
    np.testing.assert_array_equal(stream, batch)


def test_estimator_is_causal(short_scenario):
    f = short_scenario.frames
    est = Estimator(HANDSET["thesis_initial"][0], short_scenario.geometry)
    full = est.run(f.t, f.observed)
    k = 120
    changed = f.observed.copy()
    changed[k:] = np.random.default_rng(0).normal(0, 20, size=changed[k:].shape)
    part = est.run(f.t, changed)
    np.testing.assert_array_equal(part[:k], full[:k])
    assert not np.array_equal(part[k:], full[k:])


def test_streaming_rejects_time_going_back():
    est = Estimator(ClimberEstimatorConfig())
    est.step(0.0, np.tile([0, 0, 9.81], (3, 1)))
    with pytest.raises(ValueError, match="increase"):
        est.step(0.0, np.tile([0, 0, 9.81], (3, 1)))


def test_free_fall_reading_gives_no_nan():
    t = np.arange(20) * 0.03
    obs = np.zeros((20, 3, 3))
    obs[::2] = [0, 0, 9.81]
    for cfg in (HANDSET["static_smooth"][0], gravity_only(), ClimberEstimatorConfig()):
        out = Estimator(cfg).run(t, obs)
        assert np.all(np.isfinite(out))
        ref = Estimator(cfg, backend="reference").run(t[:6], obs[:6])
        assert np.abs(ref - out[:6]).max() <= 1e-6


def test_static_term_recovers_a_pose_at_rest():
    """Gravity fixes a resting pose up to rotations about the vertical: check the
    sensor frames' "up" directions match, not the angles."""
    from evo.arm.kinematics import forward_kinematics
    truth = np.array([-1.2, 1.1, 0.2, 1.3, 0.3, -0.4, 0.2])
    z = np.zeros((10, 7))
    from evo.fitness.scenario import sense
    rng = np.random.default_rng(0)
    frames = sense(np.arange(10) * 0.03, np.tile(truth, (10, 1)), z, z, ArmGeometry(), NoiseSpec(quantise=False), rng, rng)
    # a hill climber finds the nearest minimum: start it within reach of the true one
    start = tuple(truth + np.array([0.15, -0.1, 0.1, -0.15, 0.1, 0.1, -0.1]))
    cfg = replace(HANDSET["static_smooth"][0], smooth0=_t(0.0, 1.0, 7), smooth1=_t(0.0, 1.0, 7),
                  climber=ClimberConfig(start_pose=start, first_step=0.5, passes=8))
    est = Estimator(cfg).run(frames.t, frames.observed)[-1]
    up_est = forward_kinematics(est, ArmGeometry()).frames[0][:, 2, :]
    up_true = forward_kinematics(truth, ArmGeometry()).frames[0][:, 2, :]
    assert np.abs(up_est - up_true).max() < 1e-3


def test_baselines(short_scenario, tmp_path):
    f = short_scenario.frames
    np.testing.assert_array_equal(estimate("zeros", short_scenario), np.zeros((len(f.t), 7)))
    g = estimate(BaselineConfig("gravity"), short_scenario)
    assert g.shape == (len(f.t), 7) and np.all(np.isfinite(g))
    # gravity-only is the climber with the static term alone, through the same protocol
    np.testing.assert_array_equal(g, Estimator(gravity_only(), short_scenario.geometry).run(f.t, f.observed))
    zeros = make_estimator("zeros", short_scenario.geometry)
    assert np.array_equal(zeros.step(0.0, f.observed[0]), np.zeros(7))
    with pytest.raises(ValueError, match="unknown baseline"):
        estimate("median", short_scenario)
    # a baseline is a config file like any other
    path = tmp_path / "z.toml"
    save_config(BaselineConfig("zeros"), path)
    assert load_config(path) == BaselineConfig("zeros") and 'family = "baseline"' in path.read_text()


# --- configs -------------------------------------------------------------------------------

def test_config_round_trips_through_toml(tmp_path):
    cfg = CASES["odd_exponents"][0]
    path = tmp_path / "c.toml"
    save_config(cfg, path, header="a test")
    assert load_config(path) == cfg
    assert from_dict(to_dict(cfg)) == cfg


def test_handset_files_are_the_handset_configs():
    for name, (cfg, _) in HANDSET.items():
        assert load_config(ROOT / "runs" / "handset" / f"{name}.toml") == cfg


def _write(tmp_path, data) -> Path:
    import tomli_w
    p = tmp_path / "bad.toml"
    p.write_text(tomli_w.dumps(data))
    return p


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d["static"].update(colour="red"), r"\[static\] unknown key 'colour'"),
    (lambda d: d.update(extra={}), r"unknown key 'extra'"),
    (lambda d: d["smooth0"].update(weight="high"), r"\[smooth0\] weight must be a number"),
    (lambda d: d["domain"].update(weight=-1.0), r"\[domain\] weight must be in \[0"),
    (lambda d: d["dynamic"].update(components=[1.0, -2.0, 1.0]), r"\[dynamic\] components \[1\] must be in"),
    (lambda d: d["dynamic"].update(exponent=9.0), r"\[dynamic\] exponent must be in \[0.25, 4\]"),
    (lambda d: d.pop("smooth1"), r"missing section \[smooth1\]"),
    (lambda d: d["climber"].pop("halvings"), r"\[climber\] missing key 'halvings'"),
    (lambda d: d["climber"].update(halvings=2.5), r"\[climber\] halvings must be an integer"),
    (lambda d: d["dynamic"].update(alignment="late"), r"\[dynamic\] alignment must be one of current, centred"),
    (lambda d: d["domain"].update(lower=[0.0] * 6), r"\[domain\] lower must have 7 values"),
])
def test_bad_configs_name_the_file_and_key(tmp_path, mutate, message):
    data = to_dict(ClimberEstimatorConfig())
    mutate(data)
    path = _write(tmp_path, data)
    with pytest.raises(ConfigError, match=message) as info:
        load_config(path)
    assert str(path) in str(info.value)


def test_unreadable_config_files(tmp_path):
    with pytest.raises(ConfigError, match="no such config file"):
        load_config(tmp_path / "missing.toml")
    p = tmp_path / "broken.toml"
    p.write_text("[static\nweight = ")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(p)
