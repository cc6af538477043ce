"""docs/api.md's examples run as written (issue 25 item 4): the Python API's documentation
is its test."""

from __future__ import annotations

import doctest
from pathlib import Path

import pytest

from evo import api
from evo.errors import EvoError

DOC = Path(__file__).resolve().parents[1] / "docs" / "api.md"


def test_the_api_page_runs_as_written(tmp_path):
    result = doctest.testfile(str(DOC), module_relative=False, globs={"tmp": tmp_path},
                              optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 20
    assert result.failed == 0


def test_evolve_takes_a_space_files_path_as_evo_evolve_does(tmp_path):
    from evo.estimator.kalman.space import KalmanSpace
    from evo.search.folder import RunFolder

    (tmp_path / "space.toml").write_text('family = "kalman"\n[ranges]\nprocess_a1 = [5.0, 6.0]\n')
    result = api.evolve("s", runs_dir=tmp_path, estimator="kalman", space=tmp_path / "space.toml", regime="slow",
                        generations=1, population=4, scenarios_count=1, scenario_duration=2.0, n_jobs=1)
    space = RunFolder(result.folder).settings().space
    assert isinstance(space, KalmanSpace)
    assert 5.0 <= result.best_config.process[0] <= 6.0  # the file's range, not the built-in one
    with pytest.raises(EvoError, match="bad.toml: unknown key .bogus."):
        (tmp_path / "bad.toml").write_text('family = "kalman"\nbogus = 1\n')
        api.evolve("t", runs_dir=tmp_path, estimator="kalman", space=str(tmp_path / "bad.toml"), generations=1)
