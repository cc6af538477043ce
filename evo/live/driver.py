"""The WiiMote driver over hidapi (``import hid``; SPEC §7, thesis "Live experiment").

The driver speaks :mod:`evo.live.protocol` through any object with ``hid.device``'s
methods (``open_path``, ``write``, ``read(n, timeout_ms=...)``, ``set_nonblocking``,
``close``, ``get_serial_number_string``): the real one, or the hardware double
:class:`evo.live.virtual.VirtualWiimote`. hidapi's ``read`` returns a list of ints with the
report ID first, or an empty list when nothing arrived within the timeout, and raises
``OSError``/``ValueError`` when the device is gone (hidapi docs: ``hid_read_timeout``
returns -1 on error).

Opening a unit (:meth:`Wiimote.open`): open by path, light the role's LED, read the
calibration (0x0016, falling back to the copy at 0x0020), then switch on continuous
reporting ``[0x12, 0x04, 0x31]``. An unsolicited status report 0x20 stops the stream
until the reporting mode is sent again, so :meth:`Wiimote.poll` re-sends it at once.

**MotionPlus** (issue 13; bytes and sources in :mod:`evo.live.motionplus`). Before
switching the reporting mode on, :meth:`Wiimote.open` reads 6 bytes at 0xA600FA: the
inactive M+'s identifier ``00 00 A6 20 00 05`` means one is plugged in; the driver then
reads its 32-byte calibration at 0xA60020 (a block that cannot be one: the nominal
calibration, said in :attr:`Wiimote.mp_calibration_source`), writes 0x55 to 0xA600F0 and
0x04 to 0xA600FE, confirms the active identifier ``00 00 A4 20 04 05`` at 0xA400FA, and
reports in mode 0x35 (accelerometer + 16 extension bytes); no M+: mode 0x31, as before.
A status report re-sends the mode (the activation itself sends one); one whose extension
bit is clear while the M+ was active means it was pulled out: the unit goes on in 0x31
(the accelerometer keeps recording) and :attr:`Wiimote.notes` says so; one with the bit
set again re-activates it. Data reports that arrive while the driver waits for a reply are
kept and returned by the next :meth:`Wiimote.poll`, so activating loses no sample.

(A little over 300 lines: one unit's requests, replies and state, the MotionPlus's among them.)
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

from evo.live import motionplus as mp
from evo.live import protocol as p
from evo.live.axes import ROLES
from evo.live.errors import DeviceError

PERMISSION_HINT = ("on Linux the user needs read/write access to /dev/hidraw*: see docs/live.md "
                   "(udev rule for vendor 057e), and pair the remotes over Bluetooth first")


@dataclass(frozen=True)
class DeviceInfo:
    """A WiiMote found by :func:`find_wiimotes`."""

    path: bytes
    product_id: int
    serial: str = ""


def find_wiimotes(hid_module: Any = None) -> list[DeviceInfo]:
    """Every connected WiiMote (vendor 0x057E, product 0x0306 or 0x0330), sorted by path."""
    if hid_module is None:
        import hid as hid_module  # the hidapi package
    found = []
    for product in p.WIIMOTE_PRODUCTS:
        for d in hid_module.enumerate(p.NINTENDO_VENDOR, product):
            found.append(DeviceInfo(path=d["path"], product_id=d["product_id"], serial=d.get("serial_number") or ""))
    return sorted(found, key=lambda d: d.path)


def require_wiimotes(count: int, hid_module: Any = None) -> list[DeviceInfo]:
    """``count`` WiiMotes, or a :class:`DeviceError` saying what was looked for."""
    found = find_wiimotes(hid_module)
    if len(found) < count:
        raise DeviceError(
            f"found {len(found)} WiiMote(s), need {count}: looked for HID vendor 0x057e, products "
            f"0x0306 and 0x0330; {PERMISSION_HINT}")
    return found[:count]


@dataclass
class Sample:
    """One data report: receive time (host clock, s), 10-bit accelerometer counts X, Y, Z
    and, from an active M+, its 14-bit counts and slow flags in device order (pitch, roll,
    yaw; None in a report without M+ data)."""

    t: float
    counts: tuple[int, int, int]
    gyro: tuple[int, int, int] | None = None
    gyro_slow: tuple[bool, bool, bool] | None = None


@dataclass
class Wiimote:
    """One opened unit in a role ("upper", "fore" or "hand").

    Args:
        device: a ``hid.device()`` (or the double), not yet opened.
        path: its hidraw path.
        role: which limb it is strapped to; lights LED 1, 2 or 3.
        clock: the host clock giving receive timestamps (``time.monotonic``).
        timeout: seconds a request (calibration) may take before the unit counts as gone.
    """

    device: Any
    path: bytes
    role: str
    clock: Callable[[], float] = time.monotonic
    timeout: float = 1.0
    serial: str = ""
    calibration: p.Calibration | None = None
    calibration_blocks: dict[int, bytes] = field(default_factory=dict)
    calibration_source: int = 0
    status_reports: int = 0
    rearms: int = 0
    last_kind: str = "none"
    motionplus: bool = True
    mp_present: bool = False
    mp_active: bool = False
    mp_calibration: mp.MotionPlusCalibration | None = None
    mp_calibration_source: str = ""
    mp_blocks: dict[int, bytes] = field(default_factory=dict)
    mp_samples: int = 0
    notes: list[tuple[str, str]] = field(default_factory=list)
    pending: list[Sample] = field(default_factory=list)

    @property
    def name(self) -> str:
        return f"{self.role} WiiMote at {self.path.decode(errors='replace')}"

    def _write(self, report: bytes) -> None:
        try:
            n = self.device.write(list(report))
        except (OSError, ValueError) as exc:
            raise DeviceError(f"{self.name}: write failed ({exc}); the device stopped answering") from None
        if n is not None and n < 0:
            raise DeviceError(f"{self.name}: write failed; the device stopped answering")

    def _read(self, timeout_ms: int) -> list[int]:
        try:
            return self.device.read(32, timeout_ms=timeout_ms)
        except (OSError, ValueError) as exc:
            raise DeviceError(f"{self.name}: read failed ({exc}); the device stopped answering") from None

    def open(self) -> None:
        """Open, light the role's LED, read the calibration, start continuous 0x31 reports."""
        if self.role not in ROLES:
            raise DeviceError(f"{self.path!r}: unknown role {self.role!r}; roles: {', '.join(ROLES)}")
        try:
            self.device.open_path(self.path)
        except (OSError, ValueError) as exc:
            raise DeviceError(f"{self.name}: cannot open ({exc}); {PERMISSION_HINT}") from None
        try:
            self.serial = self.device.get_serial_number_string() or ""
        except (OSError, ValueError):
            self.serial = ""
        self._write(p.led_report(ROLES.index(self.role)))
        self.calibration = self.read_calibration()
        if self.motionplus:
            self.detect_motionplus()
        self._write(self.reporting_mode())
        self.device.set_nonblocking(1)  # poll(0) must never block the recorder's loop

    def reporting_mode(self) -> bytes:
        """0x35 with an active M+, else 0x31."""
        return mp.SET_REPORTING_35 if self.mp_active else p.SET_REPORTING_31

    def _await(self, want: Callable[[list[int]], bool], what: str) -> list[int]:
        """The first report ``want`` accepts within the timeout; data reports meanwhile are kept."""
        deadline = self.clock() + self.timeout
        while self.clock() < deadline:
            r = self._read(20)
            if not r:
                continue
            if want(r):
                return r
            s = self._decode_data(r)
            if s is not None:
                self.pending.append(s)
        raise DeviceError(f"{self.name}: no answer to {what} within {self.timeout:g} s; the device stopped answering")

    def read_register(self, address: int, size: int) -> p.ReadReply:
        """Read up to 16 bytes of the control registers (0x17, space 0x04): the 0x21 reply."""
        self._write(mp.read_register_report(address, size))
        r = self._await(lambda r: r[0] == p.REPORT_READ_DATA and p.decode_read_reply(r).address == address & 0xFFFF,
                        f"the register read at {address:#08x}")
        return p.decode_read_reply(r)

    def write_register(self, address: int, value: int) -> None:
        """Write one byte to a control register (0x16) and wait for its acknowledgement 0x22."""
        self._write(mp.write_register_report(address, bytes([value])))
        r = self._await(lambda r: r[0] == mp.REPORT_ACK and len(r) >= 5 and r[3] == mp.REPORT_WRITE,
                        f"the register write at {address:#08x}")
        if r[4]:
            raise DeviceError(f"{self.name}: register write {value:#04x} at {address:#08x} failed (error {r[4]})")

    def detect_motionplus(self) -> bool:
        """Detect an inactive M+ by its identifier, read its calibration, activate it."""
        reply = self.read_register(mp.ID_ADDRESS, 6)
        if reply.error or bytes(reply.data[:6]) != mp.ID_INACTIVE:
            # already active (hid-wiimote activates an M+ itself when its input devices are
            # opened; or a re-open of a remote that kept power): it answers at 0xA4 now
            active = self.read_register(mp.EXT_ID_ADDRESS, 6)
            self.mp_active = not active.error and bytes(active.data[:6]) == mp.ID_ACTIVE
            if self.mp_active and not self.mp_present:
                self.mp_present = True
                self._read_mp_calibration(mp.ACTIVE_CALIBRATION_ADDRESS)
            return self.mp_active
        self.mp_present = True
        self._read_mp_calibration(mp.CALIBRATION_ADDRESS)
        return self.activate_motionplus()

    def _read_mp_calibration(self, address: int) -> None:
        """The M+'s 32 calibration bytes at ``address``, or the nominal ones (said in a note)."""
        blocks = []
        for a in (address, address + 16):
            r = self.read_register(a, 16)
            blocks.append(bytes(r.data) if not r.error else b"")
            self.mp_blocks[a] = blocks[-1]
        try:
            self.mp_calibration = mp.parse_calibration(b"".join(blocks))
            self.mp_calibration_source = f"{address:#08x}"
        except ValueError as exc:
            self.mp_calibration = mp.NOMINAL_CALIBRATION
            self.mp_calibration_source = f"nominal (the block at {address:#08x} is unusable: {exc})"
            self.notes.append(("mp_calibration", self.mp_calibration_source))

    def activate_motionplus(self) -> bool:
        """0x55 → 0xA600F0, 0x04 → 0xA600FE, then the active identifier at 0xA400FA."""
        self.write_register(mp.INIT_ADDRESS, mp.INIT_VALUE)
        self.write_register(mp.MODE_ADDRESS, mp.MODE_VALUE)
        reply = self.read_register(mp.EXT_ID_ADDRESS, 6)
        self.mp_active = not reply.error and bytes(reply.data[:6]) == mp.ID_ACTIVE
        if not self.mp_active:
            self.notes.append(("mp_inactive", f"the MotionPlus did not activate (identifier at "
                                              f"{mp.EXT_ID_ADDRESS:#08x}: {bytes(reply.data[:6]).hex()})"))
        return self.mp_active

    def _decode_data(self, r: list[int]) -> Sample | None:
        now = self.clock()
        if r[0] == p.REPORT_ACCEL and len(r) >= 6:
            return Sample(now, p.decode_accel(r))
        if r[0] == mp.REPORT_ACCEL_EXT and len(r) >= 22:
            accel, ext = mp.decode_report(r)
            block = mp.decode_block(ext) if self.mp_active else None
            if block is None:  # pass-through, mute or no M+: the accelerometer alone
                return Sample(now, p.decode_accel(accel))
            self.mp_samples += 1
            return Sample(now, p.decode_accel(accel), block.counts, block.slow)
        return None

    def _read_block(self, address: int) -> bytes:
        self._write(p.read_memory_report(address, p.CALIBRATION_SIZE))
        deadline = self.clock() + self.timeout
        while self.clock() < deadline:
            r = self._read(20)
            if not r or r[0] != p.REPORT_READ_DATA:
                continue  # data or status reports still in flight
            reply = p.decode_read_reply(r)
            if reply.address != address & 0xFFFF:
                continue
            if reply.error:
                raise DeviceError(f"{self.name}: calibration read at {address:#06x} failed (error {reply.error})")
            return bytes(reply.data)
        raise DeviceError(f"{self.name}: no answer to the calibration read at {address:#06x} within "
                          f"{self.timeout:g} s; the device stopped answering")

    def read_calibration(self) -> p.Calibration:
        """The unit's calibration from 0x0016, or its copy at 0x0020 if the first is bad."""
        problems = []
        for address in (p.CALIBRATION_ADDRESS, p.CALIBRATION_COPY_ADDRESS):
            block = self._read_block(address)
            self.calibration_blocks[address] = block
            try:
                cal = p.parse_calibration(block)
            except (ValueError, DeviceError) as exc:
                problems.append(f"block at {address:#06x}: {exc}")
                continue
            self.calibration_source = address
            return cal
        raise DeviceError(f"{self.name}: both calibration blocks are bad ({'; '.join(problems)})")

    def poll(self, timeout_ms: int = 0) -> Sample | None:
        """Read one report: a :class:`Sample` for a 0x31 report, None otherwise.

        A status report 0x20 re-arms the reporting mode (the unit stops streaming until it
        is re-sent). A read error raises :class:`DeviceError` naming the unit.
        """
        if self.pending:
            self.last_kind = "accel"
            return self.pending.pop(0)
        r = self._read(timeout_ms)
        self.last_kind = "none" if not r else "other"
        if not r:
            return None
        s = self._decode_data(r)
        if s is not None:
            self.last_kind = "accel"
            return s
        if r[0] == p.REPORT_STATUS:
            self.last_kind = "status"
            self.status_reports += 1
            self.on_status(p.status_extension(r) if len(r) >= 4 else False)
            self.rearm()
        return None

    def on_status(self, extension: bool) -> None:
        """An M+ pulled out (extension bit clear) or plugged back (set while inactive)."""
        if not self.mp_present:
            return
        if self.mp_active and not extension:
            self.mp_active = False
            self.notes.append(("mp_unplug", "status report with the extension bit clear: the MotionPlus is "
                                            "out; recording the accelerometer alone (0x31)"))
        elif extension and not self.mp_active:
            reply = self.read_register(mp.ID_ADDRESS, 6)
            if not reply.error and bytes(reply.data[:6]) == mp.ID_INACTIVE and self.activate_motionplus():
                self.notes.append(("mp_replug", "the MotionPlus is back: re-activated, reporting 0x35"))

    def rearm(self) -> None:
        """Send the reporting mode again (after a status report, or a silence)."""
        self._write(self.reporting_mode())
        self.rearms += 1

    def close(self) -> None:
        try:
            self.device.close()
        except (OSError, ValueError):
            pass


def check_roles(roles: Sequence[str]) -> list[str]:
    """Roles given on the command line: each known, none twice."""
    out = [r.strip() for r in roles]
    for r in out:
        if r not in ROLES:
            raise DeviceError(f"--roles: unknown role {r!r}; roles: {', '.join(ROLES)}")
    dup = sorted({r for r in out if out.count(r) > 1})
    if dup:
        raise DeviceError(f"--roles: two devices given the same role {dup[0]!r}; each role once")
    return out
