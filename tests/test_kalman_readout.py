"""The read-out of the hand's turn about the vertical (evo.estimator.kalman.readout; issue 11):
it moves the wrist's angles only along the direction the readings leave free, stays within
the limits, reads out the filter's own angles when its belief is sharp, and, where a filter's
error lies along that direction, brings the held object's end nearer on average. It is per
frame (stream = batch, causal), mirrors with the arm, and its key is validated and written
only when on. What it buys on the held-out sets is measured in docs/model.md "Reading out the
hand's turn"."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from evo.arm.geometry import DEFAULT_GEOMETRY
from evo.arm.kinematics import end_points, sensor_readings
from evo.errors import ConfigError
from evo.estimator.kalman import KalmanConfig, KalmanEstimator, dumps_kalman_config, load_kalman_config
from evo.estimator.kalman.readout import hand_readout, held_end
from evo.fitness.scenario import NoiseSpec, ScenarioSpec
from kalman_helpers import left_and_mirrored_right  # tests/ is on the path (conftest)

LOWER, UPPER = np.array(DEFAULT_GEOMETRY.limits.lower), np.array(DEFAULT_GEOMETRY.limits.upper)
END = held_end(DEFAULT_GEOMETRY)
READOUT = replace(KalmanConfig(), hand_readout=0.6)


def poses(n: int, seed: int) -> np.ndarray:
    return LOWER + (UPPER - LOWER) * np.random.default_rng(seed).random((n, 7))


def read_out(angles: np.ndarray, sigma: float) -> np.ndarray:
    out = np.empty_like(angles)
    hand_readout(np.ascontiguousarray(angles), LOWER, UPPER, END, sigma, out)
    return out


def static(angles: np.ndarray) -> np.ndarray:
    z = np.zeros_like(angles)
    return sensor_readings(angles, z, z, DEFAULT_GEOMETRY)


def turned(angles: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """The poses with the wrist turned by phi about the vertical as the forearm sees it: the
    hand's reading at rest stays, so this is the filter's error along the free direction."""
    from evo.arm import rotations as rot
    a = angles
    r12 = (rot.matrix("y", a[:, 0]) @ rot.matrix("x", a[:, 1]) @ rot.matrix("y", a[:, 2] - a[:, 0])
           @ rot.matrix("z", a[:, 3]))
    j3 = rot.matrix("y", a[:, 4]) @ rot.matrix("z", a[:, 5]) @ rot.matrix("x", a[:, 6])
    u = r12[:, 2, :]
    c, s = np.cos(phi)[:, None, None], np.sin(phi)[:, None, None]
    k = np.zeros((len(a), 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -u[:, 2], u[:, 1], -u[:, 0]
    k = k - k.transpose(0, 2, 1)
    r = (np.eye(3) + s * k + (1 - c) * (k @ k)) @ j3
    out = a.copy()
    out[:, 4] = np.arctan2(-r[:, 2, 0], r[:, 0, 0])
    out[:, 5] = -np.arcsin(np.clip(r[:, 1, 0], -1.0, 1.0))
    out[:, 6] = -np.arctan2(-r[:, 1, 2], r[:, 1, 1])
    return out


def test_the_readout_moves_only_the_wrist_along_the_free_direction_within_the_limits():
    a = poses(400, 1)
    out = read_out(a, 3.0)
    assert np.array_equal(out[:, :4], a[:, :4])
    assert np.all((out >= LOWER - 1e-12) & (out <= UPPER + 1e-12))
    assert np.abs(out[:, 4:] - a[:, 4:]).max() > 0.3  # it does move them
    assert np.allclose(static(out), static(a), atol=1e-9)  # every reading at rest unchanged


def test_a_sharp_belief_reads_out_the_filters_own_angles():
    a = poses(200, 2)
    assert np.allclose(read_out(a, 1e-3), a, atol=1e-9)


def test_where_the_error_lies_along_the_free_direction_the_readout_brings_the_end_nearer():
    truth = poses(4000, 3)
    est = turned(truth, np.random.default_rng(4).normal(0.0, 0.6, len(truth)))
    inside = np.all((est >= LOWER) & (est <= UPPER), axis=1)
    truth, est = truth[inside], est[inside]
    assert np.allclose(static(est), static(truth), atol=1e-9)

    def tip_error(a: np.ndarray) -> float:
        return float(np.linalg.norm(end_points(a, DEFAULT_GEOMETRY)[:, 2] - end_points(truth, DEFAULT_GEOMETRY)[:, 2],
                                    axis=1).mean())
    before, after = tip_error(est), tip_error(read_out(est, 0.6))
    assert after < 0.95 * before


@pytest.fixture(scope="module")
def slow():
    spec = ScenarioSpec(seed=22, regime="slow", duration=20.0, jitter=0.1,
                        noise=NoiseSpec(idle_noise=1.0, zero_offset=2.0, mount_tilt=0.03))
    return spec.simulate()


@pytest.mark.parametrize("config", [READOUT, replace(READOUT, hypotheses=3, spawn_every=20, fit_offsets=True)],
                         ids=["one", "bank-fits"])
def test_the_readout_streams_to_the_bits_of_a_batch_is_causal_and_leaves_the_filter_alone(slow, config):
    t, obs = slow.frames.t[:150], slow.frames.observed[:150]
    k = KalmanEstimator(config, slow.geometry)
    batch = k.run(t, obs)
    k.reset()
    assert np.array_equal(np.array([k.step(ti, oi) for ti, oi in zip(t, obs)]), batch)
    changed = obs.copy()
    changed[100:] += 2.0
    assert np.array_equal(k.run(t, changed)[:100], batch[:100])
    plain = KalmanEstimator(replace(config, hand_readout=0.0), slow.geometry).run(t, obs)
    assert np.array_equal(read_out(plain, config.hand_readout), batch)  # the filter's own run, read out


def test_a_right_arm_with_the_readout_is_the_mirrored_left_arm(slow):
    left, right = left_and_mirrored_right(READOUT, slow, 120)
    assert np.allclose(left, right, atol=1e-9)


def test_the_readout_key_is_written_only_when_on_and_validated(tmp_path):
    assert "hand_readout" not in dumps_kalman_config(KalmanConfig())
    path = tmp_path / "readout.toml"
    path.write_text(dumps_kalman_config(READOUT))
    assert load_kalman_config(path) == READOUT
    text = path.read_text()
    for value in ("-0.1", '"wide"', "1000.0"):
        path.write_text(text.replace("hand_readout = 0.6", f"hand_readout = {value}"))
        with pytest.raises(ConfigError, match=r"readout\.toml: .*hand_readout"):
            load_kalman_config(path)


def test_a_readout_space_turns_the_readout_on_and_searches_its_deviation():
    from evo.estimator.kalman.space import READOUT, KalmanSpace
    space = KalmanSpace(bank=True, pull=True, fit=True, readout=True)
    assert space.genes.names[-1] == "hand_readout"
    cfg = space.decode(space.seeds()[0])
    assert cfg.hand_readout == READOUT and cfg.fit_offsets and space.decode(space.encode(cfg)) == cfg
    assert KalmanSpace.from_dict(space.to_dict()) == space
    with pytest.raises(ConfigError, match="gene hand_readout: 0.0 is outside"):  # off is not in the space
        space.encode(replace(cfg, hand_readout=0.0))
    with pytest.raises(ConfigError, match="with the hand's read-out"):
        space.encode(replace(cfg, fit_axes=False))
    with pytest.raises(ConfigError, match="belongs to a kalman space with readout = true"):
        KalmanSpace(ranges=(*KalmanSpace().ranges, ("hand_readout", 0.1, 1.0)))
    with pytest.raises(ConfigError, match=r"s\.toml: readout"):
        KalmanSpace.from_dict({"family": "kalman", "readout": "yes"}, "s.toml")
    assert "readout" not in KalmanSpace(bank=True, pull=True, fit=True).to_dict()
