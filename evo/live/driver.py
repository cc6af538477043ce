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
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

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
    """One accelerometer report: receive time (host clock, s) and 10-bit counts X, Y, Z."""

    t: float
    counts: tuple[int, int, int]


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
        self._write(p.SET_REPORTING_31)
        self.device.set_nonblocking(1)  # poll(0) must never block the recorder's loop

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
        r = self._read(timeout_ms)
        self.last_kind = "none" if not r else "other"
        if not r:
            return None
        now = self.clock()
        if r[0] == p.REPORT_ACCEL and len(r) >= 6:
            self.last_kind = "accel"
            return Sample(now, p.decode_accel(r))
        if r[0] == p.REPORT_STATUS:
            self.last_kind = "status"
            self.status_reports += 1
            self.rearm()
        return None

    def rearm(self) -> None:
        """Send the reporting mode again (after a status report, or a silence)."""
        self._write(p.SET_REPORTING_31)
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
