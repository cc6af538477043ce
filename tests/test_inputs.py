"""Inputs trusted only as far as they are checked (issue 26 item 4): depth and size limits,
sizes checked before allocation, every field's type and range in the one validation
vocabulary, and the bounded pickle reader of ``convert-run --trust``.

Each test hands a reader (or the CLI) a hostile file and asserts the one-line error that
names the file and key, and that nothing else happened (no traceback, no allocation, no
changed file).
"""

from __future__ import annotations

import json
import math
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from evo.cli import main
from evo.errors import ConfigError, EvoError
from evo.limits import MAX_DEPTH, MAX_INT_DIGITS, depth_of, parse_json, parse_toml, read_bytes_bounded
from evo.live.errors import SessionError
from evo.live.session import read_meta, read_session
from evo.mocap.bvh import MAX_JOINT_DEPTH, read_bvh
from evo.mocap.errors import MocapError
from evo.tomlfile import read_toml

ROOT = Path(__file__).resolve().parents[1]
CONFIG = str(ROOT / "runs/handset/thesis_initial.toml")


def one_error_line(capsys, command: str) -> str:
    """The CLI's stderr, which must be exactly one ``evo COMMAND: error:`` line (returned)."""
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith(f"evo {command}: error: "), err
    assert "Traceback" not in err[0] and "np.float64" not in err[0] and "sys.set_int_max_str_digits" not in err[0]
    return err[0]


# --- depth, integer length and size limits -----------------------------------------------------------------


@pytest.mark.parametrize("text", [
    "a = " + "[" * 5000 + "]" * 5000,
    "a = " + "{b = " * 3000 + "1" + "}" * 3000,
    "a" + ".b" * 5000 + " = 1",  # dotted keys nest without recursion in the parser: measured afterwards
    "[" + ".".join(["t"] * 200) + "]\nx = 1",
])
def test_deep_toml_is_one_line_naming_the_file(tmp_path, capsys, text):
    path = tmp_path / "deep.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=rf"^{path}: tables or arrays nested more than {MAX_DEPTH} levels deep$"):
        read_toml(path)
    assert main(["evaluate", "--config", str(path)]) == 2
    assert str(path) in one_error_line(capsys, "evaluate")


def test_a_toml_within_the_depth_limit_reads():
    data = parse_toml("a = " + "[" * (MAX_DEPTH - 1) + "1" + "]" * (MAX_DEPTH - 1), "x.toml")
    assert depth_of(data) == MAX_DEPTH


def test_a_5000_digit_integer_names_the_file_line_and_key(tmp_path, capsys):
    path = tmp_path / "big.toml"
    path.write_text('[climber]\nname = "x"\nhalvings = ' + "7" * 5000 + "\n")
    with pytest.raises(ConfigError) as exc:
        read_toml(path)
    assert str(exc.value) == f"{path}: line 3, key 'halvings': an integer of 5000 digits (at most {MAX_INT_DIGITS})"
    assert main(["evaluate", "--config", str(path)]) == 2
    assert "line 3, key 'halvings'" in one_error_line(capsys, "evaluate")
    # an integer at the limit is an ordinary (wrong) value, refused by the schema in one line
    assert parse_toml("x = " + "7" * MAX_INT_DIGITS, "ok.toml")["x"] > 0


@pytest.mark.parametrize("text, message", [
    ("[" * 100000 + "]" * 100000, "nested more than"),
    ('{"a": {"b": ' + "[" * 70 + "]" * 70 + "}}", "nested more than"),
    ('{"format": 1,\n "n": -' + "9" * 5000 + "}", "line 2, key 'n': an integer of 5000 digits"),
    ('{"format": 1,', "not valid JSON (Expecting property name"),
    ('{"side": "left", "devices": [], "side": "right"}', "key 'side' appears twice in one object"),
])
def test_json_limits(text, message):
    with pytest.raises(SessionError, match=r"^f\.json: .*" + message.replace("(", r"\(")):
        parse_json(text, "f.json", SessionError)


def test_a_file_above_the_size_limit_is_refused_before_it_is_read(tmp_path):
    path = tmp_path / "big.toml"
    path.write_bytes(b"# " + b"x" * 5000 + b"\n")
    with pytest.raises(ConfigError, match=rf"^{path}: 4.89 KiB is more than the 1 KiB a config file may hold$"):
        read_bytes_bounded(path, 1024, "config file")
    assert read_bytes_bounded(path, 10_000, "config file") == path.read_bytes()
    with pytest.raises(ConfigError, match="is a folder"):
        read_bytes_bounded(tmp_path, 1024)


def _bvh(depth: int) -> str:
    head = "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Zrotation Yrotation Xrotation\n"
    body = "".join(f"JOINT j{i}\n{{\n  OFFSET 0 1 0\n  CHANNELS 3 Zrotation Yrotation Xrotation\n" for i in range(depth))
    close = "}\n" * (depth + 1)
    n = 3 * (depth + 1)
    return head + body + close + "MOTION\nFrames: 1\nFrame Time: 0.01\n" + " ".join(["0"] * n) + "\n"


def test_deep_bvh_is_one_line_not_a_recursion_error(tmp_path):
    path = tmp_path / "deep.bvh"
    path.write_text(_bvh(5000))
    with pytest.raises(MocapError, match=rf"^{path}, line \d+: joints nested more than {MAX_JOINT_DEPTH} deep"):
        read_bvh(path)
    path.write_text(_bvh(20))
    assert len(read_bvh(path).joints) == 21


def test_bvh_huge_numbers_are_named_short(tmp_path):
    path = tmp_path / "n.bvh"
    path.write_text(_bvh(1).replace("Frames: 1", "Frames: " + "1" * 5000))
    with pytest.raises(MocapError) as exc:
        read_bvh(path)
    assert "Frames must be an integer" in str(exc.value) and len(str(exc.value)) < 300


# --- sessions --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("rec") / "take"
    assert main(["record", "-o", str(folder), "--virtual", "sim:slow", "--sim-clock", "--duration", "3",
                 "--quiet"]) == 0
    return folder


@pytest.fixture
def session(recorded, tmp_path) -> Path:
    folder = tmp_path / "take"
    shutil.copytree(recorded, folder)
    return folder


def _edit_meta(folder: Path, edit) -> None:
    meta = json.loads((folder / "session.json").read_text())
    edit(meta)
    (folder / "session.json").write_text(json.dumps(meta))


@pytest.mark.parametrize("edit, message", [
    (lambda m: m.update(format=True), "format must be an integer, got True"),
    (lambda m: m.update(format=1.0), "format must be an integer, got 1.0"),
    (lambda m: m["devices"][0]["calibration"].update(zero=[512.7, 512, 512]),
     r"devices[0] (upper): calibration: zero [0] must be an integer, got 512.7"),
    (lambda m: m["devices"][1]["calibration"].update(one_g=["600", 600, 600]),
     "devices[1] (fore): calibration: one_g [0] must be an integer, got '600'"),
    (lambda m: m["devices"][2]["calibration"].update(one_g=[True, 600, 600]),
     "devices[2] (hand): calibration: one_g [0] must be an integer, got True"),
    (lambda m: m["devices"][0]["calibration"].update(zero=[512, 512]),
     "devices[0] (upper): calibration: zero must have 3 values, got 2"),
    (lambda m: m["devices"][0].update(calibration=[1, 2]), "devices[0] (upper): calibration must be a JSON object"),
    (lambda m: m["devices"][0].update(serial=5), "devices[0] (upper): serial must be text, got 5"),
    (lambda m: m["devices"][0].update(led=1.5), "devices[0] (upper): led must be an integer, got 1.5"),
    (lambda m: m["devices"][0].update(led=9), "devices[0] (upper): led must be an integer in [1, 4], got 9"),
    (lambda m: m["devices"][0]["calibration"].update(zero=[512, 512, 2000]),
     "devices[0] (upper): calibration: zero [2] must be an integer in [0, 1023], got 2000"),
    (lambda m: m["devices"][0].update(mount=True), "devices[0] (upper): mount must be one of along, reversed"),
    (lambda m: m.update(side=["left"]), "side must be one of left, right; got ['left']"),
    (lambda m: m.update(host_clock_start=float("nan")), "host_clock_start must be a number, got nan"),
    (lambda m: m.update(runs=5), "key 'runs' must be a list of objects"),
])
def test_session_json_fields_are_checked_naming_the_key(session, capsys, edit, message):
    _edit_meta(session, edit)
    with pytest.raises(SessionError) as exc:
        read_meta(session)
    assert str(exc.value) == f"{session / 'session.json'}: {message}" or \
        str(exc.value).startswith(f"{session / 'session.json'}: {message}")
    assert main(["replay", str(session), "--config", CONFIG, "-o", str(session.parent / "a.csv")]) == 2
    assert message in one_error_line(capsys, "replay")
    assert not (session.parent / "a.csv").exists()


def test_an_integral_session_reads_as_before(session):
    s = read_session(session)
    assert s.side == "left" and len(s.devices) == 3


@pytest.mark.parametrize("flags, what", [
    (["--side", "right"], "side left then right"),
    (["--mounts", "fore=reversed"], "fore mount 'along' then 'reversed'"),
    (["--virtual-seed", "7"], "upper calibration zero"),
])
def test_record_append_refuses_another_side_mount_or_unit(session, capsys, flags, what):
    before = {p.name: p.read_bytes() for p in session.iterdir()}
    assert main(["record", "-o", str(session), "--append", "--virtual", "sim:slow", "--sim-clock", "--duration",
                 "1", "--quiet", *flags]) == 2
    line = one_error_line(capsys, "record")
    assert "--append needs the same side, mounts and units" in line and what in line
    assert {p.name: p.read_bytes() for p in session.iterdir()} == before


@pytest.mark.parametrize("tick", ["-1", "0", "nan", "inf", "2"])
def test_a_tick_outside_its_range_is_refused_by_every_live_command(session, capsys, tick):
    out = session.parent / "a.csv"
    assert main(["replay", str(session), "--config", CONFIG, "-o", str(out), "--tick", tick]) == 2
    assert "--tick must be" in one_error_line(capsys, "replay")
    assert main(["align", str(session), "--config", CONFIG, "--tick", tick]) == 2
    assert "--tick must be" in one_error_line(capsys, "align")
    # before any unit is opened: the virtual units would otherwise run
    assert main(["live", "--config", CONFIG, "--virtual", "sim:slow", "--sim-clock", "--duration", "1",
                 "--tick", tick]) == 2
    assert "--tick must be" in one_error_line(capsys, "live")
    assert main(["view", "--session", str(session), "--config", CONFIG, "--tick", tick,
                 "--save", str(session.parent / "v.png")]) == 2
    assert "--tick must be" in one_error_line(capsys, "view")
    assert not out.exists() and not (session.parent / "v.png").exists()


def _late_last_times(folder: Path, t: float) -> None:
    lines = (folder / "samples.csv").read_text().splitlines()
    seen = set()
    for i in range(len(lines) - 1, 0, -1):  # each unit's last sample at time t
        role = lines[i].split(",")[0]
        if role not in seen:
            parts = lines[i].split(",")
            parts[1] = f"{t:.6f}"
            lines[i] = ",".join(parts)
            seen.add(role)
    (folder / "samples.csv").write_text("\n".join(lines) + "\n")


def test_late_sample_times_are_refused_before_allocation(session, capsys):
    _late_last_times(session, 7.0e12)  # 2.3e14 ticks: 243 TiB of frames if they were made
    start = time.perf_counter()
    assert main(["replay", str(session), "--config", CONFIG, "-o", str(session.parent / "a.csv")]) == 2
    line = one_error_line(capsys, "replay")
    assert f"{session / 'samples.csv'}: the units' samples span" in line and "more than the 10,000,000" in line
    assert main(["align", str(session), "cmu_02_09_swordplay", "--config", CONFIG]) == 2
    line = one_error_line(capsys, "align")
    assert str(session / "samples.csv") in line and "more than the 11.1 h align registers" in line
    assert time.perf_counter() - start < 30


def test_a_stream_shorter_than_two_frames_is_one_line(session, capsys):
    lines = (session / "samples.csv").read_text().splitlines()
    rows = [lines[0]]
    for role in ("upper", "fore", "hand"):  # two samples per unit 40 ms apart: two ticks, one new sample
        sample = next(x for x in lines[1:] if x.startswith(role + ","))
        rest = ",".join(sample.split(",")[2:])
        rows += [f"{role},1.000000,{rest}", f"{role},1.040000,{rest}"]
    (session / "samples.csv").write_text("\n".join(rows) + "\n")
    for command in (["replay", str(session), "--config", CONFIG, "-o", str(session.parent / "a.csv")],
                    ["align", str(session), "--config", CONFIG]):
        assert main(command) == 2
        line = one_error_line(capsys, command[0])
        assert f"{session / 'samples.csv'}: the units' samples give 1 frame at a 0.03 s tick; need at least two" in line


# --- labels and messages ---------------------------------------------------------------------------------


def test_a_config_called_zeros_is_labelled_by_its_file_not_as_the_baseline(tmp_path, capsys):
    cfg = tmp_path / "zeros.toml"
    cfg.write_text('family = "baseline"\nname = "gravity"\n')
    assert main(["evaluate", "--config", str(cfg), "--regimes", "slow", "--count", "1", "--duration", "3"]) == 0
    out = capsys.readouterr().out
    score = next(x for x in out.splitlines() if x.startswith("positions_mae:"))
    parts = dict(p.strip().rsplit(" ", 1) for p in score.split(":", 1)[1].split(","))
    assert set(parts) == {"zeros.toml", "zeros", "gravity"}
    assert parts["zeros.toml"] == parts["gravity"] != parts["zeros"]  # the file holds the gravity baseline


def test_messages_show_plain_numbers():
    from evo.schema import Interval, show

    assert Interval(0, 1).error(np.float64(2.5)) == "must be in [0, 1], got 2.5"
    assert show([np.float64(1.0), np.int64(2)]) == "[1.0, 2]"
    assert show(10 ** 5000) == "an integer of about 5001 digits"
    assert math.isfinite(float(show(np.float32(0.5))))



# --- align.json: tied to its session, every value checked -------------------------------------------------


@pytest.fixture(scope="module")
def registered(tmp_path_factory) -> Path:
    """4 s of sim:medium:4 on virtual units, registered (evo align --save) against its truth."""
    import pandas as pd

    from evo.fitness.scenario import ScenarioSpec

    d = tmp_path_factory.mktemp("registered")
    folder = d / "take"
    assert main(["record", "-o", str(folder), "--virtual", "sim:medium:4", "--sim-clock", "--duration", "4",
                 "--quiet"]) == 0
    sc = ScenarioSpec(seed=4, regime="medium", duration=4.0, dt=0.01).simulate()
    truth = d / "truth.csv"
    pd.DataFrame({"t": sc.frames.t, **{f"a{i + 1}": sc.frames.angles[:, i] for i in range(7)}}).to_csv(truth, index=False)
    assert main(["align", str(folder), str(truth), "--config", CONFIG, "--save"]) == 0
    return folder


@pytest.fixture
def reg_copy(registered, tmp_path) -> Path:
    folder = tmp_path / "registered"
    shutil.copytree(registered, folder)
    return folder


def test_a_saved_registration_holds_the_identity_of_its_session_files(registered):
    import hashlib

    from evo.live.logs import LogSpec

    reg = json.loads((registered / "align.json").read_text())
    for name in ("session.json", "samples.csv"):
        data = (registered / name).read_bytes()
        assert reg["fitted_on"][name] == {"bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}
    assert len(LogSpec(str(registered)).simulate().frames) > 50


def _edit_reg(folder: Path, edit) -> None:
    reg = json.loads((folder / "align.json").read_text())
    edit(reg)
    (folder / "align.json").write_text(json.dumps(reg))


@pytest.mark.parametrize("edit, message", [
    (lambda r: r["units"]["upper"].update(b=0.0), "units.upper: b must be in [0.99, 1.01], got 0.0"),
    (lambda r: r["units"]["fore"].update(a="0.1"), "units.fore: a must be a number, got '0.1'"),
    (lambda r: r["units"]["hand"].update(a=float("nan")), "units.hand: a must be a number, got nan"),
    (lambda r: r["units"]["hand"].update(a=True), "units.hand: a must be a number, got True"),
    (lambda r: r["units"].pop("hand"), "units must map each of upper, fore, hand"),
    (lambda r: r["units"].update(upper=[1, 2]), "units.upper must hold a and b"),
    (lambda r: r.update(units=[]), "units must map each of upper, fore, hand"),
    (lambda r: r.update(tick=0), "tick must be in [0.001, 1], got 0"),
    (lambda r: r.update(tick=False), "tick must be a number, got False"),
    (lambda r: r.update(arm="up"), "arm must be one of left, right; got 'up'"),
    (lambda r: r.update(drift=1), "drift must be true or false, got 1"),
    (lambda r: r.update(span=[3.0, 1.0]), "span must run forward, got [3.0, 1.0]"),
    (lambda r: r.update(span=[0.0, "x"]), "span [1] must be a number, got 'x'"),
    (lambda r: r.update(span=5), "span must be a list of 2 times (s), got 5"),
    (lambda r: r.pop("fitted_on"), "missing key 'fitted_on'"),
    (lambda r: r["fitted_on"]["samples.csv"].update(sha256="0" * 64), "fitted on another samples.csv"),
])
def test_an_impossible_registration_is_refused_naming_align_json(reg_copy, capsys, edit, message):
    from evo.live.errors import LiveError
    from evo.live.logs import LogSpec

    _edit_reg(reg_copy, edit)
    with pytest.raises(LiveError) as exc:
        LogSpec(str(reg_copy)).simulate()
    assert str(exc.value).startswith(f"{reg_copy / 'align.json'}: {message}"), str(exc.value)
    assert main(["evaluate", "--scenarios", "logs", "--logs-dir", str(reg_copy), "--config", CONFIG]) == 2
    assert f"align.json: {message}" in one_error_line(capsys, "evaluate")


@pytest.mark.parametrize("text", ["[1, 2]", '{"truth": ' + "[" * 5000 + "]" * 5000 + "}", "\xff", "nul\x00"])
def test_a_malformed_align_json_is_one_line(reg_copy, capsys, text):
    (reg_copy / "align.json").write_bytes(text.encode("latin-1"))
    assert main(["evaluate", "--scenarios", "logs", "--logs-dir", str(reg_copy), "--config", CONFIG]) == 2
    assert str(reg_copy / "align.json") in one_error_line(capsys, "evaluate")


def test_another_sessions_registration_is_refused(reg_copy, session, capsys):
    shutil.copy(reg_copy / "align.json", session / "align.json")
    assert main(["evaluate", "--scenarios", "logs", "--logs-dir", str(session), "--config", CONFIG]) == 2
    assert "align.json: fitted on another session.json" in one_error_line(capsys, "evaluate")


def test_a_registration_saved_before_record_append_is_refused(reg_copy, capsys):
    assert main(["record", "-o", str(reg_copy), "--append", "--virtual", "sim:medium:4", "--sim-clock",
                 "--duration", "1", "--quiet"]) == 0
    assert main(["evaluate", "--scenarios", "logs", "--logs-dir", str(reg_copy), "--config", CONFIG]) == 2
    assert "fitted on another session.json" in one_error_line(capsys, "evaluate")


# --- checkpoint bodies: values checked even under a matching checksum -------------------------------------

SPACE = ROOT / "tests" / "fixtures" / "runs" / "space.toml"


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and p.name != ".lock"}


@pytest.fixture(scope="module")
def small_run(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("runs")
    assert main(["evolve", "--regime", "fast", "--name", "a", "--generations", "2", "--population", "4",
                 "--scenarios-count", "1", "--scenario-duration", "2", "--space", str(SPACE), "--runs-dir", str(d),
                 "--n-jobs", "1", "--quiet"]) == 0
    return d / "a"


@pytest.fixture
def run_copy(small_run, tmp_path) -> Path:
    dst = tmp_path / "a"
    shutil.copytree(small_run, dst)
    return dst


def _resign(folder: Path, edit) -> None:
    """Edit a checkpoint's body and sign it again, as a user with a text editor and sha256sum could."""
    from evo.search.folder import RunFolder

    rf = RunFolder(folder)
    payload = rf.read_checkpoint()
    edit(payload)
    rf.write_checkpoint(payload)


@pytest.mark.parametrize("edit, message", [
    (lambda p: p["loop"].update(best_so_far=float("nan")), "loop.best_so_far is not a number (NaN or -inf)"),
    (lambda p: p["strategy"]["hall"][0].__setitem__(0, float("nan")), "strategy.hall[0][0] is not a number"),
    (lambda p: p["loop"].update(best_so_far=float("-inf")), "loop.best_so_far is not a number (NaN or -inf)"),
    (lambda p: p.update(generation=9), "strategy.generation 2 is not the checkpoint's generation 9"),
    (lambda p: (p.update(generation=9), p["strategy"].update(generation=9)),
     "generation 9, but"),
    (lambda p: p.update(generation="2"), "generation must be an integer, got '2'"),
    (lambda p: p.update(generation=2.0), "generation must be an integer, got 2.0"),
    (lambda p: p["strategy"].update(evaluations=-3), "strategy: evaluations must be an integer in [0, inf], got -3"),
    (lambda p: p["loop"].update(elapsed_s="1"), "loop: elapsed_s must be a number, got '1'"),
    (lambda p: p["loop"].update(best_generation=7), "loop.best_generation must be an integer in [-1, 1], got 7"),
    (lambda p: p["strategy"].update(hall={"a": 1}), "strategy.hall must be a list of entries"),
    (lambda p: p["strategy"]["hall"][0].__setitem__(1, [1e9] * len(p["strategy"]["hall"][0][1])),
     "strategy.hall[0]: gene"),
    (lambda p: p["strategy"]["hall"][0].__setitem__(2, 5), "strategy.hall[0] generation must be an integer in [0, 2]"),
    (lambda p: p["strategy"]["hall"].reverse(), "below the entry before it"),
    (lambda p: p["strategy"]["hall"][0].__setitem__(1, "x"), "the genome must be a list of numbers"),
])
def test_a_resigned_checkpoint_body_is_still_checked(run_copy, capsys, edit, message):
    assert_resigned_resume_refused(run_copy, edit, message, capsys, generations=3)


def assert_resigned_resume_refused(folder: Path, edit, message: str, capsys, generations: int) -> None:
    """``edit`` the checkpoint's body and sign it again: ``--resume`` is refused with one line
    naming checkpoint.json and ``message``, and no file of the folder changes."""
    _resign(folder, edit)
    before = snapshot(folder)
    assert main(["evolve", "--resume", str(folder), "--generations", str(generations), "--quiet"]) == 2
    line = one_error_line(capsys, "evolve")
    assert f"{folder / 'checkpoint.json'}: " in line and message in line, line
    assert snapshot(folder) == before


def test_an_unedited_resigned_checkpoint_passes_the_checks(run_copy):
    from evo.search.callbacks import check_checkpoint_history, check_checkpoint_values
    from evo.search.folder import RunFolder

    _resign(run_copy, lambda p: None)
    rf = RunFolder(run_copy)
    payload, settings = rf.read_checkpoint(), rf.settings()
    check_checkpoint_values(payload, settings, rf, "c")
    check_checkpoint_history(rf, payload, "c")


# --- frames files: plain float columns, one header row of distinct names --------------------------------


def _frames_csv(tmp_path: Path) -> Path:
    from evo.fitness.scenario import ScenarioSpec
    from evo.fitness.frames import write_frames

    path = tmp_path / "f.csv"
    write_frames(ScenarioSpec(seed=1, regime="slow", duration=1.0, dt=0.03).simulate().frames, path)
    return path


def test_a_repeated_header_is_refused_naming_the_column(tmp_path, capsys):
    from evo.errors import FramesError
    from evo.fitness.frames import read_frames

    path = _frames_csv(tmp_path)
    lines = path.read_text().splitlines()
    lines[0] = lines[0].replace("o1y", "o1x")  # o1x twice: pandas would read the second as "o1x.1"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(FramesError, match=rf"^{path}: column 'o1x' appears twice in the header$"):
        read_frames(path)
    assert main(["estimate", str(path), "--config", CONFIG, "-o", str(tmp_path / "e.csv")]) == 2
    assert "appears twice" in one_error_line(capsys, "estimate")


@pytest.mark.parametrize("column, values, message", [
    ("o1x", [True, False], "column o1x: holds bool values, not plain numbers"),
    ("t", ["2020-01-01", "2020-01-02"], "column t: holds datetime64"),
    ("o3y", ["a", "b"], "row 1, column o3y: not a number ('a')"),
])
def test_columns_that_are_not_plain_floats_are_refused(tmp_path, column, values, message):
    import pandas as pd

    from evo.errors import FramesError
    from evo.fitness.frames import read_frames

    df = pd.read_csv(_frames_csv(tmp_path)).head(2).copy()
    df[column] = pd.to_datetime(values) if column == "t" else values
    path = tmp_path / "bad.parquet"
    df.to_parquet(path)
    with pytest.raises(FramesError) as exc:
        read_frames(path)
    assert str(exc.value).startswith(f"{path}: {message}"), str(exc.value)


def test_multiindex_columns_are_refused(tmp_path):
    import pandas as pd

    from evo.errors import FramesError
    from evo.fitness.frames import read_frames

    df = pd.read_csv(_frames_csv(tmp_path))
    df.columns = pd.MultiIndex.from_tuples([(c, "x") for c in df.columns])
    path = tmp_path / "m.parquet"
    df.to_parquet(path)
    with pytest.raises(FramesError, match=rf"^{path}: column names must be one row of text names, .*MultiIndex"):
        read_frames(path)


def test_a_truth_csv_with_a_repeated_or_boolean_column_is_refused(tmp_path):
    from evo.arm.geometry import DEFAULT_GEOMETRY
    from evo.live.errors import LiveError
    from evo.live.truth import truth_of_csv

    path = tmp_path / "truth.csv"
    rows = [f"{i * 0.1},{',' .join(['0.1'] * 7)}" for i in range(10)]
    path.write_text("t,a1,a2,a3,a4,a5,a6,a6\n" + "\n".join(rows) + "\n")
    with pytest.raises(LiveError, match="column 'a6' appears twice"):
        truth_of_csv(path, DEFAULT_GEOMETRY)
    path.write_text("t,a1,a2,a3,a4,a5,a6,a7\n" + "\n".join(r[:-3] + "True" for r in rows) + "\n")
    with pytest.raises(LiveError, match="column a7: holds bool values"):
        truth_of_csv(path, DEFAULT_GEOMETRY)


# --- convert-run --trust: bounded in time and memory on malformed pickles ------------------------------

V1 = ROOT / "tests" / "fixtures" / "runs" / "v1-ga-fast"


def _u(text: str) -> bytes:
    b = text.encode()
    return b"X" + len(b).to_bytes(4, "little") + b  # BINUNICODE


def _dict_pickle(strategy_ops: bytes) -> bytes:
    """A protocol-2 pickle of {"run_format": 1, "strategy": <strategy_ops>} written opcode by opcode
    (what pickle.dumps cannot make: depth and sharing beyond its own recursion)."""
    return b"\x80\x02}(" + _u("run_format") + b"K\x01" + _u("strategy") + strategy_ops + b"u."


def _nested(n: int) -> bytes:
    return b"]" * n + b"a" * (n - 1)  # n empty lists, each appended into the one below: depth n


def _self_sharing(levels: int) -> bytes:
    ops = b"]r" + (0).to_bytes(4, "little") + b"0"  # x0 = [] in the memo
    for k in range(levels):  # x(k+1) = [x(k), x(k)]: 2**levels leaves as a tree, 3 opcodes a level
        get = b"j" + k.to_bytes(4, "little")
        ops += b"](" + get + get + b"er" + (k + 1).to_bytes(4, "little") + b"0"
    return ops + b"j" + levels.to_bytes(4, "little")


def _plant_v1(folder: Path, body: bytes) -> None:
    import hashlib

    (folder / "checkpoint.pkl").write_bytes(b"EVOCKPT1" + len(body).to_bytes(8, "little")
                                            + hashlib.sha256(body).digest() + body)


@pytest.mark.parametrize("body, message", [
    (_dict_pickle(b"}"), "missing key 'generation'"),
    (b"\x80\x02}(" + _u("run_format") + b"K\x01u.", "missing key"),
    (_dict_pickle(_nested(200_000)), "nests more than 64 deep"),
    (_dict_pickle(_self_sharing(60)), "more than 2,000,000 values (an object that shares itself?)"),  # 2**60
    (_dict_pickle(_self_sharing(200)), "nests more than 64 deep"),
    (_dict_pickle(b"]r" + bytes(4) + b"j" + bytes(4) + b"a"), "nests more than 64 deep"),  # a list inside itself
    (_dict_pickle(b"N" + b"r" + (0xFFFFFFF0).to_bytes(4, "little")), "missing key"),  # a memo index of 4 G
    (b"\x80\x02cnumpy\nndarray\n(\x8a\x06\x00\x10\xa5\xd4\xe8\x00\x85tR.", "an array of 1,000,000,000,000"),
    (b"\x80\x02}(" + _u("run_format") + b"K\x01" + _u("x") + b"j" + (7).to_bytes(4, "little") + b"u.",
     "cannot read the checkpoint (UnpicklingError: Memo value not found"),
    (b"\x80\x02" + b"(" * 100000 + b".", "cannot read the checkpoint"),
])
def test_convert_run_trust_is_bounded_on_malformed_pickles(tmp_path, capsys, body, message):
    folder = tmp_path / "old"
    shutil.copytree(V1, folder)
    _plant_v1(folder, body)
    before = snapshot(folder)
    start = time.perf_counter()
    assert main(["convert-run", str(folder), "--trust"]) == 2
    took = time.perf_counter() - start
    line = one_error_line(capsys, "convert-run")
    assert f"{folder / 'checkpoint.pkl'}: " in line and message in line, line
    assert took < 20 and snapshot(folder) == before


def test_an_array_shape_is_checked_before_numpy_allocates_it(tmp_path, capsys):
    import pickle

    folder = tmp_path / "old"
    shutil.copytree(V1, folder)
    arr = pickle.dumps(np.zeros(3, dtype=object), protocol=4)
    assert arr[2] == 0x95 and int.from_bytes(arr[3:11], "little") == len(arr) - 11  # one frame: drop it
    # the same array with a shape of 10**12 objects (numpy would try to allocate 8 TB)
    body = arr[11:].replace(b"K\x03\x85", b"\x8a\x06\x00\x10\xa5\xd4\xe8\x00\x85")
    assert body != arr[11:]
    _plant_v1(folder, _dict_pickle(body[:-1]))
    assert main(["convert-run", str(folder), "--trust"]) == 2
    assert "an array of 1,000,000,000,000 values" in one_error_line(capsys, "convert-run")


# --- export and compare: hall of fame, settings and best.toml checked against each other ----------------


def _edit_line(path: Path, line: int, edit) -> None:
    lines = path.read_text().splitlines(keepends=True)
    lines[line - 1] = edit(lines[line - 1])
    path.write_text("".join(lines))


def _set_field(i: int, value: str):
    def edit(line: str) -> str:
        parts = line.rstrip("\n").split(",")
        parts[i] = value
        return ",".join(parts) + "\n"
    return edit


@pytest.mark.parametrize("damage, message", [
    (lambda d: _edit_line(d / "hall_of_fame.csv", 2, _set_field(1, "0.001")),
     "hall_of_fame.csv: line 2: rank 1 (generation"),  # a better score than was ever evaluated
    (lambda d: _edit_line(d / "hall_of_fame.csv", 3, _set_field(1, "0.0")), "below rank 1's"),
    (lambda d: _edit_line(d / "hall_of_fame.csv", 2, _set_field(2, "7")), "is not an evaluation of"),
    (lambda d: _edit_line(d / "hall_of_fame.csv", 2, _set_field(1, "nan")), "not a valid hall-of-fame row"),
    (lambda d: (d / "settings.toml").write_text((d / "settings.toml").read_text().replace(
        'objective = "positions_mae"', 'objective = "tip_mae"')), "not the settings its checkpoint was written under"),
])
def test_export_and_compare_refuse_edited_results(run_copy, tmp_path, capsys, damage, message):
    damage(run_copy)
    out = tmp_path / "x.toml"
    assert main(["export", str(run_copy), "-o", str(out)]) == 2
    assert message in one_error_line(capsys, "export") and not out.exists()
    assert main(["compare", str(run_copy), "--regimes", "fast", "--count", "1", "--duration", "2", "--no-sweep",
                 "-o", str(tmp_path / "cmp")]) == 2
    assert message in one_error_line(capsys, "compare")


def test_an_edited_best_toml_is_refused_by_compare(run_copy, tmp_path, capsys):
    text = (run_copy / "best.toml").read_text()
    score = next(line for line in text.splitlines() if line.startswith("score = "))
    (run_copy / "best.toml").write_text(text.replace(score, 'score = "0.0001"'))
    assert main(["compare", str(run_copy), "--regimes", "fast", "--count", "1", "--duration", "2", "--no-sweep",
                 "-o", str(tmp_path / "cmp")]) == 2
    assert "best.toml: provenance score '0.0001' is not rank 1's score" in one_error_line(capsys, "compare")


def test_an_untouched_run_exports(run_copy, tmp_path):
    from evo.estimator.registry import load_config

    out = tmp_path / "x.toml"
    assert main(["export", str(run_copy), "-o", str(out)]) == 0
    assert load_config(out).without_provenance() == load_config(run_copy / "best.toml").without_provenance()


def test_gene_messages_show_plain_numbers(small_run):
    from evo.search.folder import RunFolder

    space = RunFolder(small_run).settings().space
    with pytest.raises(ConfigError) as exc:
        space.genes.check_genome(np.full(space.genes.dim, 1e9))
    assert "1000000000.0 is outside the space" in str(exc.value) and "np." not in str(exc.value)


def test_a_fifo_or_a_link_loop_is_refused_without_waiting(tmp_path, capsys):
    import os

    fifo = tmp_path / "cfg.toml"
    os.mkfifo(fifo)  # nothing ever writes to it: an open() without O_NONBLOCK would wait for ever
    with pytest.raises(ConfigError, match=rf"^{fifo}: (is a FIFO \(named pipe\), )?not a regular file"):
        read_toml(fifo, "config file")
    loop = tmp_path / "loop.toml"
    loop.symlink_to(loop)
    assert main(["evaluate", "--config", str(loop)]) == 2
    assert "loop.toml: is a symbolic link loop" in one_error_line(capsys, "evaluate")


def test_a_fifo_in_a_session_or_as_frames_is_refused_without_waiting(session, tmp_path):
    import os

    from evo.errors import FramesError
    from evo.fitness.frames import read_frames

    (session / "samples.csv").unlink()
    os.mkfifo(session / "samples.csv")
    with pytest.raises(SessionError, match="samples.csv: (is a FIFO .named pipe., )?not a regular file"):
        read_session(session)
    os.mkfifo(tmp_path / "f.csv")
    with pytest.raises(FramesError, match="f.csv: (is a FIFO .named pipe., )?not a regular file"):
        read_frames(tmp_path / "f.csv")
    (tmp_path / "d.csv").mkdir()
    with pytest.raises(FramesError, match="d.csv: is a folder"):
        read_frames(tmp_path / "d.csv")


def test_a_hall_of_fame_with_a_5000_digit_rank_is_one_line(run_copy, tmp_path, capsys):
    _edit_line(run_copy / "hall_of_fame.csv", 2, _set_field(2, "9" * 5000))
    assert main(["export", str(run_copy), "-o", str(tmp_path / "x.toml")]) == 2
    line = one_error_line(capsys, "export")
    assert "hall_of_fame.csv: line 2: rank, generation and index must be integers" in line and len(line) < 400


def test_a_5000_digit_string_in_a_checkpoint_is_one_line_without_pythons_hint(run_copy, capsys):
    _resign(run_copy, lambda p: p["strategy"]["hall"][0].__setitem__(3, "9" * 5000))
    assert main(["evolve", "--resume", str(run_copy), "--generations", "3", "--quiet"]) == 2
    line = one_error_line(capsys, "evolve")
    assert "checkpoint.json" in line and len(line) < 500


@pytest.mark.parametrize("command", [
    ["evaluate", "--baseline", "zeros"],
    ["compare", "--no-sweep", "--n-jobs", "1", "-o", "{tmp}/cmp"],
    ["simulate", "--dt", "0.03", "-o", "{tmp}/f.csv"],
])
def test_a_scenario_shorter_than_two_frames_is_one_line(tmp_path, capsys, command):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in command]
    extra = [] if argv[0] == "simulate" else ["--regimes", "slow", "--count", "1"]
    assert main([*argv, *extra, "--duration", "0.02"]) == 2
    assert "a scenario holds at least two frames" in one_error_line(capsys, argv[0])
    assert not (tmp_path / "f.csv").exists() and not (tmp_path / "cmp").exists()


def test_every_committed_run_passes_every_check():
    """No false refusal: the runs under runs/ (and the v2 fixture) pass the checkpoint and
    result checks that resume, export and compare apply."""
    from evo.estimator.registry import load_config
    from evo.search.callbacks import check_checkpoint, check_checkpoint_history, check_checkpoint_values
    from evo.search.folder import RunFolder
    from evo.search.verify import check_best_toml, verified_hall

    folders = [d for d in sorted((ROOT / "runs").iterdir()) if (d / "checkpoint.json").is_file()]
    assert len(folders) >= 10
    for d in [*folders, ROOT / "tests" / "fixtures" / "runs" / "v2-ga-fast"]:
        rf = RunFolder(d)
        payload, settings = rf.read_checkpoint(), rf.settings()
        check_checkpoint(payload, settings, str(d))
        check_checkpoint_values(payload, settings, rf, str(d))
        check_checkpoint_history(rf, payload, str(d))
        settings, rows = verified_hall(rf)
        check_best_toml(rf, settings, rows, load_config(rf.file("best.toml")))


def test_a_small_file_is_read_without_reserving_the_limit(tmp_path):
    """read_bytes_bounded asks for what the file holds, not for its 2 GiB limit up front: under
    a 1 GiB address-space cap a small file still reads (the fuzzer found the MemoryError)."""
    import subprocess
    import sys

    f = tmp_path / "small.json"
    f.write_text('{"a": 1}\n')
    code = ("import resource\nfrom evo.limits import MAX_DATA_BYTES, read_bytes_bounded\n"
            "resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))\n"
            f"print(len(read_bytes_bounded({str(f)!r}, MAX_DATA_BYTES)))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "9"


def test_a_resigned_checkpoint_whose_best_so_far_is_not_the_historys_is_refused(tmp_path, capsys):
    """The checkpoint's best so far must be what history.csv records at its generation, even
    under a matching checksum (the fuzzer's re-signed bodies found it trusted)."""
    import hashlib
    import json
    import shutil

    from evo.cli import main as evo

    runs = tmp_path / "runs"
    args = ["evolve", "--name", "r", "--regime", "fast", "--generations", "2", "--population", "4",
            "--scenarios-count", "1", "--scenario-duration", "2", "--runs-dir", str(runs), "--n-jobs", "1",
            "--quiet", "--estimator", "climber", "--strategy", "ga", "--racing", "off"]
    assert evo(args) == 0
    ckpt = runs / "r" / "checkpoint.json"
    head, body = ckpt.read_bytes().split(b"\n", 1)
    payload = json.loads(body)
    payload["loop"]["best_so_far"] = payload["loop"]["best_so_far"] / 2  # a better score than was found
    new = json.dumps(payload).encode()
    ckpt.write_bytes(b"EVOCKPT2 %d %s\n" % (len(new), hashlib.sha256(new).hexdigest().encode()) + new)
    before = {p.name: p.read_bytes() for p in (runs / "r").iterdir() if p.is_file()}
    assert evo(["evolve", "--resume", str(runs / "r"), "--generations", "3", "--quiet"]) == 2
    assert "loop.best_so_far" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in (runs / "r").iterdir() if p.is_file()} == before
    shutil.rmtree(runs)


@pytest.mark.parametrize("key, value", [("objective", 5), ("scenario_set", ["train"]), ("strategy", {"a": 1}),
                                        ("aggregate", True)])
def test_settings_text_of_the_wrong_type_is_one_line(tmp_path, capsys, key, value):
    """A settings.toml whose text field is a number, list, table or bool is refused naming the
    key (the fuzzer found AttributeError in fitness.parse and TypeError in from_dict)."""
    import tomli_w

    from evo.cli import main as evo
    from evo.search.folder import RunFolder

    runs = tmp_path / "runs"
    assert evo(["evolve", "--name", "r", "--regime", "fast", "--generations", "1", "--population", "4",
                "--scenarios-count", "1", "--scenario-duration", "2", "--runs-dir", str(runs), "--n-jobs", "1",
                "--quiet", "--estimator", "climber", "--strategy", "ga", "--racing", "off"]) == 0
    path = runs / "r" / "settings.toml"
    import tomllib
    data = tomllib.loads(path.read_text())
    data["run"][key] = value
    path.write_text(tomli_w.dumps(data))
    with pytest.raises(Exception) as exc:
        RunFolder(runs / "r").settings()
    assert f"[run] {key} must be text" in str(exc.value) and "settings.toml" in str(exc.value)


@pytest.mark.parametrize("value", [float("inf"), "", [1], -3, 2.5])
def test_a_resigned_checkpoints_csv_length_of_the_wrong_kind_is_one_line(tmp_path, capsys, value):
    """callbacks.<csv>.bytes of inf, text, a list, negative or fractional: refused naming it,
    nothing changed (the fuzzer's re-signed bodies reached a traceback in load)."""
    import hashlib
    import json

    from evo.cli import main as evo

    runs = tmp_path / "runs"
    assert evo(["evolve", "--name", "r", "--regime", "fast", "--generations", "1", "--population", "4",
                "--scenarios-count", "1", "--scenario-duration", "2", "--runs-dir", str(runs), "--n-jobs", "1",
                "--quiet", "--estimator", "climber", "--strategy", "ga", "--racing", "off"]) == 0
    ckpt = runs / "r" / "checkpoint.json"
    payload = json.loads(ckpt.read_bytes().split(b"\n", 1)[1])
    payload["callbacks"]["evaluations.csv"]["bytes"] = value
    new = json.dumps(payload).encode()
    ckpt.write_bytes(b"EVOCKPT2 %d %s\n" % (len(new), hashlib.sha256(new).hexdigest().encode()) + new)
    before = {p.name: p.read_bytes() for p in (runs / "r").iterdir() if p.is_file()}
    assert evo(["evolve", "--resume", str(runs / "r"), "--generations", "2", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "evaluations.csv" in err[0] and "Traceback" not in err[0]
    assert {p.name: p.read_bytes() for p in (runs / "r").iterdir() if p.is_file()} == before


# --- the four classes the 100,000-case fuzz run found (2026-12-22, bench/fuzz.py seeds 41, 42) -------------

def test_a_hall_row_that_takes_another_rows_evaluation_is_refused(run_copy, tmp_path, capsys):
    """Two hall rows naming one evaluation: the real one vouched for the edited one."""
    rows = (run_copy / "hall_of_fame.csv").read_text().splitlines()
    gen, index = rows[-1].split(",")[2:4]
    _edit_line(run_copy / "hall_of_fame.csv", 2, lambda line: ",".join(
        [*line.split(",")[:2], gen, index, *line.split(",")[4:]]))
    before = snapshot(run_copy)
    assert main(["export", str(run_copy), "-o", str(tmp_path / "x.toml")]) == 2
    line = one_error_line(capsys, "export")
    assert "hall_of_fame.csv: line " in line and "each evaluation is in the hall of fame once" in line, line
    assert snapshot(run_copy) == before and not (tmp_path / "x.toml").exists()


def test_a_huge_hall_of_fame_is_refused_before_it_is_read(run_copy, tmp_path, capsys):
    with open(run_copy / "hall_of_fame.csv", "r+b") as fh:   # sparse: no disk, 3 GiB to a reader
        fh.truncate(3 * 2**30)
    assert main(["export", str(run_copy), "-o", str(tmp_path / "x.toml")]) == 2
    line = one_error_line(capsys, "export")
    assert "hall_of_fame.csv: 3 GiB is more than the 64 MiB a run's hall_of_fame.csv may hold" in line, line


@pytest.mark.parametrize("duration", ["1e-300", "0.01"])
def test_settings_with_a_scenario_shorter_than_two_frames_are_refused_naming_the_file(run_copy, capsys, duration):
    text = (run_copy / "settings.toml").read_text()
    import re
    (run_copy / "settings.toml").write_text(re.sub(r"scenario_duration = [0-9.e+-]+", f"scenario_duration = {duration}",
                                                   text))
    before = snapshot(run_copy)
    assert main(["evolve", "--resume", str(run_copy), "--generations", "3", "--quiet"]) == 2
    line = one_error_line(capsys, "evolve")
    assert f"{run_copy / 'settings.toml'}: scenario_duration {float(duration):g} s is shorter than one dt" in line, line
    assert snapshot(run_copy) == before


@pytest.mark.parametrize("truth", ["right", 1.0, "gone.csv"])
def test_a_registration_whose_truth_cannot_be_read_names_align_json(reg_copy, capsys, truth):
    from evo.live.errors import LiveError
    from evo.live.logs import LogSpec

    _edit_reg(reg_copy, lambda r: r.update(truth=truth))
    with pytest.raises(LiveError) as exc:
        LogSpec(str(reg_copy)).simulate()
    assert str(exc.value).startswith(f"{reg_copy / 'align.json'}: truth"), str(exc.value)
    assert main(["evaluate", "--scenarios", "logs", "--logs-dir", str(reg_copy), "--config", CONFIG]) == 2
    assert f"{reg_copy / 'align.json'}: truth" in one_error_line(capsys, "evaluate")


def test_settings_with_a_scheduler_but_not_the_dask_backend_name_the_file(run_copy, capsys):
    text = (run_copy / "settings.toml").read_text()
    assert 'scheduler = ""' in text
    (run_copy / "settings.toml").write_text(text.replace('scheduler = ""', 'scheduler = "tcp://127.0.0.1:9"'))
    before = snapshot(run_copy)
    assert main(["evolve", "--resume", str(run_copy), "--generations", "3", "--quiet"]) == 2
    line = one_error_line(capsys, "evolve")
    assert f"{run_copy / 'settings.toml'}: --scheduler needs --backend dask" in line, line
    assert snapshot(run_copy) == before
