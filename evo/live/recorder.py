"""Connecting units and the recording loop (issue 8 items 3 and 5; SPEC §7).

:func:`connect` opens three real WiiMotes (hidapi) or three virtual ones, each in a role.
:func:`record` polls every unit without blocking, writes each 0x31 sample with its
receive time to a :class:`~evo.live.session.SessionWriter`, logs status reports, re-arms,
unplugs and re-opens as events, and survives an unplug by re-opening the unit every
``reopen_every`` seconds. A unit that is silent for ``silence`` seconds gets its reporting
mode re-sent once (a lost status report leaves it mute) and the silence is logged.
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import asdict, dataclass, field
from typing import Callable, Sequence

from evo import __version__
from evo.live.axes import ROLES
from evo.live.driver import Wiimote, check_roles, require_wiimotes
from evo.live.errors import DeviceError, LiveError
from evo.live.session import FORMAT, SessionWriter
from evo.live.virtual import RealClock, SimClock, VirtualHid, VirtualSettings, acceptance_settings, virtual_units


def parse_virtual(text: str, side: str, duration: float | None = None):
    """``--virtual`` value: a shipped clip name or .bvh path (MocapSpec of that arm), or
    ``sim:REGIME[:SEED]`` (a simulated ScenarioSpec, ``duration`` seconds, default 30)."""
    from evo.fitness.scenario import NoiseSpec, ScenarioSpec
    from evo.mocap.scenario import MocapSpec

    if text.startswith("sim:"):
        parts = text.split(":")
        regime = parts[1] if len(parts) > 1 and parts[1] else "all"
        try:
            seed = int(parts[2]) if len(parts) > 2 else 0
        except ValueError:
            raise LiveError(f"--virtual {text}: the seed must be an integer (sim:REGIME:SEED)") from None
        from dataclasses import replace
        from evo.arm.geometry import DEFAULT_GEOMETRY
        return ScenarioSpec(seed=seed, regime=regime, duration=duration or 30.0,
                            noise=NoiseSpec(idle_noise=0.7), geometry=replace(DEFAULT_GEOMETRY, side=side))
    return MocapSpec(clip=text, arm=side, noise=NoiseSpec(idle_noise=0.7))


@dataclass
class Connection:
    """Opened units (in role order of ``--roles``), the clock, and what the session must record."""

    units: list[Wiimote]
    clock: object
    virtual: dict | None = None
    spec: object = None

    def now(self) -> float:
        return self.clock.now()


def connect(roles: Sequence[str], side: str, mounts: dict[str, str], virtual: str | None = None,
            faults: str = "none", sim_clock: bool = False, seed: int = 0, hid_module=None,
            duration: float | None = None) -> Connection:
    """Open one unit per role: real WiiMotes found over hidapi, or virtual ones playing ``virtual``."""
    roles = check_roles(roles)
    if virtual is None:
        if sim_clock:
            raise LiveError("--sim-clock needs --virtual")
        import hid

        hid_module = hid_module or hid
        clock = RealClock()
        infos = require_wiimotes(len(roles), hid_module)
        units = [Wiimote(hid_module.device(), info.path, role, clock=clock.now) for info, role in zip(infos, roles)]
        meta = None
        spec = None
    else:
        clock = SimClock() if sim_clock else RealClock()
        spec = parse_virtual(virtual, side, duration)
        if faults == "acceptance":
            settings = acceptance_settings(seed)
        elif faults == "none":
            settings = [VirtualSettings(seed=seed + i) for i in range(3)]
        else:
            raise LiveError(f"--faults must be none or acceptance, got {faults!r}")
        every = {u.role: u for u in virtual_units(spec, side, clock, settings, mounts)}
        hid_module = VirtualHid([every[r] for r in roles])
        units = [Wiimote(every[r], every[r].path, r, clock=clock.now) for r in roles]
        meta = {"scenario": virtual, "faults": faults, "seed": seed,
                "settings": {r: asdict(every[r].settings) for r in roles}}
    opened = []
    try:
        for u in units:
            u.open()
            opened.append(u)
    except DeviceError:
        for u in opened:
            u.close()
        raise
    return Connection(units, clock, meta, spec)


def session_meta(conn: Connection, side: str, mounts: dict[str, str]) -> dict:
    """The metadata of a new session recorded from ``conn``."""
    start = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="microseconds")
    devices = []
    for u in conn.units:
        cal = u.calibration
        devices.append({
            "role": u.role, "path": u.path.decode(errors="replace"), "serial": u.serial, "mount": mounts[u.role],
            "led": ROLES.index(u.role) + 1,
            "calibration": {"zero": list(cal.zero), "one_g": list(cal.one_g), "source": f"{u.calibration_source:#06x}"},
            "blocks": {f"{a:#06x}": b.hex() for a, b in u.calibration_blocks.items()},
        })
    return {"format": FORMAT, "kind": "evo session", "evo": __version__, "side": side, "start_time": start,
            "host_clock": "virtual simulated clock" if isinstance(conn.clock, SimClock) else "time.monotonic",
            "host_clock_start": conn.now(), "devices": devices,
            "mounts": dict(mounts), "rate_hint_hz": 100.0, "runs": [{"start_time": start}],
            "virtual": conn.virtual}


@dataclass
class UnitState:
    """Per-unit counters of a recording."""

    samples: int = 0
    dropped: int = 0
    last_t: float | None = None
    down_since: float | None = None
    last_try: float = -1e9
    silent_logged: bool = False
    events: list[str] = field(default_factory=list)


class NullWriter:
    """A writer that keeps nothing (``evo live`` without ``-o``)."""

    def sample(self, *a) -> None: ...
    def event(self, *a) -> None: ...
    def flush(self) -> None: ...
    def close(self) -> None: ...


def record(conn: Connection, writer: SessionWriter | NullWriter, duration: float | None = None,
           progress: Callable[[str], None] | None = None, on_sample: Callable | None = None,
           on_idle: Callable[[float], None] | None = None,
           poll_sleep: float = 0.001, reopen_every: float = 0.5, silence: float = 1.0,
           progress_every: float = 1.0, stop: Callable[[], bool] | None = None) -> dict[str, UnitState]:
    """Record until ``duration`` seconds have passed (or ``stop()``, or Ctrl-C).

    ``on_sample(role, sample)`` sees every sample and ``on_idle(now)`` runs once per loop
    (the live estimator's tick); ``progress`` gets the progress line every second.
    """
    clock = conn.clock
    start = clock.now()
    state = {u.role: UnitState() for u in conn.units}
    next_progress = start + progress_every
    period = 1.0 / 100.0
    try:
        while True:
            now = clock.now()
            if duration is not None and now - start >= duration:
                break
            if stop is not None and stop():
                break
            for u in conn.units:
                st = state[u.role]
                if st.down_since is not None:
                    if now - st.last_try >= reopen_every:
                        st.last_try = now
                        try:
                            u.open()
                        except DeviceError:
                            continue
                        writer.event(clock.now(), u.role, "reopen", f"after {now - st.down_since:.3f} s")
                        st.down_since = None
                    continue
                try:
                    for _ in range(64):
                        s = u.poll(0)
                        if s is not None:
                            writer.sample(u.role, s.t, s.counts)
                            if st.last_t is not None and s.t - st.last_t > 1.5 * period:
                                st.dropped += int(round((s.t - st.last_t) / period)) - 1
                            st.last_t = s.t
                            st.samples += 1
                            st.silent_logged = False
                            if on_sample is not None:
                                on_sample(u.role, s)
                        elif u.last_kind == "status":
                            writer.event(clock.now(), u.role, "status", "unsolicited status report 0x20; re-armed 0x12 04 31")
                        elif u.last_kind == "none":
                            break
                    last = st.last_t if st.last_t is not None else start
                    if clock.now() - last > silence and not st.silent_logged:
                        st.silent_logged = True
                        u.rearm()
                        writer.event(clock.now(), u.role, "silent", f"no report for {silence:g} s; re-sent the reporting mode")
                except DeviceError as exc:
                    u.close()  # a stale handle; the unit is opened afresh when it is back
                    st.down_since = clock.now()
                    st.last_try = st.down_since
                    writer.event(st.down_since, u.role, "unplug", str(exc))
                    writer.flush()
                    if progress:
                        progress(f"{u.role}: {exc}; re-opening every {reopen_every:g} s")
            if on_idle is not None:
                on_idle(clock.now())
            if progress and clock.now() >= next_progress:
                next_progress += progress_every
                progress(progress_line(state, clock.now() - start))
            clock.sleep(poll_sleep)
    except KeyboardInterrupt:
        pass
    finally:
        for role, st in state.items():
            writer.event(clock.now(), role, "end", f"{st.samples} samples; about {st.dropped} reports dropped")
        writer.close()
        for u in conn.units:
            u.close()
    return state


def progress_line(state: dict[str, UnitState], elapsed: float) -> str:
    parts = []
    for role, st in state.items():
        rate = st.samples / elapsed if elapsed > 0 else 0.0
        down = " DOWN" if st.down_since is not None else ""
        parts.append(f"{role} {st.samples} samples {rate:.1f} Hz, ~{st.dropped} dropped{down}")
    return f"{elapsed:7.1f} s | " + " | ".join(parts)


__all__ = ["connect", "record", "session_meta", "parse_virtual", "Connection", "progress_line", "NullWriter"]
