"""Gyros (issue 13): the MotionPlus model, gyro frames, the calibration lead-in and the
climber's gyro term."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from evo.arm import gyro as mp
from evo.arm.geometry import CALIBRATION_POSE
from evo.errors import FramesError
from evo.estimator import Estimator, ClimberEstimatorConfig, load_config
from evo.estimator.climber.config import from_dict, to_dict
from evo.fitness.frames import frames_from_table, read_frames, write_frames
from evo.fitness.scenario import GyroSpec, NoiseSpec, ScenarioSpec, simulate
from evo.fitness.scenarios import scenario_set, split_set

SPEC = ScenarioSpec(seed=5, regime="slow", duration=6.0, noise=NoiseSpec(idle_noise=0.7), jitter=0.1,
                    gyro=GyroSpec(zero_offset=1.0, noise=0.3, drift=0.02), calibration=1.0)


def test_slow_and_fast_ranges_switch_at_the_documented_rate():
    slow_max = 8192 / (4352 / 270) * math.pi / 180  # Dolphin: SENSOR_RANGE / SLOW_SCALE
    assert mp.SLOW_MAX == pytest.approx(slow_max, rel=1e-12)
    w = np.array([0.0, 0.999 * slow_max, 1.001 * slow_max, -1.001 * slow_max, 100.0])
    counts, slow = mp.counts_from_rate(w)
    assert slow.tolist() == [True, True, False, False, False]
    assert counts[0] == 8192
    assert counts[1] == round(8192 + 0.999 * slow_max * mp.SLOW_SCALE)   # near the top of the slow range
    assert counts[2] == round(8192 + 1.001 * slow_max * mp.FAST_SCALE)   # a quarter of the way in fast
    assert counts[4] == mp.MAX_COUNT                                     # saturated
    back = mp.rate_from_counts(counts[:4], slow[:4])
    assert np.abs(back - w[:4]).max() <= 0.5 / mp.FAST_SCALE
    assert mp.counts_from_rate(np.array([-100.0]))[0][0] == mp.MIN_COUNT  # symmetric: 16384 - 16383


def test_a_unit_at_rest_reads_its_bias_only():
    spec = ScenarioSpec(seed=2, duration=3.0, calibration=3.0, gyro=GyroSpec(quantise=False, zero_offset=5.0))
    f = simulate(spec).frames
    np.testing.assert_array_equal(f.gyro_truth, 0.0)
    bias = f.gyro[0]
    assert np.all(np.abs(bias) <= math.radians(5.0)) and np.any(np.abs(bias) > math.radians(0.5))
    np.testing.assert_array_equal(f.gyro, np.broadcast_to(bias, f.gyro.shape))  # constant, per unit and axis
    quantised = simulate(replace(spec, gyro=GyroSpec(zero_offset=5.0))).frames
    np.testing.assert_array_equal(quantised.gyro_counts, mp.counts_from_rate(bias)[0][None].repeat(len(f), 0))


def test_with_and_without_gyros_differ_only_in_the_gyro_columns():
    a = simulate(replace(SPEC, gyro=None)).frames.to_frame()
    b = simulate(SPEC).frames.to_frame()
    gyro_cols = [c for c in b.columns if c not in a.columns]
    assert len(gyro_cols) == 36 and all(c[:1] in "wg" for c in gyro_cols)
    pd.testing.assert_frame_equal(a, b[a.columns])


def test_calibration_holds_the_pose_then_moves():
    f = simulate(SPEC).frames
    still = f.t < 1.0
    np.testing.assert_array_equal(f.angles[still], np.broadcast_to(CALIBRATION_POSE, f.angles[still].shape))
    np.testing.assert_array_equal(f.rates[still], 0.0)
    assert np.abs(f.angles[-1] - np.array(CALIBRATION_POSE)).max() > 0.1
    # the keys of specs without the new fields are the keys they had before them
    assert ScenarioSpec(seed=3, regime="slow", duration=10).key() == "434ca0034c588eff"


def test_gyro_sets_are_their_base_sets_with_gyros():
    base = scenario_set("heldout", "fast", count=1, duration=5.0)
    gyro = scenario_set("heldout+gyro", "fast", count=1, duration=5.0)
    assert [g.name for g in gyro] == [f"{b.label}+gyro" for b in base]
    assert all(g.gyro is not None and g.calibration == 1.0 and g.seed == b.seed for g, b in zip(gyro, base))
    assert split_set("mocap+gyro") == ("mocap", True)
    with pytest.raises(Exception, match="live sessions carry gyros"):
        scenario_set("logs+gyro", "all", folder="x")


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_gyro_frames_round_trip(tmp_path, suffix):
    f = simulate(SPEC).frames
    path = tmp_path / f"f{suffix}"
    write_frames(f, path)
    g = read_frames(path)
    for name in ("gyro", "gyro_truth", "gyro_counts", "gyro_slow", "observed", "counts"):
        np.testing.assert_array_equal(getattr(g, name), getattr(f, name), err_msg=name)
    assert g.gyro_counts.dtype == np.uint16 and g.gyro_slow.dtype == bool


def test_gyro_rates_come_from_counts_when_the_table_has_no_observed_rates():
    df = simulate(SPEC).frames.to_frame()
    f = frames_from_table(df.drop(columns=[c for c in df.columns if c.startswith("go")]))
    np.testing.assert_array_equal(f.gyro, mp.rate_from_counts(f.gyro_counts, f.gyro_slow))


@pytest.mark.parametrize("column, value, message", [
    ("gc2y", 16384, "row 4, column gc2y: gyro counts are integers 0..16383"),
    ("gc1x", 12.5, "row 4, column gc1x: gyro counts are integers"),
    ("gs3z", 2, "row 4, column gs3z: slow-mode flags are 0 or 1"),
])
def test_bad_gyro_counts_name_row_and_column(column, value, message):
    df = simulate(SPEC).frames.to_frame()
    df[column] = df[column].astype(float)
    df.loc[3, column] = value
    with pytest.raises(FramesError, match=message):
        frames_from_table(df, "s.csv")
    good = simulate(SPEC).frames.to_frame()
    with pytest.raises(FramesError, match="without their slow-mode flags"):
        frames_from_table(good.drop(columns=[c for c in good.columns if c.startswith("gs")]), "s.csv")


# --- the climber's gyro term ----------------------------------------------------------------

BASE = load_config("runs/all/best_export.toml")
GYRO_CONFIG = replace(BASE.with_term("gyro", weight=10.0, exponent=2.0, components=(1.0, 0.5, 2.0)),
                      gyro_calibration=1.0, climber=replace(BASE.climber, start_pose=CALIBRATION_POSE))


@pytest.mark.parametrize("side", ["left", "right"])
def test_kernel_gives_the_reference_angles_with_the_gyro_term(side):
    sc = simulate(replace(SPEC, geometry=replace(SPEC.geometry, side=side)))
    f, n = sc.frames, 50
    gyro = f.gyro[:n].copy()
    gyro[20] = np.nan  # a MotionPlus gap: no gyro term on frames 20 and 21
    fast = Estimator(GYRO_CONFIG, sc.geometry).run(f.t[:n], f.observed[:n], gyro)
    ref = Estimator(GYRO_CONFIG, sc.geometry, backend="reference").run(f.t[:n], f.observed[:n], gyro)
    assert np.abs(fast - ref).max() <= 1e-9
    without = Estimator(replace(GYRO_CONFIG, gyro=replace(GYRO_CONFIG.gyro, weight=0.0)), sc.geometry).run(
        f.t[:n], f.observed[:n])
    assert np.abs(fast - without).max() > 1e-3  # the term does something


def test_gyro_streaming_equals_batch_and_is_causal():
    f = simulate(SPEC).frames
    est = Estimator(GYRO_CONFIG)
    batch = est.run(f.t, f.observed, f.gyro)
    est.reset()
    stream = np.array([est.step(t, r, g) for t, r, g in zip(f.t, f.observed, f.gyro)])
    np.testing.assert_array_equal(stream, batch)
    changed = f.gyro.copy()
    changed[100:] += 0.5
    part = est.run(f.t, f.observed, changed)
    np.testing.assert_array_equal(part[:100], batch[:100])
    assert not np.array_equal(part[100:], batch[100:])


def test_the_gyro_term_holds_the_heading_that_accelerometers_cannot_see():
    from evo.fitness.aligned import aligned_error_sums
    from evo.fitness.metrics import error_sums
    sc = simulate(replace(SPEC, duration=20.0))
    f = sc.frames
    acc = Estimator(replace(GYRO_CONFIG, gyro=replace(GYRO_CONFIG.gyro, weight=0.0))).run(f.t, f.observed)
    gyr = Estimator(GYRO_CONFIG).run(f.t, f.observed, f.gyro)
    raw = [error_sums(f.angles, e, sc.geometry).value("positions", "mae") for e in (acc, gyr)]
    heading = [aligned_error_sums(f.angles, e, sc.geometry).value("heading", "mae") for e in (acc, gyr)]
    assert raw[1] < 0.5 * raw[0] and heading[1] < 0.5 * heading[0]


def test_a_gyro_config_refuses_a_stream_without_gyros_and_others_ignore_gyros():
    f = simulate(SPEC).frames
    with pytest.raises(ValueError, match="gyro term but the stream has no gyro columns"):
        Estimator(GYRO_CONFIG).run(f.t, f.observed)
    plain = Estimator(BASE)
    np.testing.assert_array_equal(plain.run(f.t, f.observed, f.gyro), plain.run(f.t, f.observed))


def test_gyro_section_is_optional_and_round_trips():
    data = to_dict(BASE)
    assert "gyro" not in data  # older files are written back unchanged
    assert from_dict(data) == BASE
    d = to_dict(GYRO_CONFIG)
    assert d["gyro"] == {"weight": 10.0, "exponent": 2.0, "components": [1.0, 0.5, 2.0], "calibration": 1.0}
    assert from_dict(d) == GYRO_CONFIG
    d["gyro"]["calibration"] = -1.0
    with pytest.raises(Exception, match=r"\[gyro\] calibration"):
        from_dict(d, "c.toml")
    assert ClimberEstimatorConfig().uses_gyro is False


def test_the_gyro_space_has_gyro_genes_and_runs_on_gyro_sets_pick_it():
    from evo.estimator.climber.space import DEFAULT_SPACE, GYRO_SPACE, ClimberSpace
    from evo.search.settings import RunSettings
    extra = [n for n in GYRO_SPACE.genes.names if n not in DEFAULT_SPACE.genes.names]
    assert extra == ["gyro.on", "gyro.weight", "gyro.exponent", "gyro.components.0", "gyro.components.1",
                     "gyro.components.2"]
    seeds = GYRO_SPACE.seeds()
    assert len(seeds) == 2 * len(DEFAULT_SPACE.seeds())
    configs = [GYRO_SPACE.decode(s) for s in seeds]
    assert all(c.climber.start_pose == CALIBRATION_POSE and c.gyro_calibration == 1.0 for c in configs)
    assert sum(c.uses_gyro for c in configs) == len(DEFAULT_SPACE.seeds())
    for s in seeds:
        np.testing.assert_array_equal(GYRO_SPACE.encode(GYRO_SPACE.decode(s)), s)
    assert ClimberSpace.from_dict(GYRO_SPACE.to_dict()) == GYRO_SPACE
    assert "gyro" not in DEFAULT_SPACE.to_dict()
    with pytest.raises(Exception, match="gyro = .* is fixed"):
        DEFAULT_SPACE.encode(replace(GYRO_CONFIG, climber=replace(GYRO_CONFIG.climber, start_pose=(0.0,) * 7)))
    assert RunSettings(name="g", scenario_set="train+gyro").space == GYRO_SPACE
    assert RunSettings(name="g", scenario_set="train").space == DEFAULT_SPACE


def test_simulate_writes_gyro_columns_and_refuses_gyro_options_without_gyro(tmp_path, capsys):
    from evo.cli import main
    out = tmp_path / "g.csv"
    assert main(["simulate", "--regime", "slow", "--duration", "3", "--gyro", "--gyro-noise", "0.3", "-o", str(out)]) == 0
    f = read_frames(out)
    spec = ScenarioSpec(regime="slow", duration=3.0, gyro=GyroSpec(noise=0.3), calibration=1.0)
    np.testing.assert_array_equal(f.gyro_counts, simulate(spec).frames.gyro_counts)
    assert main(["simulate", "--duration", "3", "--gyro-drift", "0.1", "-o", str(tmp_path / "x.csv")]) == 2
    assert "--gyro-drift: not used without --gyro" in capsys.readouterr().err
    assert not (tmp_path / "x.csv").exists()


def test_evaluate_names_the_missing_gyro_in_one_line(tmp_path, capsys):
    from evo.cli import main
    from evo.estimator import save_config
    cfg = tmp_path / "g.toml"
    save_config(GYRO_CONFIG, cfg)
    assert main(["evaluate", "--config", str(cfg), "--scenarios", "heldout", "--regimes", "slow", "--count", "1",
                 "--duration", "3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "gyro term but the stream has no gyro columns" in err[0]
