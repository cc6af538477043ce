"""Every compiled kernel is total (issue 26; thesis: "Algorithm implementation", "Future
work"): for any finite readings and gyro rates, increasing times (tiny, huge, nanosecond
stamps; a repeated time only where the input allows it) and any config the schema accepts
at its extremes, it returns finite angles or its documented clamp, never an exception or
NaN. One property per kernel (the climber's ``run_frames``, the Kalman filter's
``run_filter``, its linear algebra, sensor model, hypothesis bank's static solve, hand
read-out and self-calibration), plus the CMA-ES margin on means outside the unit cube.

The configs are drawn from the schemas themselves (each key at its bounds, an open bound as
the next float past it, or its default), so a key added to a schema is covered. Small
streams and few examples keep each property to a few seconds; the examples are derandomised
so a fresh clone runs the same ones.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from evo.arm.geometry import DEFAULT_GEOMETRY
from evo.estimator import Estimator
from evo.estimator.climber.config import SCHEMA as CLIMBER_SCHEMA, from_dict as climber_from_dict, to_dict as climber_to_dict
from evo.estimator.kalman import KalmanConfig, KalmanEstimator
from evo.estimator.kalman import bank, readout, selfcal
from evo.estimator.kalman.config import SCHEMA as KALMAN_SCHEMA
from evo.estimator.kalman.estimator import SAT_HIGH, SAT_LOW, static_config
from evo.estimator.kalman.linalg import chol_solve, cholesky, make_pd
from evo.estimator.kalman.model import angular_velocities, arm_numbers, readings
from evo.estimator.registry import load_config
from evo.schema import Interval, IsBool, ListOf, OneOf
from evo.search.cma import apply_margin

ROOT = Path(__file__).resolve().parents[1]
FAST = settings(max_examples=50, deadline=None, derandomize=True, database=None)
LOWER = np.array(DEFAULT_GEOMETRY.limits.lower)
UPPER = np.array(DEFAULT_GEOMETRY.limits.upper)
ARM = arm_numbers(DEFAULT_GEOMETRY)
GEOMETRIES = (DEFAULT_GEOMETRY, replace(DEFAULT_GEOMETRY, side="right"))
#: Keys whose upper bound costs seconds a frame (a thousand static solves), not coverage.
CHEAP = {"spawn_starts": (1, 2), "spawn_every": (1, 10_000), "hypotheses": (1, 3, 16)}


# --- inputs -------------------------------------------------------------------------------

def magnitudes(lo: int = -300, hi: int = 300) -> st.SearchStrategy[float]:
    """Finite numbers from 1e-300 to 1e300 in size, either sign, and ordinary ones."""
    huge = st.builds(lambda s, m, e: s * m * 10.0 ** e, st.sampled_from([-1.0, 1.0]),
                     st.floats(1.0, 9.99), st.integers(lo, hi))
    return st.one_of(st.just(0.0), st.floats(-20.0, 20.0), huge)


def steps(zero: bool) -> st.SearchStrategy[float]:
    """A frame interval: 30 ms, 10 ms in nanoseconds, 10·30 ms, or 1e-300 .. 1e300 s."""
    base = st.one_of(st.sampled_from([0.03, 1e7, 0.3]), st.builds(lambda e: 10.0 ** e, st.integers(-300, 300)))
    return st.one_of(base, st.just(0.0)) if zero else base


@st.composite
def streams(draw, zero_dt: bool = False, frames: tuple[int, int] = (2, 8)):
    """(t, readings, gyro) of a few frames: a real scenario's start with some readings and
    gyro rates replaced by extreme ones (gyro rows NaN: a gap), times from extreme steps
    (strictly increasing unless ``zero_dt``: a step below the spacing of t is its next float)."""
    n = draw(st.integers(*frames))
    z = _base().frames.observed[:n].copy()
    g = _base().frames.gyro[:n].copy()
    for _ in range(draw(st.integers(0, 2 * n))):
        k, i, c = draw(st.integers(0, n - 1)), draw(st.integers(0, 2)), draw(st.integers(0, 2))
        z[k, i, c] = draw(magnitudes())
        g[k, i, c] = draw(st.one_of(magnitudes(), st.just(math.nan)))
    if draw(st.booleans()):
        z[draw(st.integers(0, n - 1))] = draw(magnitudes())  # one whole frame off the scale
    t = np.empty(n)
    t[0] = draw(st.sampled_from([0.0, 1.7e18, 1e300]))
    for k in range(1, n):
        dt = draw(steps(zero_dt))
        t[k] = t[k - 1] + dt
        if not zero_dt or dt > 0.0:
            t[k] = max(t[k], np.nextafter(t[k - 1], math.inf))
    return t, z, g


_BASE = []


def _base():
    """A short simulated stream with gyros (built once)."""
    if not _BASE:
        from evo.fitness.scenario import GyroSpec, ScenarioSpec
        _BASE.append(ScenarioSpec(seed=5, regime="fast", duration=0.4, gyro=GyroSpec()).simulate())
    return _BASE[0]


def extremes(check, default, key: str = "") -> st.SearchStrategy:
    """A value the schema's ``check`` accepts at its edges (or the default), for ``key``."""
    if key in CHEAP:
        return st.sampled_from(CHEAP[key])
    if isinstance(check, tuple):  # (constraint, required)
        check = check[0]
    if isinstance(check, OneOf):
        return st.sampled_from(check.choices)
    if check is IsBool:
        return st.booleans()
    if isinstance(check, ListOf):
        item = extremes(check.item, None)
        return st.lists(item, min_size=check.n, max_size=check.n)
    assert isinstance(check, Interval), check
    edges = []
    for bound, open_, towards in ((check.lo, check.lo_open, math.inf), (check.hi, check.hi_open, -math.inf)):
        if math.isfinite(bound):
            if check.integer:
                edges.append(int(bound) + (1 if towards > 0 else -1) * open_)
            else:
                edges.append(float(np.nextafter(bound, towards)) if open_ else float(bound))
                if bound == 0.0:
                    edges += [1e-308, 1e-20]  # the tiny values the issue names
    if default is not None:
        edges.append(default)
    return st.sampled_from(edges)


@st.composite
def kalman_configs(draw):
    """A KalmanConfig with every key drawn at its schema's edges or default."""
    body = KalmanConfig().to_dict()["kalman"]
    for key, check in KALMAN_SCHEMA["kalman"].items():
        body[key] = draw(extremes(check, body.get(key), key))
    return KalmanConfig.from_dict({"family": "kalman", "kalman": body})


@st.composite
def climber_configs(draw):
    """An ClimberEstimatorConfig with every key drawn at its schema's edges (lower below upper)."""
    data = climber_to_dict(static_config())
    data["gyro"] = {"weight": 1.0, "exponent": 1.0, "components": [1.0] * 3, "calibration": 0.5}
    for section, keys in CLIMBER_SCHEMA.items():
        for key, check in keys.items():
            if key in ("lower", "upper"):
                continue
            data[section][key] = draw(extremes(check, data[section].get(key)))
    lo = draw(st.lists(st.sampled_from([-100.0, -3.0, -1e-300]), min_size=7, max_size=7))
    hi = draw(st.lists(st.sampled_from([100.0, 3.0, 0.0]), min_size=7, max_size=7))
    data["domain"]["lower"], data["domain"]["upper"] = lo, hi
    data["climber"]["halvings"] = min(data["climber"]["halvings"], 12)  # 40 costs time, not coverage
    return climber_from_dict(data)


def _finite(a) -> bool:
    return bool(np.all(np.isfinite(a)))


# --- the estimators' kernels ----------------------------------------------------------------

@FAST
@given(config=climber_configs(), stream=streams(zero_dt=True), side=st.sampled_from(GEOMETRIES))
def test_the_climbers_kernel_is_total(config, stream, side):
    """run_frames: any schema config, extreme readings and steps, repeated times in a batch."""
    t, z, g = stream
    est = Estimator(config, side).run(t, z, g if config.uses_gyro else None)
    assert est.shape == (len(t), 7) and _finite(est)


@FAST
@given(config=kalman_configs(), stream=streams(), side=st.sampled_from(GEOMETRIES))
def test_the_kalman_filter_is_total(config, stream, side):
    """run_filter (with the bank, fits and read-out the config asks for): finite angles."""
    t, z, g = stream
    k = KalmanEstimator(config, side)
    est = k.run(t, z, g)
    assert est.shape == (len(t), 7) and _finite(est) and k.repairs >= 0


@pytest.mark.parametrize("case", ["dt x10", "nanoseconds", "offset_prior", "axis_prior", "axis_dynamics",
                                  "offset_dynamics", "reading 1e150"])
def test_the_reported_cases_give_finite_angles(case):
    """The issue's cases under runs/kalman/fast-bank-tuned.toml: ZeroDivisionError and
    LinAlgError before."""
    from evo.fitness.scenario import ScenarioSpec
    sc = ScenarioSpec(seed=3, regime="fast", duration=2.0).simulate()
    t, z = sc.frames.t, sc.frames.observed.copy()
    config = load_config(ROOT / "runs/kalman/fast-bank-tuned.toml")
    tiny = {"offset_prior": 1e-20, "axis_prior": 1e-20, "axis_dynamics": 1e-308, "offset_dynamics": 1e-308}
    if case == "dt x10":
        t = 10.0 * t
    elif case == "nanoseconds":
        t = 1.7e18 + 1e9 * t
    elif case == "reading 1e150":
        z[20] = 1e150
    else:
        config = replace(config, **{case: tiny[case]}, fit_offsets=True, fit_axes=True)
    assert _finite(KalmanEstimator(config, sc.geometry).run(t, z))


def test_repeated_times_are_refused_at_the_kalman_input():
    """dt = 0 is refused, not filtered: batch and stream."""
    z = _base().frames.observed[:3]
    with pytest.raises(ValueError, match="increase"):
        KalmanEstimator(KalmanConfig()).run(np.array([0.0, 0.03, 0.03]), z)
    k = KalmanEstimator(KalmanConfig())
    k.step(0.0, z[0])
    with pytest.raises(ValueError, match="increase"):
        k.step(0.0, z[1])


# --- the Kalman filter's parts -------------------------------------------------------------

@FAST
@given(n=st.integers(1, 6), data=st.data())
def test_the_covariance_repair_always_ends_positive_definite(n, data):
    """make_pd: any finite matrix, of any magnitude, ends with a finite factor; cholesky
    accepts only finite factors; a solve after it raises nothing."""
    a = np.array(data.draw(st.lists(magnitudes(), min_size=n * n, max_size=n * n))).reshape(n, n)
    lo = np.zeros((n, n))
    if cholesky(a, lo):
        assert _finite(lo) and np.all(np.diag(lo) > 0)
    p = a.copy()
    make_pd(p, lo, 1e-12)
    assert cholesky(p, lo) and _finite(lo) and np.all(np.diag(lo) > 0)
    b = np.array(data.draw(st.lists(magnitudes(-100, 100), min_size=n, max_size=n))).reshape(n, 1)
    chol_solve(lo, b)


@FAST
@given(a=st.lists(magnitudes(), min_size=7, max_size=7), da=st.lists(magnitudes(-100, 100), min_size=7, max_size=7),
       dda=st.lists(magnitudes(-100, 100), min_size=7, max_size=7))
def test_the_sensor_model_is_finite_for_any_angle(a, da, dda):
    """readings, angular_velocities: any angle; rates and accelerations whose squares are floats."""
    out = np.zeros((3, 3))
    readings(np.array(a), np.array(da), np.array(dda), ARM, np.zeros((3, 3, 3)), out)
    assert _finite(out)
    angular_velocities(np.array(a), np.array(da), out)
    assert _finite(out)


@FAST
@given(target=st.lists(magnitudes(), min_size=9, max_size=9), u=st.lists(st.floats(0, 1), min_size=7, max_size=7))
def test_the_banks_static_solve_stays_in_the_limits(target, u):
    """static_solve: any target readings; the pose stays finite and within the limits."""
    a = LOWER + (UPPER - LOWER) * np.array(u)
    misfit = bank.static_solve(np.array(target).reshape(3, 3), a, LOWER, UPPER, ARM, 10)
    assert not math.isnan(misfit) and _finite(a) and np.all((LOWER <= a) & (a <= UPPER))


@FAST
@given(angles=st.lists(magnitudes(), min_size=14, max_size=14),
       sigma=st.sampled_from([5e-324, 1e-300, 1e-3, 0.5, 100.0]))
def test_the_hand_readout_is_finite(angles, sigma):
    """hand_readout: any finite angles, any deviation the schema accepts (> 0)."""
    a = np.array(angles).reshape(2, 7)
    out = np.empty_like(a)
    readout.hand_readout(a, LOWER, UPPER, readout.held_end(DEFAULT_GEOMETRY), sigma, out)
    assert _finite(out)


@FAST
@given(frames=st.lists(st.tuples(st.lists(magnitudes(), min_size=9, max_size=9), steps(True),
                                 st.lists(magnitudes(-300, 1), min_size=9, max_size=9)), min_size=1, max_size=6),
       prior=st.sampled_from([0.0, 1e-300, 1e-20, 1.0, 1e6]),
       dynamics=st.sampled_from([5e-324, 1e-308, 2.0, 1e6]), offset_dynamics=st.sampled_from([0.0, 5e-324, 1e-308, 1e6]),
       state=st.lists(magnitudes(-300, 2), min_size=21, max_size=21))
def test_the_self_calibration_stays_finite(frames, prior, dynamics, offset_dynamics, state):
    """observe / solve_axes / correct / turn_rates / dynamic_part: singular normal equations
    (a prior of 0 or 1e-20 s), underflowing dynamics, extreme readings and intervals: the
    fitted offsets and axes stay finite and so do the corrected readings."""
    f = selfcal.new_state()
    dyn = np.zeros((3, 3))
    selfcal.dynamic_part(np.array(state), 3, ARM, False, dyn)
    assert not np.any(np.isnan(dyn))
    for raw, dt, d in frames:
        raw, d = np.array(raw).reshape(3, 3), np.array(d).reshape(3, 3)
        selfcal.observe(raw, dt, d, True, True, prior * selfcal.OFFSET_INFORMATION, prior * selfcal.AXIS_INFORMATION,
                        dynamics, offset_dynamics, SAT_LOW, SAT_HIGH, f["a"], f["r"], f["b"], f["s"], f["p"], f["q"])
        assert _finite(f["b"]) and _finite(f["p"]) and _finite(f["q"])
        out = np.empty((3, 3))
        selfcal.correct(raw, f["b"], f["q"], SAT_LOW, SAT_HIGH, out)
        assert _finite(out)
        selfcal.turn_rates(raw, f["q"], out)
        assert _finite(out)


def test_the_self_calibration_keeps_its_estimate_when_the_system_is_singular():
    """A prior of 0 and one frame: a rank-one system, refused (LinAlgError before)."""
    f = selfcal.new_state()
    raw = np.array([[0.0, 0.0, 9.8], [0.0, 9.8, 0.0], [9.8, 0.0, 0.0]])
    selfcal.observe(raw, 0.03, np.zeros((3, 3)), True, True, 0.0, 0.0, 2.0, 0.0, SAT_LOW, SAT_HIGH,
                    f["a"], f["r"], f["b"], f["s"], f["p"], f["q"])
    assert np.array_equal(f["b"], np.zeros((3, 3))) and np.array_equal(f["p"], np.zeros(4))


# --- the search's CMA-ES margin -------------------------------------------------------------

def _margin_before(mean, std, bins, alpha):
    """apply_margin as it was before issue 26 (it failed for a mean below 0)."""
    from scipy.special import ndtri
    out = mean.copy()
    if alpha <= 0:
        return out
    z = float(ndtri(1.0 - alpha))
    for i in np.flatnonzero(bins > 1):
        k = bins[i]
        j = min(math.floor(out[i] * k), int(k) - 1)
        edges = [e for e in (j / k, (j + 1) / k) if 0.0 < e < 1.0]
        edge = min(edges, key=lambda e: abs(e - out[i]))
        reach = z * std[i]
        if abs(out[i] - edge) > reach:
            out[i] = edge + math.copysign(reach, out[i] - edge)
    return out


def test_the_margin_takes_the_mean_a_niche_run_reached():
    """tests/test_niche.py's raced run: a 2-bin gene's mean at -6.9e-18 (ValueError before)."""
    mean, std, bins = np.array([-6.9388939e-18, 0.3]), np.array([0.1845, 0.1845]), np.array([2.0, 0.0])
    out = apply_margin(mean, std, bins, 0.005813953488372093)
    assert 0.0 <= out[0] < 0.5 and out[1] == 0.3


@settings(max_examples=300, deadline=None, derandomize=True, database=None)
@given(data=st.data(), dim=st.integers(1, 6), alpha=st.sampled_from([0.0, 1e-12, 0.0058, 0.2, 0.5]))
def test_the_margin_is_total_and_unchanged_inside_the_cube(data, dim, alpha):
    """apply_margin: any mean (far outside [0, 1], ±inf, NaN) gives no exception; a mean
    outside moves at most to its nearest inner edge; inside the cube, bits as before."""
    inside = data.draw(st.booleans())
    values = st.floats(0.0, 1.0) if inside else st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                                                        st.floats(-1e-15, 1e-15), st.floats(1 - 1e-15, 1 + 1e-15))
    mean = np.array(data.draw(st.lists(values, min_size=dim, max_size=dim)))
    std = np.array(data.draw(st.lists(st.one_of(st.just(0.0), st.floats(0.0, 10.0)), min_size=dim, max_size=dim)))
    bins = np.array(data.draw(st.lists(st.sampled_from([0.0, 1.0, 2.0, 3.0, 7.0]), min_size=dim, max_size=dim)))
    out = apply_margin(mean, std, bins, alpha)
    if np.all((mean >= 0.0) & (mean <= 1.0)):
        assert np.array_equal(out, _margin_before(mean, std, bins, alpha))
    for i in range(dim):
        if bins[i] > 1 and math.isfinite(mean[i]):  # between the mean and its nearest inner edge
            k = bins[i]
            j = min(math.floor(min(max(mean[i], 0.0), 1.0) * k), int(k) - 1)
            edge = min([e for e in (j / k, (j + 1) / k) if 0.0 < e < 1.0], key=lambda e: abs(e - mean[i]))
            assert min(mean[i], edge) <= out[i] <= max(mean[i], edge)
        else:  # a numeric gene, a single bin, or a mean with no bin: untouched
            assert out[i] == mean[i] or (math.isnan(out[i]) and math.isnan(mean[i]))


@pytest.mark.parametrize("config", ["runs/all/best_export.toml", "runs/kalman/fast.toml"])
def test_read_only_inputs_compile_no_second_signature_and_give_the_same_bits(config):
    """pandas 3 hands out read-only arrays (a one-row frames file gives read-only readings):
    the kernels take them in the one layout they are compiled for (evo.jit.kernel_array), so
    no first call compiles a second signature (a minute, found by tests/fuzz_formats.py)."""
    from evo.estimator.climber import kernel
    from evo.estimator.kalman import filter as kfilter
    from evo.estimator.registry import estimate_frames
    from evo.fitness.scenario import ScenarioSpec

    sc = ScenarioSpec(seed=2, duration=0.3).simulate()
    cfg = load_config(ROOT / config)
    writable = estimate_frames(cfg, sc.frames, sc.geometry)
    compiled = (len(kernel.run_frames.signatures), len(kfilter.run_filter.signatures))
    for n in (1, len(sc.frames)):
        t, obs = sc.frames.t[:n].copy(), sc.frames.observed[:n].copy()
        t.flags.writeable = obs.flags.writeable = False
        ro = estimate_frames(cfg, replace(sc.frames, t=t, observed=obs), sc.geometry)
        assert np.array_equal(ro, writable[:n])
    assert (len(kernel.run_frames.signatures), len(kfilter.run_filter.signatures)) == compiled


def test_a_kalman_float_given_as_an_integer_is_read_as_the_float():
    """TOML's ``candidate_prior = 0`` is the float 0.0: an int would make numba compile the
    filter a second time (10 s idle, past the fuzzer's 20-s case limit under load)."""
    import tomllib
    from pathlib import Path

    from evo.estimator.registry import config_from_dict

    data = tomllib.loads((Path(__file__).resolve().parents[1] / "runs/kalman/fast-bank-tuned.toml").read_text())
    data["kalman"]["candidate_prior"] = 0
    data["kalman"]["offset_prior"] = 1
    cfg = config_from_dict(data, "cfg.toml")
    assert type(cfg.candidate_prior) is float and type(cfg.offset_prior) is float
    assert type(cfg.hypotheses) is int  # integer fields stay integers
    data["kalman"]["candidate_prior"] = True
    with pytest.raises(Exception, match="candidate_prior"):
        config_from_dict(data, "cfg.toml")
