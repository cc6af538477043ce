"""Motion capture as scenarios (evo.mocap; issue 4): BVH parsing, arm extraction and fit,
mocap scenarios, the mocap scenario set and the CLI."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from evo.arm.geometry import ArmGeometry
from evo.arm.kinematics import _RZ90, forward_kinematics, sensor_jets
from evo.arm.sensor import readings_from_motion
from evo.cli import main
from evo.errors import EvoError
from evo.fitness.frames import read_frames
from evo.fitness.scenario import NoiseSpec, ScenarioSpec
from evo.fitness.scenarios import scenario_set
from evo.mocap.arm import arm_track, branches, chain, find_arm, fit_arm, repair_hand, solve
from evo.mocap.bvh import CMU_UNIT, forward_kinematics as bvh_fk, read_bvh, rotation_matrix
from evo.mocap.errors import MocapError
from evo.mocap.scenario import (MocapSpec, angle_splines, clip_speed, evaluate_splines, shipped_clips,
                                shipped_dir, smoothing_residuals)

SWORD = "cmu_02_09_swordplay"
WALK = "cmu_131_01_walk_start_stop"
KARATE = "cmu_135_06_karate_kata_excerpt"


# --- a small synthetic skeleton, written as BVH by the tests ------------------------------

def _arm_joints(side: str, naming: str) -> list[tuple[str, tuple[float, float, float]]]:
    s = 1.0 if side == "Left" else -1.0
    if naming == "motionbuilder":
        names = [f"{side}Shoulder", f"{side}Arm", f"{side}ForeArm", f"{side}Hand", f"{side}FingerBase"]
    else:
        names = [f"{side}Collar", f"{side}Shoulder", f"{side}Elbow", f"{side}Wrist", ("l" if s > 0 else "r") + "hand"]
    offsets = [(0.0, 0.0, 0.0), (3.5 * s, 0.9, 0.0), (5.0 * s, 0.0, 0.0), (3.6 * s, 0.0, 0.0), (0.0, 0.0, 0.0)]
    return list(zip(names, offsets))


def skeleton(naming: str = "motionbuilder", arms: tuple[str, ...] = ("Left", "Right")) -> tuple[str, list[str]]:
    """The HIERARCHY text of a small skeleton and its joints in channel order."""
    order = "Zrotation Yrotation Xrotation"
    arm_order = order if naming == "motionbuilder" else "Zrotation Xrotation Yrotation"
    lines = ["HIERARCHY", "ROOT Hips", "{", "  OFFSET 0 0 0",
             "  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation",
             "  JOINT Spine1", "  {", "    OFFSET 0 4 0", f"    CHANNELS 3 {order}"]
    joints = ["Hips", "Spine1"]
    for side in arms:
        s = 1.0 if side == "Left" else -1.0
        chainj = _arm_joints(side, naming)
        depth = 0
        for k, (name, off) in enumerate(chainj):
            ind = "    " + "  " * depth
            lines += [f"{ind}JOINT {name}", f"{ind}{{", f"{ind}  OFFSET {off[0]} {off[1]} {off[2]}",
                      f"{ind}  CHANNELS 3 {arm_order if k else order}"]
            joints.append(name)
            depth += 1
            if k == 3:  # the wrist: a thumb beside the hand
                t = "  " * depth + "    "
                thumb = ("L" if s > 0 else "R") + "Thumb"
                lines += [f"{t}JOINT {thumb}", f"{t}{{", f"{t}  OFFSET 0 0 0", f"{t}  CHANNELS 3 {arm_order}",
                          f"{t}  End Site", f"{t}  {{", f"{t}    OFFSET {0.5 * s} 0 0.5", f"{t}  }}", f"{t}}}"]
                joints.append(thumb)
        ind = "    " + "  " * depth
        lines += [f"{ind}End Site", f"{ind}{{", f"{ind}  OFFSET {1.2 * s} 0 0", f"{ind}}}"]
        for d in range(depth - 1, -1, -1):
            lines.append("    " + "  " * d + "}")
    lines += ["  }", "}"]
    return "\n".join(lines), joints


def write_bvh(path: Path, pose: dict[str, tuple[float, ...]] | None = None, frames: int = 150,
              frame_time: float = 1 / 120, naming: str = "motionbuilder", arms: tuple[str, ...] = ("Left", "Right"),
              frame_time_text: str | None = None) -> Path:
    """A BVH file holding one pose for every frame. ``pose`` maps joint -> its channel values."""
    hierarchy, joints = skeleton(naming, arms)
    pose = pose or {}
    row = []
    for j in joints:
        row += list(pose.get(j, (0.0,) * (6 if j == "Hips" else 3)))
    text = hierarchy + f"\nMOTION\nFrames: {frames}\nFrame Time: {frame_time_text or f'{frame_time:.7f}'}\n"
    text += "\n".join(" ".join(f"{v:.4f}" for v in row) for _ in range(frames)) + "\n"
    path.write_text(text)
    return path


#: A still pose: the torso turned and leaning, the left arm forward and bent, the right arm
#: its mirror image (mirror in X: rotations about Z and Y change sign).
STILL = {"Hips": (1.0, 17.0, -3.0, 20.0, 35.0, 5.0), "Spine1": (4.0, -10.0, 8.0),
         "LeftArm": (-60.0, 25.0, 10.0), "LeftForeArm": (15.0, 70.0, 0.0), "LeftHand": (10.0, -20.0, 30.0),
         "RightArm": (60.0, -25.0, 10.0), "RightForeArm": (-15.0, -70.0, 0.0), "RightHand": (-10.0, 20.0, 30.0)}


# --- BVH reading ----------------------------------------------------------------------------

@pytest.mark.parametrize("clip, frames", [(SWORD, 1033), (KARATE, 1800), (WALK, 994)])
def test_shipped_clips_parse_as_documented(clip, frames):
    m = read_bvh(shipped_dir() / f"{clip}.bvh")
    assert m.frames == frames and m.values.shape == (frames, 96)
    assert m.frame_time == pytest.approx(0.0083333)
    assert sum(len(j.channels) for j in m.joints) == 96
    assert len([j for j in m.joints if not j.is_end_site]) == 31


def test_shipped_folder_is_found_without_shared_and_keeps_the_credit():
    d = shipped_dir()
    assert Path(__file__).resolve().parents[1] / "evo" / "data" / "mocap" == d.resolve()
    assert [p.stem for p in shipped_clips()] == sorted([SWORD, WALK, KARATE])
    assert "obtained from mocap.cs.cmu.edu" in (d / "SOURCES.md").read_text()


def test_per_joint_rotation_order_and_units():
    m = read_bvh(shipped_dir() / f"{WALK}.bvh")
    j = m.joints[m.index("LeftShoulder")]
    assert j.channels == ("Zrotation", "Xrotation", "Yrotation")
    assert np.linalg.norm(m.joints[m.index("LeftElbow")].offset) == pytest.approx(4.25106 * CMU_UNIT)
    w = bvh_fk(m, slice(0, 3))
    k = m.index("LeftShoulder")
    v = m.values[:3, j.first_channel:j.first_channel + 3]
    local = rotation_matrix("z", v[:, 0]) @ rotation_matrix("x", v[:, 1]) @ rotation_matrix("y", v[:, 2])
    np.testing.assert_allclose(w.rotations[:, k], w.rotations[:, j.parent] @ local, atol=1e-12)
    # The elbow sits one (rotated) offset from the shoulder.
    e = m.index("LeftElbow")
    np.testing.assert_allclose(np.linalg.norm(w.positions[:, e] - w.positions[:, k], axis=1), 4.25106 * CMU_UNIT)
    assert read_bvh(shipped_dir() / f"{WALK}.bvh", scale=1.0).joints[e].offset[1] == pytest.approx(-4.25106)


def test_rotation_matrix_is_right_handed():
    np.testing.assert_allclose(rotation_matrix("z", 90.0) @ [1.0, 0, 0], [0, 1.0, 0], atol=1e-12)
    np.testing.assert_allclose(rotation_matrix("x", 90.0) @ [0, 1.0, 0], [0, 0, 1.0], atol=1e-12)
    np.testing.assert_allclose(rotation_matrix("y", 90.0) @ [0, 0, 1.0], [1.0, 0, 0], atol=1e-12)


# --- bad input ------------------------------------------------------------------------------

def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines()


def test_truncated_hierarchy(tmp_path):
    good = write_bvh(tmp_path / "good.bvh", STILL, frames=5)
    bad = tmp_path / "cut.bvh"
    bad.write_text("\n".join(_lines(good)[:30]) + "\n")
    with pytest.raises(MocapError, match=r"cut\.bvh, line 30: truncated"):
        read_bvh(bad)


def test_truncated_motion(tmp_path):
    good = write_bvh(tmp_path / "good.bvh", STILL, frames=10)
    bad = tmp_path / "short.bvh"
    lines = _lines(good)
    bad.write_text("\n".join(lines[:-4]) + "\n")
    with pytest.raises(MocapError, match=r"short\.bvh, line \d+: truncated: Frames says 10 but the file has 6 rows"):
        read_bvh(bad)
    # Cut inside a row: the last row is short, and its line is named.
    bad.write_text("\n".join(lines[:-1]) + "\n" + lines[-1][: len(lines[-1]) // 2])
    with pytest.raises(MocapError, match=rf"short\.bvh, line {len(lines)}: frame 9 has \d+ values"):
        read_bvh(bad)


def test_row_with_wrong_number_of_values(tmp_path):
    good = write_bvh(tmp_path / "good.bvh", STILL, frames=6)
    lines = _lines(good)
    k = len(lines) - 3
    lines[k] += " 1.0"
    bad = tmp_path / "extra.bvh"
    bad.write_text("\n".join(lines) + "\n")
    n = sum(len(j.channels) for j in read_bvh(good).joints)
    with pytest.raises(MocapError, match=rf"extra\.bvh, line {k + 1}: frame 3 has {n + 1} values, the hierarchy "
                                         rf"declares {n} channels"):
        read_bvh(bad)


@pytest.mark.parametrize("text", ["0", "-0.01", "abc"])
def test_non_positive_frame_time(tmp_path, text):
    bad = write_bvh(tmp_path / "ft.bvh", STILL, frames=5, frame_time_text=text)
    line = next(i + 1 for i, s in enumerate(_lines(bad)) if s.startswith("Frame Time"))
    with pytest.raises(MocapError, match=rf"ft\.bvh, line {line}: Frame Time must be"):
        read_bvh(bad)


@pytest.mark.parametrize("naming", ["motionbuilder", "3dsmax"])
def test_missing_arm_joint(tmp_path, naming):
    path = write_bvh(tmp_path / "onearm.bvh", frames=5, naming=naming, arms=("Left",))
    m = read_bvh(path)
    find_arm(m, "left")
    with pytest.raises(MocapError, match=r"onearm\.bvh: missing arm joint: neither RightForeArm .* nor RightElbow"):
        find_arm(m, "right")
    with pytest.raises(MocapError, match="onearm.bvh"):
        MocapSpec(str(path), arm="right").simulate()


def test_missing_wrist_is_named(tmp_path):
    path = write_bvh(tmp_path / "a.bvh", frames=5)
    path.write_text(path.read_text().replace("LeftHand", "LeftPaw"))
    with pytest.raises(MocapError, match=r"a\.bvh: missing arm joint 'LeftHand'"):
        find_arm(read_bvh(path), "left")


def test_mocap_errors_are_evo_errors_and_reach_the_cli(tmp_path, capsys):
    assert issubclass(MocapError, EvoError)
    bad = write_bvh(tmp_path / "ft.bvh", STILL, frames=5, frame_time_text="0")
    assert main(["simulate", "--mocap", str(bad), "-o", str(tmp_path / "x.csv")]) == 2
    assert "ft.bvh, line" in capsys.readouterr().err
    assert not (tmp_path / "x.csv").exists()


# --- the model chain and the analytic fit ---------------------------------------------------

def _poses(n: int = 200, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    x = rng.uniform(-2.5, 2.5, (n, 7))
    x[:, 1] = rng.uniform(0.1, 3.0, n)
    x[:, 3] = rng.uniform(0.1, 3.0, n)
    x[:, 5] = rng.uniform(-1.45, 1.45, n)
    return x


def test_chain_is_the_model_chain():
    x = _poses()
    g = ArmGeometry().scaled(0.28, 0.19)
    e, w, h = chain(x, g.upper_arm, g.forearm)
    pose = forward_kinematics(x, g)
    np.testing.assert_allclose(pose.ends[:, 0], e, atol=1e-12)
    np.testing.assert_allclose(pose.ends[:, 1], w, atol=1e-12)
    np.testing.assert_allclose(pose.frames[:, 2], h @ _RZ90, atol=1e-12)


def test_solve_inverts_the_chain_and_branches_are_equivalent():
    x = _poses()
    e, w, h = chain(x, 0.3, 0.27)
    y = solve(e, w, h)
    np.testing.assert_allclose(np.angle(np.exp(1j * (y - x))), 0.0, atol=1e-9)
    cand, pens = branches(x)
    assert pens[0] == 0 and np.all(pens[1:] > 0)
    for b in range(8):
        e2, w2, h2 = chain(cand[:, b], 0.3, 0.27)
        np.testing.assert_allclose(np.hstack([e2, w2, h2.reshape(-1, 9)]), np.hstack([e, w, h.reshape(-1, 9)]),
                                   atol=1e-12)


def test_repair_hand_removes_a_one_frame_flip():
    t = np.linspace(0, 1, 121)
    hand = np.stack([np.eye(3)] * len(t))
    c, s = np.cos(t), np.sin(t)
    hand[:, 0, 0], hand[:, 0, 2], hand[:, 2, 0], hand[:, 2, 2] = c, s, -s, c  # a slow turn
    glitch = hand.copy()
    glitch[60] = glitch[60] @ np.diag([-1.0, -1.0, 1.0])  # a π flip for one frame
    out, bad = repair_hand(glitch)
    assert bad.tolist() == [k == 60 for k in range(len(t))]
    np.testing.assert_allclose(out, hand, atol=1e-6)


# --- torso frame, mirroring, still clips ----------------------------------------------------

@pytest.mark.parametrize("naming", ["motionbuilder", "3dsmax"])
def test_rest_pose_is_the_models_zero_pose(tmp_path, naming):
    """The synthetic T-pose (arms out, thumbs forward): elbow at (0, l1, 0), hand frame = identity,
    both arms (the right one mirrored), whatever the torso does."""
    path = write_bvh(tmp_path / "t.bvh", {"Hips": (3.0, 15.0, 1.0, 40.0, 20.0, -10.0)}, frames=5, naming=naming)
    m = read_bvh(path)
    for side in ("left", "right"):
        tr = arm_track(m, side)
        assert tr.joints.naming == naming
        np.testing.assert_allclose(tr.elbow, np.tile([0.0, 5.0 * CMU_UNIT, 0.0], (5, 1)), atol=1e-12)
        np.testing.assert_allclose(tr.wrist, np.tile([0.0, 8.6 * CMU_UNIT, 0.0], (5, 1)), atol=1e-12)
        np.testing.assert_allclose(tr.hand, np.tile(np.eye(3), (5, 1, 1)), atol=1e-12)


def test_right_arm_is_the_mirrored_left_arm(tmp_path):
    m = read_bvh(write_bvh(tmp_path / "still.bvh", STILL, frames=20))
    left, right = (fit_arm(arm_track(m, s)) for s in ("left", "right"))
    np.testing.assert_allclose(right.track.elbow, left.track.elbow, atol=1e-12)
    np.testing.assert_allclose(right.track.hand, left.track.hand, atol=1e-12)
    np.testing.assert_allclose(np.angle(np.exp(1j * (right.angles - left.angles))), 0.0, atol=1e-9)
    # The pose is not one that mirroring leaves alone: the elbow is well off the Y = 0 plane.
    assert left.track.elbow[0, 1] > 0.05


def test_still_clip_reads_one_g(tmp_path):
    path = write_bvh(tmp_path / "still.bvh", STILL, frames=150)  # 1.24 s at 120 fps
    for arm in ("left", "right"):
        sc = MocapSpec(str(path), arm=arm, seed=3).simulate()
        assert len(sc) == 42
        np.testing.assert_allclose(sc.frames.rates, 0.0, atol=1e-9)
        np.testing.assert_allclose(np.linalg.norm(sc.frames.readings, axis=2), 9.81, atol=1e-9)
        # Quantised: each axis within half a count (0.153 m/s²) of the exact reading.
        assert np.abs(sc.frames.observed - sc.frames.readings).max() <= 0.5 * 9.81 / 32 + 1e-9
        norm = np.linalg.norm(sc.frames.observed, axis=2)
        assert np.abs(norm - 9.81).max() < 0.27
        speed = clip_speed(MocapSpec(str(path), arm=arm))
        assert speed["wrist_rms"] < 1e-9 and speed["angular_p95"] < 1e-9


# --- real clips: fit, smoothing, re-simulation ----------------------------------------------

@pytest.mark.parametrize("clip", [SWORD, WALK, KARATE])
@pytest.mark.parametrize("arm", ["left", "right"])
def test_fitted_tracks_are_continuous_and_accurate(clip, arm):
    spec = MocapSpec(clip, arm=arm)
    fit = spec.fit()
    # Measured: at most 0.69 rad between 120 fps frames (the walk's right arm passing by the
    # a2 = 0 singularity); a 2π or branch jump would show as about π or more.
    assert np.abs(np.diff(fit.angles, axis=0)).max() < 1.0
    r = fit.residuals()
    # Exact except at least-squares frames near singularities (measured: mean <= 0.41 mm,
    # max <= 30 mm of elbow; hand <= 0.008 rad).
    assert r["elbow_error_mean"] < 1e-3 and r["wrist_error_mean"] < 1e-3 and r["hand_error_mean"] < 1e-3
    assert r["elbow_error_max"] < 0.04 and r["wrist_error_max"] < 0.04 and r["hand_error_max"] < 0.02
    assert fit.refit < 0.05 * len(fit.angles)
    sc = replace(spec, start=2.0, end=5.0).simulate()
    assert np.abs(np.diff(sc.frames.angles, axis=0)).max() < 1.5


def test_resimulated_clip_reproduces_its_elbow_and_wrist():
    """Scenario angles (smoothed, at jittered frame times) put the elbow and wrist where the
    clip has them, in the torso frame. Measured over the whole clip after 6 Hz smoothing:
    mean 1.3-1.8 mm, max 14 mm; the tolerance allows twice that (plus the linear
    interpolation of the 120 fps clip positions)."""
    spec = MocapSpec(SWORD, arm="right", start=1.0, end=6.0, jitter=0.2, seed=4)
    sc = spec.simulate()
    fit = spec.fit()
    t = 1.0 + sc.frames.t
    assert np.all(np.diff(sc.frames.t) > 0) and sc.frames.t[-1] <= 5.0
    ends = forward_kinematics(sc.frames.angles, sc.geometry).ends
    for k, clip_points in ((0, fit.track.elbow), (1, fit.track.wrist)):
        ref = np.stack([np.interp(t, fit.track.t, clip_points[:, i]) for i in range(3)], axis=1)
        err = np.linalg.norm(ends[:, k] - ref, axis=1)
        assert err.mean() < 0.004 and err.max() < 0.03
    res = smoothing_residuals(spec)
    assert res["wrist_mean"] < 0.004 and res["hand_mean"] < 0.05


def test_readings_are_the_models_readings_of_the_fitted_angles():
    spec = MocapSpec(KARATE, arm="left", start=2.0, end=4.0, noise=NoiseSpec(quantise=False))
    sc = spec.simulate()
    f, g = sc.frames, sc.geometry
    assert g.side == "left" and g.upper_arm == pytest.approx(spec.fit().track.upper_arm)
    expected = readings_from_motion(forward_kinematics(f.angles, g).frames, sensor_jets(f.angles, f.rates, f.accels, g)[2])
    np.testing.assert_allclose(f.readings, expected, atol=1e-9)
    np.testing.assert_allclose(f.observed, f.readings, atol=1e-12)
    # Rates and accelerations are the splines' exact derivatives (checked by central differences).
    splines = angle_splines(str(spec.path), "left", spec.scale, spec.smoothing)
    h = 1e-4
    up, _, _ = evaluate_splines(splines, 2.0 + f.t + h)
    down, _, _ = evaluate_splines(splines, 2.0 + f.t - h)
    np.testing.assert_allclose(f.rates, (up - down) / (2 * h), rtol=1e-5, atol=1e-4)
    h = 1e-6  # accelerations: central differences of the (C¹) rate splines
    _, up, _ = evaluate_splines(splines, 2.0 + f.t + h)
    _, down, _ = evaluate_splines(splines, 2.0 + f.t - h)
    assert np.all(np.abs((up - down) / (2 * h) - f.accels) <= 1e-3 * (1.0 + np.abs(f.accels)))


def test_mocap_spec_interface_and_determinism():
    spec = MocapSpec(SWORD, arm="left", start=0.5, end=2.0, jitter=0.1, seed=9,
                     noise=NoiseSpec(idle_noise=1.0, zero_offset=2.0, mount_shift=0.01, mount_tilt=0.02))
    assert spec.kind == "mocap" and spec.group == "mocap" and spec.label == f"{SWORD}-left@0.5-2"
    assert hash(spec) == hash(replace(spec)) and spec.key() == replace(spec, name="x").key()
    assert spec.key() != replace(spec, seed=10).key()
    a, b = spec.simulate(), spec.simulate()
    for name in ("t", "observed", "angles", "rates", "accels", "readings", "counts"):
        assert np.array_equal(getattr(a.frames, name), getattr(b.frames, name))
    c = replace(spec, seed=10).simulate()
    assert np.array_equal(a.frames.angles[0], c.frames.angles[0]) and not np.array_equal(a.frames.counts, c.frames.counts)
    with pytest.raises(MocapError, match="past the clip's end"):
        replace(spec, end=100.0).simulate()
    for bad in (dict(arm="both"), dict(start=3.0, end=2.0), dict(jitter=0.5), dict(dt=0.0), dict(smoothing=0.0)):
        with pytest.raises(MocapError):
            replace(spec, **bad)


def test_speed_statistics_compare_with_the_regimes():
    # A fixed-T simulated scenario has an equivalent movement time near its own T.
    st = clip_speed(ScenarioSpec(seed=5, movement_time=0.5, duration=60.0))
    assert 0.4 < st["T_eq_wrist"] < 0.62 and 0.4 < st["T_eq_angular"] < 0.62
    fast, slow = (clip_speed(ScenarioSpec(seed=6, regime=r, duration=30.0)) for r in ("fast", "slow"))
    assert fast["wrist_rms"] > 2.5 * slow["wrist_rms"]
    # Karate is faster than the swordplay's guard arm (measured: T_eq 0.52 s against 1.43 s).
    assert clip_speed(MocapSpec(KARATE, arm="left"))["T_eq_wrist"] < 0.8 < clip_speed(MocapSpec(SWORD, arm="left"))["T_eq_wrist"]


# --- the scenario set and the CLI -----------------------------------------------------------

def test_mocap_scenario_set(tmp_path):
    specs = scenario_set("mocap")
    assert [s.label for s in specs] == [f"mocap-{c}-{a}" for c in sorted([SWORD, WALK, KARATE]) for a in ("left", "right")]
    seeds = {s.seed for s in specs}
    assert len(seeds) == 6 and all(70_000 <= s < 80_000 for s in seeds)
    others = {s.seed for name in ("train", "heldout", "sweep") for r in ("fast", "slow", "all")
              for s in scenario_set(name, r, count=3, duration=1.0)}
    assert not seeds & others
    write_bvh(tmp_path / "still.bvh", STILL, frames=40)
    mine = scenario_set("mocap", folder=str(tmp_path))
    assert [s.arm for s in mine] == ["left", "right"] and mine[0].path == (tmp_path / "still.bvh").resolve()
    with pytest.raises(MocapError, match="none: no such folder"):
        scenario_set("mocap", folder=str(tmp_path / "none"))
    (tmp_path / "empty").mkdir()
    with pytest.raises(MocapError, match="empty: no .bvh files"):
        scenario_set("mocap", folder=str(tmp_path / "empty"))


def test_cli_simulate_mocap(tmp_path, capsys):
    out = tmp_path / "sword.parquet"
    assert main(["simulate", "--mocap", SWORD, "--arm", "right", "--start", "1", "--end", "2", "--seed", "2",
                 "--idle-noise", "1", "--jitter", "0.1", "-o", str(out)]) == 0
    assert "34 frames" in capsys.readouterr().out
    frames = read_frames(out)
    spec = MocapSpec(SWORD, arm="right", start=1.0, end=2.0, seed=2, jitter=0.1, noise=NoiseSpec(idle_noise=1.0))
    expected = spec.simulate().frames
    assert np.array_equal(frames.counts, expected.counts)
    np.testing.assert_allclose(frames.angles, expected.angles)


def test_cli_evaluate_mocap_prints_every_clip(tmp_path, capsys):
    config = Path(__file__).resolve().parents[1] / "runs" / "handset" / "thesis_initial.toml"
    assert main(["evaluate", "--config", str(config), "--scenarios", "mocap"]) == 0
    text = capsys.readouterr().out
    for clip in (SWORD, WALK, KARATE):
        for arm in ("left", "right"):
            assert f"== mocap / mocap-{clip}-{arm}:" in text
    assert "== mocap / pooled: 6 clip arms" in text
    assert text.count("positions_mae: thesis_initial") == 7
    # Another folder, and the long table written.
    write_bvh(tmp_path / "still.bvh", STILL, frames=130)
    out = tmp_path / "t.csv"
    assert main(["evaluate", "--baseline", "zeros", "--scenarios", "mocap", "--mocap-dir", str(tmp_path),
                 "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "mocap-still-left" in text and "mocap-still-right" in text and SWORD not in text
    import pandas as pd
    table = pd.read_csv(out)
    assert set(table.regime) == {"mocap-still-left", "mocap-still-right", "pooled"}
    assert main(["evaluate", "--baseline", "zeros", "--scenarios", "train", "--mocap-dir", str(tmp_path)]) == 2
