"""A kalman-bank evolution scaled out on a real dask cluster (issue 27 item 4; docs/cluster.md):
``evo evolve --estimator kalman --space <bank space> --backend dask --scheduler ADDRESS`` on a
``LocalCluster(n_workers=2, processes=True, threads_per_worker=1)`` writes the bytes of the
same run on two loky workers, and still does when one of the cluster's worker processes is
killed in the middle of the run (the scheduler runs its tasks again elsewhere; every task is a
pure function, evo/search/parallel.py); a task the scheduler gives up on stops the run with
one line, and ``--resume`` finishes it with the same bytes."""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path

import pytest

from evo.cli import main
from evo.cli.quickstart import BANK_SPACE
from test_search_fixture import without_time  # tests/ is on the path (conftest)

SAME = ("evaluations.csv", "hall_of_fame.csv", "best.toml")


def _evolve(runs: Path, space: Path, *extra: str) -> list[str]:
    """A tiny run of the quickstart's family: the kalman bank over all three regimes."""
    return ["evolve", "--name", "k", "--estimator", "kalman", "--space", str(space), "--regime", "all",
            "--generations", "2", "--population", "4", "--seed", "2", "--scenarios-count", "1",
            "--scenario-duration", "2", "--runs-dir", str(runs), "--quiet", *extra]


def _assert_same_run(a: Path, b: Path) -> None:
    for f in SAME:
        assert (a / f).read_bytes() == (b / f).read_bytes(), f
    assert without_time(a / "history.csv") == without_time(b / "history.csv")


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  dashboard_address=None) as c:
        yield c


@pytest.fixture(scope="module")
def loky_run(tmp_path_factory):
    """The reference: the same run on two loky workers."""
    root = tmp_path_factory.mktemp("loky")
    space = root / "space.toml"
    space.write_text(BANK_SPACE)
    assert main(_evolve(root, space, "--n-jobs", "2")) == 0
    return root / "k", space


def test_a_kalman_bank_run_on_a_dask_cluster_is_byte_identical_to_loky(tmp_path, cluster, loky_run):
    ref, space = loky_run
    assert main(_evolve(tmp_path, space, "--backend", "dask", "--scheduler", cluster.scheduler_address)) == 0
    _assert_same_run(tmp_path / "k", ref)
    assert "kalman" in (tmp_path / "k" / "best.toml").read_text()


def test_a_worker_killed_mid_run_changes_no_byte(tmp_path, cluster, loky_run):
    """The worker process running a task exits (os._exit, as a machine that drops out): its
    nanny starts a new one, the scheduler gives the lost task to a live worker, and the run
    finishes with the same bytes."""
    ref, space = loky_run
    killed: list[str] = []
    killer = threading.Thread(target=_kill_a_busy_worker, args=(cluster.scheduler_address, killed), daemon=True)
    killer.start()
    assert main(_evolve(tmp_path, space, "--backend", "dask", "--scheduler", cluster.scheduler_address)) == 0
    killer.join(timeout=60)
    assert killed, "no worker was killed during the run"
    _assert_same_run(tmp_path / "k", ref)


def _kill_a_busy_worker(address: str, killed: list[str], after: Path | None = None) -> None:
    """Exit the first worker seen running a task (within 60 s; once ``after`` exists, if given)."""
    from distributed import Client

    with Client(address, timeout="20s") as client:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if after is not None and not after.exists():
                time.sleep(0.02)
                continue
            busy = [w for w, tasks in client.processing().items() if tasks]
            if busy:
                try:
                    client.run(os._exit, 1, workers=[busy[0]])
                except Exception:  # the worker dies before it can answer
                    pass
                killed.append(busy[0])
                return
            time.sleep(0.02)


def test_a_task_the_cluster_gives_up_on_is_one_line_and_the_run_resumes_exactly(tmp_path, loky_run, capsys):
    """With ``allowed-failures = 0`` a worker's death fails its task (KilledWorker): evolve,
    killed after its first checkpoint, stops with one line (not a hang, as joblib's dask
    backend would), and ``--resume`` on the same cluster finishes the run with loky's bytes."""
    import dask
    from distributed import LocalCluster

    ref, space = loky_run
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), \
            LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None) as strict:
        killed: list[str] = []
        after_first = tmp_path / "k" / "checkpoint.json"   # a run that fails before it leaves no folder
        killer = threading.Thread(target=_kill_a_busy_worker, args=(strict.scheduler_address, killed, after_first),
                                  daemon=True)
        killer.start()
        assert main(_evolve(tmp_path, space, "--backend", "dask", "--scheduler", strict.scheduler_address)) == 2
        killer.join(timeout=60)
        assert killed
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("evo evolve: error: ") and "gave up" in err[0], err
        assert main(["evolve", "--resume", str(tmp_path / "k"), "--backend", "dask",
                     "--scheduler", strict.scheduler_address, "--quiet"]) == 0
    _assert_same_run(tmp_path / "k", ref)


def test_a_cluster_running_other_evo_code_is_refused_in_one_line(cluster):
    """The scheduler path checks every worker's digest of the evo sources (and numpy, numba)
    against the parent's: equal on this machine, and a mismatch names a worker."""
    from distributed import Client

    from evo.errors import ConfigError
    from evo.search.parallel import check_workers, code_digest

    with Client(cluster.scheduler_address, timeout="20s") as client:
        check_workers(client, code_digest())  # the same install: accepted
        with pytest.raises(ConfigError, match=r"dask worker tcp://\S+ \(and 1 more\) runs other evo code"):
            check_workers(client, "0123456789abcdef")
