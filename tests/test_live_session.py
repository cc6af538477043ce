"""Session logs: the recorder's output read back, every bad log of issue 8, refusing an
existing session, and a recorder killed with SIGKILL."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from evo.cli import main
from evo.live.axes import parse_mounts
from evo.live.errors import SessionError
from evo.live.recorder import connect, record, session_meta
from evo.live.session import SessionWriter, read_session

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def session_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("s") / "take"
    m = parse_mounts(None)
    conn = connect(["upper", "fore", "hand"], "left", m, virtual="sim:slow:3", sim_clock=True, duration=4.0)
    units = {u.role: u.device for u in conn.units}
    writer = SessionWriter(d, session_meta(conn, "left", m), conn.clock.now)
    state = record(conn, writer, duration=3.0)
    return d, state, units


def test_recorded_session_reads_back_losslessly(session_dir):
    d, state, units = session_dir
    s = read_session(d)
    assert s.warnings == [] and s.side == "left"
    for role, log in s.devices.items():
        assert len(log) == state[role].samples == units[role].delivered  # every report the unit delivered is there
        assert log.calibration == units[role].calibration
        assert np.all(np.diff(log.t) >= 0)
    meta = json.loads((d / "session.json").read_text())
    assert [x["led"] for x in meta["devices"]] == [1, 2, 3]
    assert meta["devices"][0]["blocks"]["0x0016"] and meta["mounts"]["hand"] == "along"
    assert {"start_time", "host_clock", "host_clock_start", "side"} <= set(meta)


def copy(d: Path, tmp_path: Path) -> Path:
    out = tmp_path / "bad"
    out.mkdir(parents=True)
    for f in d.iterdir():
        (out / f.name).write_bytes(f.read_bytes())
    return out


def lines(d: Path) -> list[str]:
    return (d / "samples.csv").read_text().split("\n")


def put(d: Path, rows: list[str]) -> None:
    (d / "samples.csv").write_text("\n".join(rows))


def test_truncated_last_line_is_reported_not_fatal(session_dir, tmp_path):
    d = copy(session_dir[0], tmp_path)
    rows = lines(d)  # ends with "" (the final newline)
    n_complete = len(rows) - 2
    put(d, rows[:-2] + [rows[-2][:7]])  # cut the last line mid-way, no newline
    s = read_session(d)
    assert len(s.warnings) == 1 and f"line {n_complete + 1} is truncated" in s.warnings[0]
    assert sum(len(x) for x in s.devices.values()) == n_complete - 1


@pytest.mark.parametrize("edit,message", [
    (lambda r: r[:5] + ["upper,1.0,512,1024,500"] + r[5:], "line 6 (upper): count 1024 outside 0..1023"),
    (lambda r: r[:5] + ["fore,1.0,-1,500,500"] + r[5:], "line 6 (fore): count -1 outside 0..1023"),
    (lambda r: r[:3] + ["upper,x,1,2,3"] + r[3:], "line 4: t must be a number"),
    (lambda r: r[:3] + ["upper,1,2,3"] + r[3:], "line 4: need 5 fields"),
    (lambda r: r[:3] + ["elbow,1,2,3,4"] + r[3:], "line 4: role 'elbow' is not a device"),
    (lambda r: ["role,t,a,b,c"] + r[1:], "line 1: header must be"),
    (lambda r: [x for x in r if not x.startswith("hand,")], "device hand (virtual:hand) has no samples"),
])
def test_malformed_samples(session_dir, tmp_path, edit, message):
    d = copy(session_dir[0], tmp_path)
    put(d, edit(lines(d)))
    with pytest.raises(SessionError, match=message.replace("(", r"\(").replace(")", r"\)")):
        read_session(d)


def test_time_going_back(session_dir, tmp_path):
    d = copy(session_dir[0], tmp_path)
    rows = lines(d)
    i = next(k for k in range(200, len(rows)) if rows[k].startswith("fore,"))
    role, t, *c = rows[i].split(",")
    rows.insert(i + 1, ",".join(["fore", f"{float(t) - 0.5:.6f}", *c]))
    put(d, rows)
    with pytest.raises(SessionError, match=rf"line {i + 2} \(fore\): time goes back"):
        read_session(d)


def test_missing_or_broken_metadata(session_dir, tmp_path):
    d = copy(session_dir[0], tmp_path)
    (d / "session.json").unlink()
    with pytest.raises(SessionError, match="missing metadata session.json"):
        read_session(d)
    d2 = copy(session_dir[0], tmp_path / "x")
    meta = json.loads((d2 / "session.json").read_text())
    del meta["devices"][1]["calibration"]
    (d2 / "session.json").write_text(json.dumps(meta))
    with pytest.raises(SessionError, match=r"devices\[1\]: missing key 'calibration'"):
        read_session(d2)


def test_cli_refuses_an_existing_session_and_changes_nothing(session_dir, capsys):
    d = session_dir[0]
    before = {f.name: f.read_bytes() for f in d.iterdir()}
    assert main(["record", "-o", str(d), "--virtual", "sim:slow", "--sim-clock", "--duration", "1"]) == 2
    assert "already holds a session" in capsys.readouterr().err
    assert {f.name: f.read_bytes() for f in d.iterdir()} == before


def test_same_seed_same_bits(tmp_path):
    args = ["record", "--virtual", "sim:fast:2", "--sim-clock", "--duration", "2", "--faults", "acceptance", "--quiet"]
    assert main(args + ["-o", str(tmp_path / "a")]) == 0 and main(args + ["-o", str(tmp_path / "b")]) == 0
    assert (tmp_path / "a" / "samples.csv").read_bytes() == (tmp_path / "b" / "samples.csv").read_bytes()
    assert main(args[:-1] + ["--virtual-seed", "1", "-o", str(tmp_path / "c")]) == 0
    assert (tmp_path / "a" / "samples.csv").read_bytes() != (tmp_path / "c" / "samples.csv").read_bytes()


def test_cli_append_continues_the_session(tmp_path, capsys):
    d = tmp_path / "a"
    args = ["record", "-o", str(d), "--virtual", "sim:slow", "--sim-clock", "--duration", "1", "--quiet"]
    assert main(args) == 0
    n1 = sum(len(x) for x in read_session(d).devices.values())
    assert main(args + ["--append"]) == 0
    s = read_session(d)
    assert sum(len(x) for x in s.devices.values()) > 1.8 * n1
    assert len(s.meta["runs"]) == 2


def test_no_device_found(tmp_path, capsys):
    # the real hidapi on this machine: no WiiMote is attached
    assert main(["record", "-o", str(tmp_path / "real"), "--duration", "1"]) == 2
    err = capsys.readouterr().err
    assert "found 0 WiiMote(s), need 3: looked for HID vendor 0x057e, products 0x0306 and 0x0330" in err
    assert "/dev/hidraw" in err and not (tmp_path / "real").exists()


def test_cli_bad_inputs_exit_2(tmp_path, capsys):
    assert main(["record", "-o", str(tmp_path / "r"), "--roles", "upper,upper,hand", "--virtual", "sim:slow",
                 "--sim-clock"]) == 2
    assert "same role 'upper'" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()
    assert main(["replay", str(tmp_path / "nothing"), "--config", str(ROOT / "runs/all/best_export.toml"),
                 "-o", str(tmp_path / "a.csv")]) == 2
    assert "no such session folder" in capsys.readouterr().err


def test_sigkill_keeps_everything_up_to_the_last_flush(tmp_path):
    d = tmp_path / "killed"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "evo.cli", "record", "-o", str(d), "--virtual", "sim:slow",
                             "--duration", "60", "--quiet"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:  # wait until it streams
            f = d / "samples.csv"
            if f.exists() and f.stat().st_size > 8_000:
                break
            time.sleep(0.05)
        time.sleep(0.3)
        killed_at = time.monotonic()
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    s = read_session(d)  # reads back; a truncated tail would be a warning, not an error
    meta = s.meta
    assert meta["host_clock"] == "time.monotonic"  # same clock as ours: the kill time is comparable
    last = max(log.t[-1] for log in s.devices.values())
    lost = (killed_at - meta["host_clock_start"]) - last
    assert lost < 0.1 + 0.05  # at most one flush interval (0.05 s) plus delivery latency and scheduling
    for log in s.devices.values():
        assert len(log) > 50
    assert all("truncated" in w for w in s.warnings)
