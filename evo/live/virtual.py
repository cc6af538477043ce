"""The hardware double: a virtual WiiMote speaking the real bytes (issue 8 item 2).

:class:`VirtualWiimote` has the methods of ``hid.device`` that :mod:`evo.live.driver`
uses and answers like a unit (byte layouts in :mod:`evo.live.protocol`): it lights LEDs,
answers calibration reads (0x17) with 0x21 replies carrying a real-format block of its own
zero and 1 g points, and once sent ``[0x12, 0x04, 0x31]`` streams 0x31 reports at about
100 Hz. Each report is the scenario's exact reading (:mod:`evo.live.truth`, the
simulator's sensor model) for the unit's role, turned into the unit's own axes
(:mod:`evo.live.axes`), through its own calibration to 10-bit counts (Y and Z lose bit 0,
as on the device), with idle noise from the scenario's noise spec (its 8-bit-count
standard deviation scaled to the unit's 1 g step).

Imperfections, all from one seed: ``clock_offset`` (the scenario's time 0 is that many
seconds after the unit starts streaming), ``drift_ppm`` (the unit's motion runs that much
fast against the host clock: truth time = (host − offset)(1 + drift)), delivery latency
with jitter, dropped reports, one unsolicited status report at ``status_at`` (streaming
stops until the mode is re-sent, as on the device), a silent stop at ``mute_at`` (as if
that status report were lost), an unplug at ``unplug_at`` (every call fails until the
unit is opened again after ``replug_after`` seconds; None: gone), calibration reads
answered with an error nibble (``read_error``) or not at all (``silent``).

**MotionPlus** (issue 13; bytes in :mod:`evo.live.motionplus`). A unit playing a spec with
gyros (``spec.gyro`` set, and ``motionplus``) has an M+: it answers 0xA600FA with the
inactive identifier and 0xA60020 with Dolphin's nominal calibration, acknowledges register
writes (0x22), activates on 0x55 → 0xA600F0 then 0x04 → 0xA600FE (then answers 0xA400FA
with the active identifier and sends a status report with the extension bit, stopping the
stream until the mode is re-sent, as wiibrew says), and in mode 0x35 puts the scenario's
gyro counts (:func:`render_gyro`: the simulator's MotionPlus model of the truth's exact
rates, with the spec's bias, drift and noise from a stream of its own, in the unit's device
axes) in the first 6 extension bytes. Faults: ``mp_silent`` (it claims an M+, activates,
but its 0x35 reports carry no M+ data: ``is_mp_data`` 0), ``mp_unplug_at`` (the M+ is pulled
out at that time: a status report with the extension bit clear, extension bytes empty;
plugged back after ``mp_replug_after`` seconds, inactive again: a status report with the
bit set, and M+ data only once re-activated).

Clocks: :class:`RealClock` sleeps; :class:`SimClock` only advances a number, so tests and
benches run a minute of streaming in a second.

(About 470 lines: one device, its hid.device interface and its insides, the MotionPlus's registers
and stream among them, kept together: every part reads and changes the same state.)
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from evo.arm.geometry import SENSOR_NAMES
from evo.arm.gyro import counts_from_rate
from evo.arm.sensor import G
from evo.live import motionplus as mp
from evo.live import protocol as p
from evo.live.axes import gyro_counts_to_device, to_device
from evo.live.truth import Truth, truth_of_spec


class RealClock:
    """The host's monotonic clock."""

    def now(self) -> float:
        return time.monotonic()

    def sleep(self, dt: float) -> None:
        if dt > 0:
            time.sleep(dt)


class SimClock:
    """A simulated clock: ``sleep`` advances it at once."""

    def __init__(self, start: float = 1000.0) -> None:
        self.t = float(start)

    def now(self) -> float:
        return self.t

    def sleep(self, dt: float) -> None:
        if dt > 0:
            self.t += dt


@dataclass(frozen=True)
class VirtualSettings:
    """How one virtual unit deviates from a perfect one (times in seconds)."""

    rate: float = 100.0
    clock_offset: float = 0.0
    drift_ppm: float = 0.0
    latency: float = 0.002
    jitter: float = 0.001
    drop: float = 0.0
    status_at: float | None = None
    unplug_at: float | None = None
    replug_after: float | None = None
    bad_blocks: tuple[int, ...] = ()
    silent: bool = False
    read_error: int = 0
    mute_at: float | None = None
    seed: int = 0
    motionplus: bool = True
    mp_silent: bool = False
    mp_unplug_at: float | None = None
    mp_replug_after: float | None = None


def draw_calibration(rng: np.random.Generator) -> p.Calibration:
    """A unit's zero and 1 g points around the nominal ones (wiibrew's sample blocks: zero
    about 0x208, 1 g about 105 counts above)."""
    zero = rng.integers(496, 529, size=3)
    step = rng.integers(98, 111, size=3)
    return p.Calibration(tuple(int(v) for v in zero), tuple(int(v) for v in zero + step))


def render_counts(truth: Truth, role: str, side: str, mount: str, cal: p.Calibration, t: np.ndarray,
                  noise_counts: float, rng: np.random.Generator) -> np.ndarray:
    """10-bit counts (N, 3) a unit in ``role`` reports at truth times ``t`` (Y, Z bit 0 cleared)."""
    model = truth.readings(t, side)[:, SENSOR_NAMES.index(role), :]
    raw = cal.to_counts(to_device(model, side, mount) / G)
    if noise_counts > 0:
        raw = raw + rng.normal(0.0, noise_counts, size=raw.shape)
    c = np.clip(np.floor(raw + 0.5), 0, 1023).astype(np.int64)
    c[:, 1:] &= ~1
    return c


@dataclass
class GyroNoise:
    """One unit's MotionPlus error state (the simulator's :func:`evo.fitness.scenario.sense_gyro`
    model, carried across the double's chunks): a per-axis bias, a random walk, white noise."""

    spec: object
    rng: np.random.Generator
    bias: np.ndarray = field(default_factory=lambda: np.zeros(3))
    walk: np.ndarray = field(default_factory=lambda: np.zeros(3))
    last_t: float | None = None

    def __post_init__(self) -> None:
        deg = np.pi / 180.0
        self.bias = self.rng.uniform(-1.0, 1.0, size=3) * self.spec.zero_offset * deg

    def error(self, t: np.ndarray) -> np.ndarray:
        """The error (N, 3) rad/s added at times ``t`` (increasing, after every earlier call)."""
        deg = np.pi / 180.0
        n = len(t)
        err = np.broadcast_to(self.bias, (n, 3)).copy()
        if self.spec.drift > 0 and n:
            prev = t[0] if self.last_t is None else self.last_t
            dt = np.maximum(np.diff(np.concatenate([[prev], t])), 0.0)
            steps = self.rng.normal(0.0, 1.0, size=(n, 3)) * np.sqrt(dt)[:, None] * self.spec.drift * deg
            walk = self.walk + np.cumsum(steps, axis=0)
            self.walk = walk[-1].copy()
            err += walk
        if self.spec.noise > 0:
            err += self.rng.normal(0.0, self.spec.noise * deg, size=(n, 3))
        if n:
            self.last_t = float(t[-1])
        return err


def render_gyro(truth: Truth, role: str, side: str, mount: str, t: np.ndarray,
                noise: GyroNoise | None = None) -> tuple[np.ndarray, np.ndarray]:
    """14-bit M+ counts (N, 3) and slow flags in the unit's device order (pitch, roll, yaw)
    at truth times ``t``: the exact rates of the truth in the model's sensor frame, plus
    ``noise``, through :func:`evo.arm.gyro.counts_from_rate`, then into device axes."""
    w = truth.angular_velocity(t, side)[:, SENSOR_NAMES.index(role), :]
    if noise is not None:
        w = w + noise.error(np.asarray(t, dtype=float))
    counts, slow = counts_from_rate(w)
    return gyro_counts_to_device(counts, side, mount), slow  # the map is diagonal: flags stay


@dataclass
class VirtualWiimote:
    """A virtual unit playing ``spec`` (a ScenarioSpec or MocapSpec) in ``role``.

    Args:
        spec: what it plays (the spec's noise gives the idle noise and mount errors).
        role: "upper", "fore" or "hand": which of the scenario's sensors it is.
        side, mount: how it is strapped (:mod:`evo.live.axes`).
        settings: its imperfections.
        clock: a :class:`RealClock` or a :class:`SimClock` shared by every unit of a session.
        path, serial: what ``hid.enumerate`` would list.
    """

    spec: object
    role: str
    side: str = "left"
    mount: str = "along"
    settings: VirtualSettings = field(default_factory=VirtualSettings)
    clock: object = field(default_factory=RealClock)
    path: bytes = b"virtual:0"
    serial: str = "00:00:00:00:00:00"
    truth: Truth | None = None

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(np.random.SeedSequence([self.settings.seed, 0x317]))
        self.calibration = draw_calibration(self.rng)
        self.truth = self.truth or truth_of_spec(self.spec)
        idle = getattr(getattr(self.spec, "noise", None), "idle_noise", 0.0)
        step = np.mean(np.subtract(self.calibration.one_g, self.calibration.zero))
        self.noise_counts = idle * step / 32.0  # the 8-bit noise spec in g, on this unit's scale
        self.opened = False
        self.nonblocking = False
        self.streaming = False
        self.origin: float | None = None  # host time the unit started (first open)
        self.next_k = 0
        self.queue: list[tuple[float, bytes]] = []
        self.status_sent = False
        self.muted = False
        self.unplugged = False
        self.writes: list[bytes] = []
        self.leds = 0
        self.emitted = 0
        self.delivered = 0
        self.dropped = 0
        self.mode = p.REPORT_ACCEL
        gyro = getattr(self.spec, "gyro", None)
        self.has_mp = bool(self.settings.motionplus and gyro is not None)
        self.mp_noise = GyroNoise(gyro, np.random.default_rng(np.random.SeedSequence([self.settings.seed, 0x6779]))) \
            if self.has_mp else None
        self.mp_initialised = False
        self.mp_active = False
        self.mp_plugged = self.has_mp
        self.mp_unplug_sent = False
        self.mp_replug_sent = False

    # --- the hid.device interface -----------------------------------------------------

    def open_path(self, path: bytes) -> None:
        now = self.clock.now()
        if self.origin is None:
            self.origin = now
        s = self.settings
        if self.unplugged or self._gone(now):
            back = s.replug_after is not None and now >= self.origin + s.unplug_at + s.replug_after
            if not back:
                raise OSError("open failed")
            self.unplugged, self.queue, self.streaming = False, [], False
            self.replugged = True
            self.mp_active = self.mp_initialised = False  # a power cycle: the M+ is inactive again
            self.mode = p.REPORT_ACCEL
            self.next_k = int(np.ceil((now - self.origin) * s.rate))
        self.opened = True

    def set_nonblocking(self, value: int | bool) -> int:
        self._check()
        self.nonblocking = bool(value)
        return 0

    def get_serial_number_string(self) -> str:
        self._check()
        return self.serial

    def close(self) -> None:
        self.opened = False

    def write(self, data) -> int:
        self._check()
        now = self.clock.now()
        self._generate(now)
        b = bytes(data)
        self.writes.append(b)
        if b[:1] == b"\x11":
            self.leds = b[1] & 0xF0
        elif b[:1] == b"\x12" and len(b) >= 3 and b[2] in (p.REPORT_ACCEL, mp.REPORT_ACCEL_EXT) and b[1] & 0x04:
            self.streaming = True
            self.mode = b[2]
            self.next_k = max(self.next_k, int(np.ceil((now - self.origin) * self.settings.rate)))
        elif b[:1] == b"\x17" and len(b) >= 7 and not self.settings.silent:
            address = (b[2] << 16) | (b[3] << 8) | b[4]
            size = (b[5] << 8) | b[6]
            if b[1] & mp.SPACE_REGISTERS:
                data, error = self._register(address, size)
            else:
                error = self.settings.read_error
                data = b"" if error else self._memory(address, size)
            self._push(now + self.settings.latency, p.read_reply(address & 0xFFFF, data, error))
        elif b[:1] == bytes([mp.REPORT_WRITE]) and len(b) >= 7 and not self.settings.silent:
            self._write_register(now, (b[2] << 16) | (b[3] << 8) | b[4], b[6:6 + max(b[5], 1)])
        return len(b)

    def read(self, max_length: int, timeout_ms: int = 0) -> list[int]:
        self._check()
        now = self.clock.now()
        self._generate(now)
        if not self.queue or self.queue[0][0] > now:
            if self.nonblocking and timeout_ms == 0:
                return []
            wait = timeout_ms / 1000.0 if timeout_ms > 0 else 1.0  # a blocking read: at most 1 s here
            nxt = self._next_arrival(now + wait)
            self.clock.sleep(min(nxt, now + wait) - now)
            now = self.clock.now()
            self._check()
            self._generate(now)
            if not self.queue or self.queue[0][0] > now:
                return []
        _, report = self.queue.pop(0)
        if report[0] in (p.REPORT_ACCEL, mp.REPORT_ACCEL_EXT):
            self.delivered += 1
        return list(report[:max_length])

    # --- the unit's insides ----------------------------------------------------------

    def _gone(self, now: float) -> bool:
        s = self.settings
        if s.unplug_at is None or self.origin is None or getattr(self, "replugged", False):
            return False
        return now >= self.origin + s.unplug_at

    def _check(self) -> None:
        now = self.clock.now()
        if self._gone(now):
            self.unplugged = True
        if self.unplugged:
            raise OSError("read error" if self.opened else "open failed")
        if not self.opened:
            raise ValueError("not open")

    def _memory(self, address: int, size: int) -> bytes:
        eeprom = bytearray(0x30)
        for a in (p.CALIBRATION_ADDRESS, p.CALIBRATION_COPY_ADDRESS):
            block = bytearray(p.calibration_block(self.calibration))
            if a in self.settings.bad_blocks:
                block[9] ^= 0x5A
            eeprom[a:a + 10] = block
        return bytes(eeprom[address:address + size])

    def _register(self, address: int, size: int) -> tuple[bytes, int]:
        """A read of the control registers: the M+'s identifiers and calibration, or error 8
        (no such address) where nothing answers."""
        inactive = self.mp_plugged and not self.mp_active
        if address == mp.ID_ADDRESS and inactive:
            return mp.ID_INACTIVE[:size], 0
        if address == mp.EXT_ID_ADDRESS and self.mp_plugged and self.mp_active:
            return mp.ID_ACTIVE[:size], 0
        cal = mp.calibration_block(mp.NOMINAL_CALIBRATION)
        lo = mp.CALIBRATION_ADDRESS
        if inactive and lo <= address and address + size <= lo + mp.CALIBRATION_SIZE:
            return cal[address - lo:address - lo + size], 0
        lo = mp.ACTIVE_CALIBRATION_ADDRESS  # active: the same registers at 0xA4
        if self.mp_plugged and self.mp_active and lo <= address and address + size <= lo + mp.CALIBRATION_SIZE:
            return cal[address - lo:address - lo + size], 0
        return b"", 8

    def _write_register(self, now: float, address: int, data: bytes) -> None:
        """0x55 → 0xA600F0 initialises the M+, then 0x04 → 0xA600FE activates it: a status
        report with the extension bit follows and the stream stops until the mode is re-sent."""
        error = 0
        if address == mp.INIT_ADDRESS and data[:1] == bytes([mp.INIT_VALUE]) and self.mp_plugged:
            self.mp_initialised = True
        elif address == mp.MODE_ADDRESS and data[:1] == bytes([mp.MODE_VALUE]) and self.mp_initialised:
            self._emit_until(now)
            self.mp_active = True
            self.streaming = False
            self._push(now + 2 * self.settings.latency, p.status_report(leds=self.leds, extension=True))
        elif not self.mp_plugged:
            error = 7
        self._push(now + self.settings.latency, mp.ack_report(mp.REPORT_WRITE, error))

    def _mp_events(self, now: float) -> None:
        """The M+ pulled out at ``mp_unplug_at`` and plugged back after ``mp_replug_after``."""
        s = self.settings
        if not self.has_mp or s.mp_unplug_at is None:
            return
        at = self.origin + s.mp_unplug_at
        if not self.mp_unplug_sent and now >= at:
            self._emit_until(at)
            self.mp_unplug_sent = True
            self.mp_plugged = self.mp_active = self.mp_initialised = False
            self._push(at + s.latency, p.status_report(leds=self.leds, extension=False))
            self.streaming = False
        if s.mp_replug_after is not None and self.mp_unplug_sent and not self.mp_replug_sent \
                and now >= at + s.mp_replug_after:
            back = at + s.mp_replug_after
            self._emit_until(back)
            self.mp_replug_sent = True
            self.mp_plugged = True  # back, inactive: the host must activate it again
            self._push(back + s.latency, p.status_report(leds=self.leds, extension=True))
            self.streaming = False

    def _push(self, at: float, report: bytes) -> None:
        self.queue.append((at, report))
        self.queue.sort(key=lambda x: x[0])

    def _next_arrival(self, horizon: float) -> float:
        if self.queue:
            return self.queue[0][0]
        if self.streaming:
            return self.origin + self.next_k / self.settings.rate + self.settings.latency
        return horizon

    def _generate(self, now: float) -> None:
        """Emit every report sampled up to ``now`` (each arrives after its latency)."""
        s = self.settings
        if self.origin is None:
            return
        if s.status_at is not None and not self.status_sent and now >= self.origin + s.status_at:
            self._emit_until(self.origin + s.status_at)
            self.status_sent = True
            self._push(self.origin + s.status_at + s.latency, p.status_report(leds=self.leds, extension=self.mp_plugged))
            self.streaming = False  # the device stops streaming until the mode is re-sent
        if s.mute_at is not None and not self.muted and now >= self.origin + s.mute_at:
            self._emit_until(self.origin + s.mute_at)
            self.muted = True
            self.streaming = False  # a lost status report: it stops streaming with no word
        self._mp_events(now)
        self._emit_until(now)

    def _emit_until(self, host_t: float) -> None:
        s = self.settings
        last = int(np.floor((host_t - self.origin) * s.rate + 1e-9))
        if last < self.next_k:
            return
        k = np.arange(self.next_k, last + 1)
        self.next_k = last + 1
        if not self.streaming or s.silent:
            return
        h = self.origin + k / s.rate
        truth_t = (h - self.origin - s.clock_offset) * (1.0 + s.drift_ppm * 1e-6)
        counts = render_counts(self.truth, self.role, self.side, self.mount, self.calibration, truth_t,
                               self.noise_counts, self.rng)
        ext = None
        if self.mode == mp.REPORT_ACCEL_EXT:
            ext = [b"\x00" * 16] * len(k)  # no M+ data (is_mp_data 0): inactive, unplugged or mute
            if self.mp_active and self.mp_plugged and not s.mp_silent:
                gc, gs = render_gyro(self.truth, self.role, self.side, self.mount, truth_t, self.mp_noise)
                ext = [mp.encode_block(mp.MotionPlusData(tuple(int(v) for v in c), tuple(bool(v) for v in f)))
                       for c, f in zip(gc, gs)]
        keep = self.rng.random(len(k)) >= s.drop
        arrive = h + s.latency + np.abs(self.rng.normal(0.0, s.jitter, size=len(k)))
        arrive = np.maximum.accumulate(arrive)  # one link delivers in order
        self.dropped += int(np.sum(~keep))
        for i, (a, c, ok) in enumerate(zip(arrive, counts, keep)):
            if ok:
                report = p.encode_accel(int(c[0]), int(c[1]), int(c[2]))
                if ext is not None:
                    report = mp.encode_report(report, ext[i])
                self.queue.append((float(a), report))
                self.emitted += 1
        self.queue.sort(key=lambda x: x[0])


class VirtualHid:
    """A stand-in for the ``hid`` module listing virtual units (for :func:`find_wiimotes`)."""

    def __init__(self, units: list[VirtualWiimote]) -> None:
        self.units = {u.path: u for u in units}

    def enumerate(self, vendor_id: int = 0, product_id: int = 0) -> list[dict]:
        if vendor_id != p.NINTENDO_VENDOR or product_id != 0x0306:
            return []
        return [{"path": u.path, "vendor_id": vendor_id, "product_id": 0x0306, "serial_number": u.serial}
                for u in self.units.values()]

    def device(self, path: bytes) -> VirtualWiimote:
        return self.units[path]


def virtual_units(spec, side: str, clock, settings: list[VirtualSettings] | None = None,
                  mounts: dict[str, str] | None = None) -> list[VirtualWiimote]:
    """Three units (upper, fore, hand) playing ``spec``, sharing one truth and one clock."""
    truth = truth_of_spec(spec)
    settings = settings or [VirtualSettings(seed=i) for i in range(3)]
    mounts = mounts or {}
    return [VirtualWiimote(spec, role, side=side, mount=mounts.get(role, "along"), settings=st, clock=clock,
                           path=f"virtual:{role}".encode(), serial=f"00:1f:32:00:00:0{i + 1}", truth=truth)
            for i, (role, st) in enumerate(zip(SENSOR_NAMES, settings))]


#: The imperfect session of the issue's acceptance test: different clock offsets, one unit
#: drifting 200 ppm, 2 % dropped reports, one status report, one unplug and re-plug.
def acceptance_settings(seed: int = 0) -> list[VirtualSettings]:
    return [
        VirtualSettings(clock_offset=1.20, drop=0.02, status_at=3.0, seed=seed),
        VirtualSettings(clock_offset=1.23, drift_ppm=200.0, drop=0.02, seed=seed + 1),
        VirtualSettings(clock_offset=1.18, drop=0.02, unplug_at=5.0, replug_after=0.3, seed=seed + 2),
    ]
