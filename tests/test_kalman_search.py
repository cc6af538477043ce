"""The kalman family behind the estimator protocol (issue 11 item 3): its deviations are
genes, `evo evolve --estimator kalman` runs and resumes like every run, exports name the
family and load in every command that takes --config, and a config or space of the wrong
family is one clear line (evo/estimator/kalman/space.py, evo/estimator/registry.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from evo.cli import main
from evo.errors import ConfigError
from evo.estimator import estimate, load_config
from evo.estimator.kalman import KalmanConfig
from evo.estimator.kalman.space import KalmanSpace
from evo.fitness.scenario import ScenarioSpec

ROOT = Path(__file__).resolve().parents[1]


def test_the_codec_round_trips_the_committed_configs():
    space = KalmanSpace()
    for regime in ("fast", "medium", "slow"):
        cfg = load_config(ROOT / "runs" / "kalman" / f"{regime}.toml")
        assert space.decode(space.encode(cfg)) == cfg.without_provenance()
    u = np.random.default_rng(0).random((20, space.genes.dim))
    for g in space.genes.from_unit(u):
        assert isinstance(space.decode(g), KalmanConfig)


def test_a_config_of_another_family_is_refused_by_the_space():
    with pytest.raises(ConfigError, match="encodes kalman configs"):
        KalmanSpace().encode(load_config(ROOT / "runs" / "all" / "best_export.toml"))


def test_evolve_export_and_estimate_with_the_kalman_family(tmp_path, capsys):
    args = ["evolve", "--name", "k", "--estimator", "kalman", "--regime", "fast", "--generations", "2",
            "--population", "4", "--scenarios-count", "1", "--scenario-duration", "2", "--runs-dir", str(tmp_path),
            "--n-jobs", "1", "--quiet"]
    assert main(args) == 0
    assert 'estimator = "kalman"' in (tmp_path / "k" / "settings.toml").read_text()
    out = tmp_path / "k.toml"
    assert main(["export", str(tmp_path / "k"), "-o", str(out)]) == 0
    cfg = load_config(out)
    assert isinstance(cfg, KalmanConfig) and dict(cfg.provenance)["family"] == "kalman"
    assert 'family = "kalman"' in out.read_text()
    sc = ScenarioSpec(seed=3, duration=2.0).simulate()
    assert np.all(np.isfinite(estimate(cfg, sc)))
    frames = tmp_path / "f.csv"
    assert main(["simulate", "--duration", "2", "-o", str(frames)]) == 0
    assert main(["estimate", str(frames), "--config", str(out), "-o", str(tmp_path / "e.csv")]) == 0
    capsys.readouterr()
    # a climber space handed to a kalman run is refused naming the file and both families
    space = tmp_path / "climber-space.toml"
    space.write_text((ROOT / "tests" / "fixtures" / "runs" / "space.toml").read_text())
    assert main([*args[:2], "k2", *args[3:], "--space", str(space)]) == 2
    err = capsys.readouterr().err
    assert str(space) in err and "'climber'" in err and "'kalman'" in err
