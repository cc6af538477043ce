"""The fuzz suite of every reader (docs/reliability.md "Fuzzing").

Two harnesses: tests/fuzzing.py changes a few bytes or lines of a valid file;
tests/fuzz_formats.py parses it into its structure, mutates that (types, depth, NaN/inf,
huge and tiny numbers and times, lengths, duplicate keys and columns, links, FIFOs and
folders, re-signed checkpoints), runs every estimator family on what is accepted and checks
that what is accepted reads as what it says. A case fails with a traceback, a hang, a
message that is not one line naming the file, an accepted file read as something else, an
estimator's NaN or traceback, or a changed input.

Every failure fails its test: the classes other parts of issue 26 owned
(:data:`fuzz_formats.KNOWN`, now empty) are fixed, and one that comes back is a regression.
The default run is bounded (a few dozen cases per reader); the slow one is larger;
``python bench/fuzz.py --count 100000`` is the long run.
"""

from __future__ import annotations

import hashlib
import json
import re
import time
from pathlib import Path

import numpy as np
import pytest

import fuzz_formats as ff  # tests/ is on the path (conftest)
from fuzzing import Tally, fuzz, mutate, readers

READERS = {r.name: r for r in readers()}
STRUCTURED = {r.name: r for r in ff.readers()}

def verdict(tally: ff.Tally) -> None:
    """Fail on any failure, naming the first few."""
    assert not tally.failures, "\n".join(str(f) for f in tally.failures[:5])


# --- the structure-aware fuzzer --------------------------------------------------------------

@pytest.mark.parametrize("name", sorted(STRUCTURED))
def test_structured_mutations_are_refused_in_one_line_or_read_as_they_say(tmp_path, name):
    tally = ff.Tally()
    with ff.memory_limit():
        ff.fuzz(STRUCTURED[name], tmp_path, 25, seed=26, tally=tally, quick=True)
    assert tally.refused > 0 and tally.accepted > 0  # the mutations reach both sides of the checks
    verdict(tally)


@pytest.mark.parametrize("name", sorted(STRUCTURED))
def test_a_folder_fifo_link_or_empty_file_in_place_of_the_input(tmp_path, name):
    tally = ff.Tally()
    with ff.memory_limit():
        ff.fuzz_file_kinds(STRUCTURED[name], tmp_path, tally, timeout=5.0)
    assert tally.cases >= len(ff.QUICK_FILE_KINDS)
    verdict(tally)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(STRUCTURED))
def test_many_structured_mutations(tmp_path, name):
    tally = ff.Tally()
    with ff.memory_limit():
        ff.fuzz(STRUCTURED[name], tmp_path, 600, seed=2026, tally=tally)
    verdict(tally)


def test_estimators_run_on_what_is_accepted(tmp_path):
    """Accepted frames, sessions and configs reach every family (the count is of runs that gave
    finite angles)."""
    for name in ("frames_parquet", "session_gyro", "config_kalman"):
        tally = ff.Tally()
        with ff.memory_limit():
            ff.fuzz(STRUCTURED[name], tmp_path, 6, seed=1, tally=tally, quick=True)
        assert tally.estimated >= tally.accepted > 0, (name, tally.estimated, tally.accepted)


# --- the harness itself: it finds what it claims to find -----------------------------------

def test_the_emitters_write_what_the_parsers_read():
    import tomllib

    for path in ("runs/all/best_export.toml", "runs/kalman-gyro/kalman-gyro.toml", "tests/fixtures/runs/space.toml",
                 "tests/fixtures/runs/v2-ga-fast/settings.toml"):
        data = tomllib.loads((ff.ROOT / path).read_text())
        assert tomllib.loads(ff.to_toml(data)) == data, path
    blob = (ff.FIXTURES / "v2-ga-fast" / "checkpoint.json").read_bytes().partition(b"\n")[2]
    assert json.loads(ff.to_json(json.loads(blob))) == json.loads(blob)
    assert tomllib.loads(ff.to_toml({"a": ff.Dup((("x", 1), ("y", 2)))})) == {"a": {"x": 1, "y": 2}}
    with pytest.raises(tomllib.TOMLDecodeError):
        tomllib.loads(ff.to_toml({"a": ff.Dup((("x", 1), ("x", 2)))}))
    assert ff.to_json([float("nan"), float("inf"), -0.0, ff.Raw("9" * 5000)]).startswith("[NaN, Infinity, -0.0, 999")
    deep = ff.deep(100_000, "array").text
    assert len(deep) == 200_001 and deep[:3] == "[[[" and deep[-3:] == "]]]"


def test_a_resigned_checkpoint_passes_evos_checksum(tmp_path):
    """The mutation reaches the body: evo's reader accepts the signature and returns the edit."""
    import shutil

    from evo.search.folder import RunFolder

    run = tmp_path / "run"
    shutil.copytree(ff.FIXTURES / "v2-ga-fast", run)
    payload = json.loads((run / "checkpoint.json").read_bytes().partition(b"\n")[2])
    payload["loop"]["best_so_far"] = float("nan")
    (run / "checkpoint.json").write_bytes(ff._resign(ff.to_json(payload)))
    read = RunFolder(run).read_checkpoint()
    assert np.isnan(read["loop"]["best_so_far"]) and read["generation"] == payload["generation"]
    body = (run / "checkpoint.json").read_bytes().partition(b"\n")[2]
    assert hashlib.sha256(body).hexdigest() in (run / "checkpoint.json").read_text().splitlines()[0]


def test_structural_mutations_are_seeded_and_cover_their_kinds():
    data = {"a": 1.5, "b": [1, 2, 3], "t": {"x": 2, "s": "text"}}
    one = [ff.mutate_tree(data, np.random.default_rng(3), "toml") for _ in range(2)]
    assert one[0] == one[1] and data == {"a": 1.5, "b": [1, 2, 3], "t": {"x": 2, "s": "text"}}
    names = {ff.mutate_tree(data, np.random.default_rng(s), "json")[1].split(" ")[0] for s in range(300)}
    assert {"number", "type", "depth", "removed", "unknown", "duplicate", "length", "scaled"} <= names


def _toy(read, check=lambda d, f, v: 0) -> ff.Reader:
    def setup(d: Path) -> Path:
        (d / "x.txt").write_text("1\n")
        return d / "x.txt"
    return ff.Reader("toy", setup, read, check, lambda b, t, c, rng: ff.Case("m", lambda base: None))


@pytest.mark.parametrize("read, check, kind", [
    (lambda d, f: {}["key"], lambda d, f, v: 0, "traceback"),
    (lambda d, f: time.sleep(5), lambda d, f, v: 0, "hang"),
    (lambda d, f: f.write_text("2\n"), lambda d, f, v: 0, "changed"),
    (lambda d, f: 1, lambda d, f, v: (_ for _ in ()).throw(ff.Wrong("toy: read as 2")), "wrong"),
    (lambda d, f: (_ for _ in ()).throw(ff.EvoError("two\nlines")), lambda d, f, v: 0, "message"),
    (lambda d, f: (_ for _ in ()).throw(ff.EvoError("some other thing is bad")), lambda d, f, v: 0, "message"),
])
def test_the_harness_counts_each_failure_class(tmp_path, read, check, kind):
    tally = ff.Tally()
    reader = _toy(read, check)
    (tmp_path / "toy").mkdir()
    target = reader.setup(tmp_path / "toy")
    ff.run_case(reader, tmp_path / "toy", target, ff.Case("m", lambda b: None), tally, timeout=0.5)
    assert [f.kind for f in tally.failures] == [kind]


def test_the_harness_passes_a_one_line_refusal_and_a_clean_acceptance(tmp_path):
    tally = ff.Tally()
    (tmp_path / "toy").mkdir()
    ok = _toy(lambda d, f: (_ for _ in ()).throw(ff.EvoError(f"{f}: bad")))
    ff.run_case(ok, tmp_path / "toy", ok.setup(tmp_path / "toy"), ff.Case("m", lambda b: None), tally, 1.0)
    fine = _toy(lambda d, f: 1)
    ff.run_case(fine, tmp_path / "toy", fine.setup(tmp_path / "toy"), ff.Case("m", lambda b: None), tally, 1.0)
    assert tally.failures == [] and (tally.refused, tally.accepted) == (1, 1)


def test_no_failure_class_is_excused():
    """Issue 26's classes are fixed: a failure of any of them, an estimator's NaN or an
    input changed, fails the suite (KNOWN is empty)."""
    for f in (ff.Failure("config", "m", "nonfinite", "accepted: non-finite angles", ""),
              ff.Failure("config", "m", "traceback", "RecursionError in tomlfile.py:read_toml", ""),
              ff.Failure("hall_of_fame", "m", "traceback", "MemoryError in search/folder.py:read_csv", ""),
              ff.Failure("align", "m", "message", "not one line naming the file", "")):
        assert ff.owner(f) is None


# --- the byte-level harness ------------------------------------------------------------------

@pytest.mark.parametrize("name", sorted(READERS))
def test_mutated_files_give_one_line_or_are_accepted(tmp_path, name):
    tally = Tally()
    fuzz(READERS[name], tmp_path, 30, seed=7, tally=tally)
    assert tally.failures == [], "\n".join(tally.failures[:3])
    assert tally.refused > 0  # the mutations do reach the reader's checks


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(READERS))
def test_many_mutated_files(tmp_path, name):
    tally = Tally()
    fuzz(READERS[name], tmp_path, 1500, seed=11, tally=tally)
    assert tally.failures == [], "\n".join(tally.failures[:3])


def test_mutations_are_seeded_and_change_the_file():
    data = b"a = 1.5\nb = [1, 2, 3]\n[t]\nx = 2\n"
    one = [mutate(data, np.random.default_rng(3)) for _ in range(2)]
    assert one[0] == one[1]
    changed = sum(mutate(data, np.random.default_rng(s)) != data for s in range(200))
    assert changed > 180


# --- classes of no owner the fuzzer found, fixed here -----------------------------------------

@pytest.mark.parametrize("factor", ["1e300", "1e-300"])
def test_a_clip_whose_values_overflow_the_kinematics_is_one_line(tmp_path, factor):
    """Finite channel values too large for the arithmetic (a LinAlgError in the arm fit before)."""
    from evo.errors import EvoError
    from evo.mocap import scenario as mocap

    clip = ff._bvh_setup(tmp_path)
    case = None
    rng = np.random.default_rng(0)
    while case is None or case.mutation != f"values x{factor}":  # the fuzzer's own mutation
        case = ff._bvh_mutate(tmp_path, clip, clip.read_bytes(), rng)
    case.write(tmp_path)
    mocap.fitted_clip.cache_clear()
    mocap.angle_splines.cache_clear()
    try:
        sc = mocap.MocapSpec(clip=str(clip)).simulate()
    except EvoError as exc:
        assert "\n" not in str(exc) and clip.name in str(exc)
    else:
        assert np.all(np.isfinite(sc.frames.observed))


def test_a_clip_with_a_huge_offset_is_one_line(tmp_path):
    """An OFFSET of 1e308 anywhere in the arm leaves the hand without a frame (a rotation's
    ValueError in the arm fit before)."""
    from evo.errors import EvoError
    from evo.mocap import scenario as mocap

    clip = ff._bvh_setup(tmp_path)
    lines = clip.read_text().splitlines()
    offsets = [i for i, x in enumerate(lines) if x.strip().startswith("OFFSET")]
    refused = 0
    for k in offsets:
        words = lines[k].split()
        clip.write_text("\n".join([*lines[:k], " ".join([words[0], "1e308", *words[2:]]), *lines[k + 1:]]) + "\n")
        mocap.fitted_clip.cache_clear()
        mocap.angle_splines.cache_clear()
        try:
            sc = mocap.MocapSpec(clip=str(clip)).simulate()
        except EvoError as exc:
            assert "\n" not in str(exc) and clip.name in str(exc)
            refused += 1
        else:
            assert np.all(np.isfinite(sc.frames.observed))
    assert refused > 0
