"""``evo view --save``: files that decode with the asked size and frame count; bad input
ends in one line and exit code 2, and writes nothing."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from PIL import Image  # noqa: E402

from evo.cli import main  # noqa: E402
from evo.fitness.frames import write_frames  # noqa: E402
from evo.fitness.scenario import ScenarioSpec, simulate  # noqa: E402
from evo.view.save import ffmpeg_path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONFIG = str(ROOT / "runs/handset/static_smooth.toml")
SCENARIO = ["--regime", "medium", "--seed", "2", "--duration", "3"]  # 101 frames, t = 0..3 s


def view(*argv: str) -> int:
    return main(["view", *SCENARIO, *argv])


def test_png_still_has_the_asked_size(tmp_path, capsys):
    out = tmp_path / "still.png"
    assert view("--config", CONFIG, "--config", CONFIG, "--save", str(out), "--time", "1.5", "--size", "801x500") == 0
    with Image.open(out) as im:
        im.load()
        assert im.format == "PNG" and im.size == (801, 500)
        pixels = np.asarray(im.convert("L"))
    assert pixels.std() > 5  # not a blank image
    assert "frame 50 (t = 1.500 s)" in capsys.readouterr().out  # two configs of the same file: static_smooth#1, #2


def test_gif_has_the_asked_size_and_frame_count(tmp_path):
    out = tmp_path / "anim.gif"
    assert view("--baseline", "gravity", "--save", str(out), "--start", "0.5", "--end", "1.5", "--fps", "10",
                "--size", "640x360") == 0
    with Image.open(out) as im:
        assert im.format == "GIF" and im.size == (640, 360)
        assert im.n_frames == 11  # floor((1.5 - 0.5) * 10) + 1
        assert im.info["duration"] == 100


def test_mp4_decodes_with_the_asked_size_and_frame_count(tmp_path):
    exe = ffmpeg_path()
    if exe is None:
        pytest.skip("no ffmpeg on PATH and imageio-ffmpeg not installed")
    out = tmp_path / "anim.mp4"
    assert view("--baseline", "gravity", "--save", str(out), "--start", "1", "--end", "2", "--fps", "12",
                "--size", "640x360") == 0
    # Decode every frame with ffmpeg itself (to raw RGB on stdout) and count them.
    proc = subprocess.run([exe, "-v", "error", "-i", str(out), "-f", "rawvideo", "-pix_fmt", "rgb24", "-"],
                          capture_output=True, check=True)
    frame_bytes = 640 * 360 * 3
    assert len(proc.stdout) % frame_bytes == 0
    assert len(proc.stdout) // frame_bytes == 13  # floor((2 - 1) * 12) + 1
    probe = subprocess.run([exe, "-i", str(out)], capture_output=True, text=True)
    assert "640x360" in probe.stderr and "h264" in probe.stderr


def test_frames_file_without_truth(tmp_path, capsys):
    sc = simulate(ScenarioSpec(seed=1, regime="slow", duration=2))
    f = sc.frames
    from dataclasses import replace
    frames = tmp_path / "log.csv"
    write_frames(replace(f, angles=None, rates=None, accels=None, readings=None), frames)
    out = tmp_path / "log.png"
    assert main(["view", "--frames", str(frames), "--baseline", "gravity", "--save", str(out), "--frame", "66"]) == 0
    assert "(no truth)" in capsys.readouterr().out
    with Image.open(out) as im:
        assert im.size == (1280, 720)


@pytest.mark.parametrize("argv, message", [
    (["--save", "x.png", "--frame", "101"], "frame 101 is past the end: the stream has 101 frames (0..100)"),
    (["--save", "x.png", "--time", "3.5"], "time 3.5 s is outside the stream (0 to 3 s)"),
    (["--save", "x.webm"], "x.webm: --save writes .png, .gif, .mp4 files; unknown suffix '.webm'"),
    (["--save", "x.gif", "--frame", "3"], "--frame/--time make a still: save a .png"),
    (["--save", "x.gif", "--start", "2", "--end", "1"], "--start/--end 2..1 s must be an increasing range"),
    (["--save", "x.mp4", "--size", "641x360"], "MP4 (H.264) needs an even width and height"),
    (["--save", "x.png", "--size", "big"], "--size must look like WxH"),
])
def test_bad_output_flags_are_one_line(argv, message, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert view("--baseline", "zeros", *argv) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []  # a refused command writes nothing


def test_a_config_that_does_not_load_is_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text((ROOT / "runs/handset/base.toml").read_text().replace("[static]\n", "[static]\nshine = 1\n"))
    assert view("--config", str(bad), "--save", str(tmp_path / "x.png")) == 2
    err = capsys.readouterr().err
    assert "bad.toml" in err and "shine" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x.png").exists()


def test_no_display_and_no_save_is_one_line_exit_2(tmp_path):
    env = {k: v for k, v in __import__("os").environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["MPLBACKEND"] = "Agg"
    proc = subprocess.run([sys.executable, "-m", "evo.cli", "view", *SCENARIO, "--baseline", "zeros"],
                          capture_output=True, text=True, cwd=tmp_path, env=env)
    assert proc.returncode == 2
    assert proc.stderr.strip() == "evo view: error: no display to open a window on: use --save FILE.png|.gif|.mp4"


def test_view_help_has_an_example():
    proc = subprocess.run([sys.executable, "-m", "evo.cli", "view", "--help"], capture_output=True, text=True)
    assert proc.returncode == 0 and "Examples: evo view" in proc.stdout and "--save" in proc.stdout


def test_an_animation_frame_is_the_still_of_the_same_frame(tmp_path):
    # Animations blit only the changing artists; the result must be what a full draw gives.
    from evo.view.save import save_animation, save_still
    from evo.view.sources import scenario_source, scene_of

    sc = scene_of(scenario_source(ScenarioSpec(seed=1, regime="medium", duration=2)), {"gravity": "gravity"})
    save_animation(sc, [0, 20, 40], tmp_path / "a.gif", 10, (640, 360))
    save_still(sc, 40, tmp_path / "s.png", (640, 360))
    save_still(sc, 20, tmp_path / "s20.png", (640, 360))
    with Image.open(tmp_path / "a.gif") as im:
        im.seek(2)
        last = np.asarray(im.convert("RGB")).astype(int)
    still = np.asarray(Image.open(tmp_path / "s.png").convert("RGB")).astype(int)
    other = np.asarray(Image.open(tmp_path / "s20.png").convert("RGB")).astype(int)

    def off(a, b):
        return np.mean(np.abs(a - b).max(axis=2) > 64)
    assert off(last, still) < 0.002 < off(last, other)  # GIF palettes shift a few pixels
