"""Packaging (issue 25 item 8): ``python -m build`` makes a wheel that installs in a fresh venv
and runs ``evo presets``, ``evo live --virtual …`` and ``evo quickstart`` from outside the
repository, with the presets and the motion-capture clips it ships as package data.

Slow (a build with pip's isolation fetches setuptools; a short quickstart): ``-m slow``. The
fresh venv gets no copy of the dependencies: a ``.pth`` line puts this interpreter's
site-packages on its path (a path line's own ``.pth`` files are not run, so an editable evo
installed here stays out of it), and the test checks that ``evo`` is imported from the wheel.
"""

from __future__ import annotations

import os
import shutil
import site
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow


def _source_copy(dest: Path) -> Path:
    """What a clone holds for the build (so the build's own folders never land in the checkout)."""
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, dest / name)
    shutil.copytree(ROOT / "evo", dest / "evo", ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    return dest


def _run(cmd: list[str], cwd: Path, env: dict[str, str], timeout: float) -> subprocess.CompletedProcess:
    out = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert out.returncode == 0, f"{' '.join(cmd)} exited {out.returncode}:\n{out.stdout[-3000:]}\n{out.stderr[-3000:]}"
    return out


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> tuple[Path, dict[str, str]]:
    """A fresh venv with the built wheel installed, and an environment without the repository on it."""
    pytest.importorskip("build")
    base = tmp_path_factory.mktemp("wheel")
    (base / "src").mkdir()
    src = _source_copy(base / "src")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    _run([sys.executable, "-m", "build", "--wheel", "--outdir", str(base / "dist"), str(src)], base, env, 600)
    wheels = sorted((base / "dist").glob("evo-*.whl"))
    assert len(wheels) == 1, wheels
    names = subprocess.run([sys.executable, "-m", "zipfile", "-l", str(wheels[0])], capture_output=True,
                           text=True, check=True).stdout
    assert "evo/presets/index.toml" in names and ".bvh" in names  # the package data is in the wheel

    target = base / "venv"
    venv.EnvBuilder(with_pip=True).create(target)
    py = target / ("Scripts" if os.name == "nt" else "bin") / "python"
    purelib = Path(subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                                  capture_output=True, text=True, check=True).stdout.strip())
    ours = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"], *site.getsitepackages()}
    (purelib / "zz_test_dependencies.pth").write_text("\n".join(sorted(ours)) + "\n")
    _run([str(py), "-m", "pip", "install", "--quiet", "--no-deps", "--no-index", str(wheels[0])], base, env, 300)
    return target, env


def _evo(venv_dir: Path) -> str:
    return str(venv_dir / ("Scripts" if os.name == "nt" else "bin") / "evo")


def test_the_wheel_is_what_the_fresh_venv_imports(installed, tmp_path):
    target, env = installed
    py = target / ("Scripts" if os.name == "nt" else "bin") / "python"
    where = _run([str(py), "-c", "import evo, evo.presets; print(evo.__file__)"], tmp_path, env, 60).stdout.strip()
    assert Path(where).resolve().is_relative_to(target.resolve()), where
    assert not Path(where).resolve().is_relative_to(ROOT)


def test_the_installed_wheel_lists_its_presets_and_runs_live_outside_the_repository(installed, tmp_path):
    target, env = installed
    listed = _run([_evo(target), "presets"], tmp_path, env, 120).stdout
    for name in ("real-motion", "gyro", "mixed", "slow", "climber", "thesis"):
        assert name in listed
    live = _run([_evo(target), "live", "--config", "real-motion", "--virtual", "sim:slow:3", "--duration", "2",
                 "--sim-clock", "--print-every", "1"], tmp_path, env, 300)
    assert "latency from tick to estimate" in live.stdout
    assert not (tmp_path / "runs").exists()  # a preset needs no runs/ folder


def test_the_installed_wheel_runs_a_short_quickstart_outside_the_repository(installed, tmp_path):
    target, env = installed
    _run([_evo(target), "quickstart", "--generations", "2", "--population", "4", "--duration", "3"],
         tmp_path, env, 900)
    tuned = tmp_path / "out" / "quickstart" / "tuned.toml"
    assert 'family = "kalman"' in tuned.read_text()
    report = (tmp_path / "out" / "quickstart" / "report" / "report.md").read_text()
    assert any(line.startswith("| run ") and "| evolved " in line for line in report.splitlines())
