"""The structure-aware fuzzer of every reader (issue 26 item 5; docs/reliability.md "Fuzzing").

Each reader's valid file is parsed into its structure (a TOML table, a JSON object, a CSV or
Parquet table, a session folder's metadata and sample rows, a BVH hierarchy and motion
table), the structure is mutated and serialised again: wrong types (bool, text, list, table
where a number belongs and the other way), depth (10 to 100,000 levels), NaN and ±inf, huge
and tiny numbers (1e308, 1e-308, 5e-324, 5000-digit integers, negative zero), huge, tiny and
non-increasing times, lengths (empty, one row, many rows, a claimed 10^6), duplicate keys
and columns, extra header rows and MultiIndex columns, folders, FIFOs and links in place of
files, and checkpoints whose mutated payload is **re-signed** exactly as evo signs it so the
mutation reaches the body's validation.

A case passes when the reader either refuses it with one :class:`~evo.errors.EvoError` line
naming the file, or accepts it and then (1) what it read is what the file says (the reader's
invariant: a config round-trips through save and load, frames' times are finite and
increasing and as many as the file's rows, a session's samples are its rows, ...), and (2)
every estimator family (climber, Kalman, Kalman bank; the gyro Kalman on gyro streams) run
on what was read gives finite angles or one EvoError line. Anything else is a failure of one
of the classes of docs/reliability.md: ``traceback`` (another exception), ``hang`` (past the
per-case timeout), ``message`` (not one line naming the file), ``misleading`` (a file that
exists called missing), ``wrong`` (accepted, but read as something else), ``nonfinite`` (an
estimator's NaN or inf), ``estimator`` (an estimator's traceback), ``changed`` (an input file
changed by reading it).

Used by tests/test_fuzz.py (bounded counts) and ``python bench/fuzz.py`` (the long run).
"""

from __future__ import annotations

import contextlib
import copy
import csv
import hashlib
import io
import json
import math
import os
import re
import resource
import shutil
import signal
import stat
import time
import traceback
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np

from evo.errors import EvoError

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = Path(__file__).parent / "fixtures" / "runs"
BIG_INT = "9" * 5000
NAN, INF = float("nan"), float("inf")


# --- structured values and their text -----------------------------------------------------

@dataclass(frozen=True)
class Raw:
    """Text emitted as is (a 5000-digit integer, a 100,000-level nesting)."""

    text: str


@dataclass(frozen=True)
class Dup:
    """A table whose keys repeat: ``pairs`` in order (a dict cannot hold them)."""

    pairs: tuple[tuple[str, Any], ...]


def _float_text(v: float, nan: str, inf: str) -> str:
    if math.isnan(v):
        return nan
    if math.isinf(v):
        return inf if v > 0 else "-" + inf
    return repr(v)


def to_json(v: Any) -> str:
    """JSON text of plain data with :class:`Raw` and :class:`Dup` (NaN and ±Infinity as
    Python's json writes and reads them)."""
    if isinstance(v, Raw):
        return v.text
    if isinstance(v, Dup):
        return "{" + ", ".join(f"{json.dumps(k)}: {to_json(x)}" for k, x in v.pairs) + "}"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))}: {to_json(x)}" for k, x in v.items()) + "}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(to_json(x) for x in v) + "]"
    if isinstance(v, bool) or v is None:
        return json.dumps(v)
    if isinstance(v, float):
        return _float_text(v, "NaN", "Infinity")
    return json.dumps(v)


_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def _toml_key(k: str) -> str:
    return k if _BARE.match(k) else json.dumps(k)


def _toml_value(v: Any) -> str:
    if isinstance(v, Raw):
        return v.text
    if isinstance(v, (dict, Dup)):
        pairs = v.pairs if isinstance(v, Dup) else tuple(v.items())
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in pairs) + "}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return _float_text(v, "nan", "inf")
    if isinstance(v, int):
        return str(v)
    if v is None:  # TOML has no null: the nearest thing a hand edit would write
        return '""'
    return json.dumps(str(v), ensure_ascii=False)


def to_toml(table: Any, prefix: str = "") -> str:
    """TOML text of a table (sub-tables as ``[a.b]`` sections; a :class:`Dup` repeats keys)."""
    pairs = table.pairs if isinstance(table, Dup) else tuple(table.items())
    lines = [f"{_toml_key(k)} = {_toml_value(v)}" for k, v in pairs if not isinstance(v, (dict, Dup))]
    out = "\n".join(lines) + ("\n" if lines else "")
    for k, v in pairs:
        if isinstance(v, (dict, Dup)):
            name = f"{prefix}.{_toml_key(k)}" if prefix else _toml_key(k)
            out += f"\n[{name}]\n" + to_toml(v, name)
    return out


# --- mutations of a tree (TOML and JSON) ----------------------------------------------------

NUMBERS: tuple[Any, ...] = (NAN, INF, -INF, 1e308, -1e308, 1e-308, 5e-324, -0.0, 0, -1, 1, 0.5, 1.5, 2 ** 63,
                            10 ** 6, 1e-9, 1e9, 1e18, Raw(BIG_INT), Raw("-" + BIG_INT))
WRONG_TYPES: tuple[Any, ...] = (True, False, "text", "", "1.0", [], [1.0, 2.0], {}, {"a": 1}, None)


def deep(depth: int, kind: str) -> Raw:
    """A value nested ``depth`` levels: arrays or tables, in JSON or TOML syntax."""
    if kind == "toml-table":
        return Raw("{a = " * depth + "1" + "}" * depth)
    if kind == "json-table":
        return Raw('{"a": ' * depth + "1" + "}" * depth)
    return Raw("[" * depth + "1" + "]" * depth)


def _paths(v: Any, here: tuple = ()) -> list[tuple]:
    out = [here]
    if isinstance(v, dict):
        for k, x in v.items():
            out += _paths(x, (*here, k))
    elif isinstance(v, list):
        for i, x in enumerate(v):
            out += _paths(x, (*here, i))
    return out


def _get(v: Any, path: tuple) -> Any:
    for k in path:
        v = v[k]
    return v


def _set(root: Any, path: tuple, value: Any) -> Any:
    if not path:
        return value
    _get(root, path[:-1])[path[-1]] = value
    return root


def _pick(rng: np.random.Generator, seq: Any) -> Any:
    return seq[int(rng.integers(0, len(seq)))]


def retype(v: Any, rng: np.random.Generator) -> Any:
    """The value in another type: a number as text, bool or list; text as a number; a list
    as one of its items or a table; a table as a list or a number."""
    if isinstance(v, bool):
        return _pick(rng, (1, 0, "true", [v], 1.0))
    if isinstance(v, (int, float)):
        return _pick(rng, (str(v), bool(v), [v], {"value": v}, int(v) if math.isfinite(v) else 0, float(v)
                           if abs(v) < 1e300 else 1e300, v + 0.5))
    if isinstance(v, str):
        return _pick(rng, (1.0, 0, True, [v], {"name": v}, v.upper(), v + " "))
    if isinstance(v, list):
        return _pick(rng, (v[0] if v else 0, {"0": v[0] if v else 0}, "[]", len(v)))
    if isinstance(v, dict):
        return _pick(rng, ([v], [], 1.0, "table"))
    return 0


def mutate_tree(data: Any, rng: np.random.Generator, syntax: str) -> tuple[Any, str]:
    """One structural mutation of ``data`` (a deep copy); returns it and the mutation's name.
    ``syntax`` is "toml" or "json" (for depth and nulls)."""
    data = copy.deepcopy(data)
    paths = _paths(data)
    inner = [p for p in paths if p]
    path = _pick(rng, inner) if inner else ()
    value = _get(data, path)
    kind = int(rng.integers(0, 12))
    if kind <= 2:                                                   # a hostile number
        new = _pick(rng, NUMBERS)
        if syntax == "toml" and isinstance(new, int) and abs(new) >= 2 ** 63:
            new = Raw(str(new))  # tomllib reads it; tomli_w would not write it
        return _set(data, path, new), f"number {new if not isinstance(new, Raw) else 'big-int'}"
    if kind <= 4:                                                   # another type
        new = _pick(rng, WRONG_TYPES) if kind == 3 else retype(value, rng)
        if new is None and syntax == "toml":
            new = ""
        return _set(data, path, new), f"type {type(value).__name__}->{type(new).__name__}"
    if kind == 5:                                                   # depth
        d = int(_pick(rng, (10, 100, 1000, 10_000, 100_000)))
        style = _pick(rng, ("array", f"{syntax}-table"))
        return _set(data, path, deep(d, style)), f"depth {d} {style}"
    if kind == 6:                                                   # a key or item removed
        parent = _get(data, path[:-1])
        del parent[path[-1]]
        return data, "removed"
    if kind == 7:                                                   # an unknown key
        tables = [p for p in paths if isinstance(_get(data, p), dict)]
        t = _get(data, _pick(rng, tables)) if tables else data
        if isinstance(t, dict):
            t[_pick(rng, ("unknown", "extra_key", "Format", "ÿ", "a b"))] = _pick(rng, (1, "x", [1], {"b": 2}))
        return data, "unknown key"
    if kind == 8:                                                   # a duplicate key
        tables = [p for p in paths if isinstance(_get(data, p), dict) and _get(data, p)]
        if not tables:
            return data, "duplicate key (none)"
        p = _pick(rng, tables)
        t = _get(data, p)
        k = _pick(rng, list(t))
        other = _pick(rng, (t[k], *NUMBERS[:8], "text"))
        dup = Dup(tuple(t.items()) + ((k, other),))
        return _set(data, p, dup), "duplicate key"
    if kind == 9:                                                   # lengths
        lists = [p for p in paths if isinstance(_get(data, p), list)]
        if not lists:
            return _set(data, path, []), "empty"
        p = _pick(rng, lists)
        v = _get(data, p)
        n = int(_pick(rng, (0, 1, 2, len(v) - 1, len(v) + 1, 100, 10_000)))
        new = (v * (n // max(len(v), 1) + 1))[:n] if v else [0] * n
        return _set(data, p, new), f"length {len(v)}->{n}"
    if kind == 10:                                                  # scaled: huge, tiny, negative
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            f = float(_pick(rng, (1e300, 1e-300, -1.0, 1e6, 1e-6, 1e9)))
            try:
                new = value * f
            except OverflowError:
                new = INF
            return _set(data, path, new), f"scaled x{f:g}"
        return _set(data, path, _pick(rng, NUMBERS)), "number"
    # a whole table replaced, or the root another type
    return _pick(rng, ([], "text", 1, [data], {})) if rng.random() < 0.3 else _set(data, path, {}), "shape"


# --- tables (CSV and Parquet) -----------------------------------------------------------

CELLS: tuple[Any, ...] = ("nan", "inf", "-inf", "1e308", "-1e308", "1e-308", "5e-324", "-0.0", "text", "",
                          "True", "false", "[1, 2]", "1+2j", "0x10", " 1.5 ", "1_000", BIG_INT, "1e400", "NaN",
                          "١٢")


def _time_mutation(t: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, str]:
    """Times made huge, tiny, repeated, reversed or otherwise not a clean increasing clock."""
    t = t.copy()
    n = len(t)
    kind = int(rng.integers(0, 10))
    i = int(rng.integers(0, n))
    if kind == 0:
        t[i:] += float(_pick(rng, (1e6, 1e9, 1e12, 1e300)))
        return t, "late times"
    if kind == 1:
        return t * 1e9, "nanosecond times"
    if kind == 2:
        return t[0] + np.arange(n) * float(_pick(rng, (1e-300, 5e-324, 1e-12, 1e-9))), "tiny steps"
    if kind == 3:
        return t * float(_pick(rng, (10.0, 1e3, 1e6))), "long steps"
    if kind == 4 and n > 1:
        t[max(i, 1)] = t[max(i, 1) - 1]
        return t, "repeated time"
    if kind == 5:
        return t[::-1].copy(), "reversed times"
    if kind == 6:
        return t - float(_pick(rng, (1e9, 1e308, 0.5))), "negative times"
    if kind == 7:
        t[i] = float(_pick(rng, (NAN, INF, -INF)))
        return t, "non-finite time"
    if kind == 8:
        return rng.permutation(t), "shuffled times"
    return np.full(n, t[0]), "constant time"


# --- outcomes ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Failure:
    """One failed case: its reader, mutation, class (``kind``), detail and an example."""

    reader: str
    mutation: str
    kind: str
    detail: str
    example: str

    def key(self) -> tuple[str, str, str]:
        return (self.reader, self.kind, self.detail)

    def __str__(self) -> str:
        return f"{self.reader} [{self.mutation}] {self.kind}: {self.detail}\n    {self.example[:600]}"


@dataclass
class Tally:
    cases: int = 0
    refused: int = 0
    accepted: int = 0
    estimated: int = 0
    failures: list[Failure] = field(default_factory=list)

    def add(self, other: "Tally") -> None:
        self.cases += other.cases
        self.refused += other.refused
        self.accepted += other.accepted
        self.estimated += other.estimated
        self.failures += other.failures


class Hang(BaseException):
    """A case ran past its timeout (a BaseException so ``except Exception`` cannot swallow it)."""


@contextlib.contextmanager
def deadline(seconds: float) -> Iterator[None]:
    """Raise :class:`Hang` in the main thread after ``seconds`` (interrupts a blocking open
    of a FIFO too; compiled numba loops are interrupted only when they return)."""
    def alarm(signum: int, frame: Any) -> None:
        raise Hang()
    old = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


@contextlib.contextmanager
def memory_limit(extra_bytes: int = 6 << 30) -> Iterator[None]:
    """Cap the address space at today's plus ``extra_bytes``, so a reader that allocates what
    a hostile size asks for ends in a MemoryError (a failure) rather than swapping the
    machine; restored afterwards. (Address space, not memory: pyarrow's pool reserves some,
    and a reader that asks for its whole size limit up front, 2 GiB, must still fit.)"""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    with open("/proc/self/statm") as fh:
        now = int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    cap = now + extra_bytes
    if hard != resource.RLIM_INFINITY:
        cap = min(cap, hard)
    resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


def _where(tb: BaseException) -> str:
    """The innermost frame of evo (not the harness, not a library) that raised."""
    frames = traceback.extract_tb(tb.__traceback__)
    ours = [f for f in frames if "/evo/" in f.filename and "/tests/" not in f.filename]
    f = (ours or frames)[-1]
    name = f.filename.split("/evo/", 1)[-1] if "/evo/" in f.filename else Path(f.filename).name
    return f"{name}:{f.name}"


def _snapshot(base: Path) -> dict[str, bytes]:
    out = {}
    for p in sorted(base.rglob("*")):
        if p.is_symlink() or not p.is_file() or p.name == ".lock":
            continue
        st = p.stat()
        if not stat.S_ISREG(st.st_mode) or st.st_size > (64 << 20):
            continue
        out[str(p.relative_to(base))] = hashlib.sha256(p.read_bytes()).digest()
    return out


class Wrong(Exception):
    """An accepted file that reads as something else than it says (the invariant's detail)."""


#: Failure classes owned by another part of issue 26: (reader, kind, detail) patterns -> owner
#: (the detail pattern is searched in "detail | example"). Items 2-4 fixed every class of the
#: issue's review (depth, integer and size limits, checkpoint, settings, hall-of-fame, frames,
#: session and registration checks, file kinds, messages), and the 100,000-case run after
#: them found none left (docs/reliability.md "Fuzzing"), so none is excused any more: a
#: failure of any class now fails the suite. A class may be added here only with the part
#: of an open issue that owns its fix.
KNOWN: tuple[tuple[str, str, str, str], ...] = ()


def owner(f: Failure) -> str | None:
    """The part of issue 26 that owns a failure's class, or None (a new class: a real failure)."""
    for reader, kind, detail, who in KNOWN:
        if re.fullmatch(reader, f.reader) and re.fullmatch(kind, f.kind) \
                and re.search(detail, f"{f.detail} | {f.example}"):
            return who
    return None


# --- estimators on what was read ----------------------------------------------------------

ESTIMATOR_CONFIGS = {
    "climber": ROOT / "runs" / "all" / "best_export.toml",
    "kalman": ROOT / "runs" / "kalman" / "fast.toml",
    "bank": ROOT / "runs" / "kalman" / "fast-bank-tuned.toml",
    "kalman-gyro": ROOT / "runs" / "kalman-gyro" / "kalman-gyro.toml",
}
MAX_FRAMES = 400  # short streams: every family on the first frames of what was read


def _configs() -> dict[str, Any]:
    from evo.estimator.registry import load_config

    if not hasattr(_configs, "cache"):
        _configs.cache = {k: load_config(p) for k, p in ESTIMATOR_CONFIGS.items()}  # type: ignore[attr-defined]
    return _configs.cache  # type: ignore[attr-defined]


def head(frames: Any, n: int) -> Any:
    """The first ``n`` frames (every per-frame array sliced alike)."""
    if len(frames.t) <= n:
        return frames
    return replace(frames, **{k: (v[:n] if isinstance(v, np.ndarray) and len(v) == len(frames.t) else v)
                              for k, v in vars(frames).items()})


def run_estimators(frames: Any, geometry: Any, configs: dict[str, Any] | None = None) -> int:
    """Run every family on ``frames`` (short); raise :class:`Wrong`-like failures through
    ``_EstimatorFailure``. Returns how many runs gave finite angles."""
    from evo.estimator.registry import estimate_frames

    frames = head(frames, MAX_FRAMES)
    ok = 0
    for name, cfg in (configs or _configs()).items():
        if name == "kalman-gyro" and getattr(frames, "gyro", None) is None:
            continue
        try:
            est = estimate_frames(cfg, frames, geometry)
        except EvoError as exc:
            if "\n" in str(exc):
                raise _EstimatorFailure("message", f"{name}: message not one line", repr(str(exc)[:300])) from None
            continue
        except Hang:
            raise
        except Exception as exc:  # noqa: BLE001 — any other exception is what this looks for
            raise _EstimatorFailure("estimator", f"{name}: {type(exc).__name__} in {_where(exc)}",
                                    f"{type(exc).__name__}: {str(exc)[:200]}") from None
        if est.shape != (len(frames.t), 7):
            raise _EstimatorFailure("wrong", f"{name}: angles of shape {est.shape} for {len(frames.t)} frames", "")
        if not np.all(np.isfinite(est)):
            raise _EstimatorFailure("nonfinite", f"{name}: non-finite angles",
                                    f"{int(np.sum(~np.isfinite(est)))} of {est.size} values")
        ok += 1
    return ok


class _EstimatorFailure(Exception):
    def __init__(self, kind: str, detail: str, example: str) -> None:
        super().__init__(detail)
        self.kind, self.detail, self.example = kind, detail, example


_STREAMS: dict[str, Any] = {}


def stream(gyro: bool) -> Any:
    """A short simulated stream (0.6 s, 21 frames), with MotionPlus rates if ``gyro``."""
    key = "gyro" if gyro else "plain"
    if key not in _STREAMS:
        from evo.fitness.scenario import GyroSpec, ScenarioSpec

        _STREAMS[key] = ScenarioSpec(seed=1, duration=0.6, gyro=GyroSpec() if gyro else None).simulate()
    return _STREAMS[key]


def run_config(config: Any) -> int:
    """Run an accepted config on a short stream (with gyros if it has a gyro term) and on a
    two-frame one."""
    from evo.estimator.registry import family_of

    sc = stream(gyro=_needs_gyro(config))
    family_of(config)
    n = run_estimators(sc.frames, sc.geometry, {"accepted": config})
    return n + run_estimators(head(sc.frames, 2), sc.geometry, {"accepted": config})


def _needs_gyro(config: Any) -> bool:
    """Whether a config has a gyro term (the climber's ``uses_gyro``, the Kalman's ``gyro``)."""
    if hasattr(config, "uses_gyro"):
        return bool(config.uses_gyro)
    return getattr(config, "gyro", False) is True


# --- a reader and one case ----------------------------------------------------------------

@dataclass
class Case:
    """One mutated input: ``write(dir)`` puts it in place (and returns the mutation's name)."""

    mutation: str
    write: Callable[[Path], None]
    path: Path | None = None  # the file a file-kind case replaced


@dataclass
class Reader:
    """One of evo's readers, structure-aware.

    Attributes:
        name: as in reports.
        setup: ``(dir) -> target`` makes a valid input; ``target`` is the file mutated.
        read: ``(dir, target) -> value``: evo's reading (EvoError for bad input).
        check: ``(dir, target, value) -> estimator runs``: the invariant of an accepted
            input (raise :class:`Wrong`) and the estimators on what it read.
        mutate: ``(dir, target, clean bytes, rng) -> Case``: one structural mutation.
    """

    name: str
    setup: Callable[[Path], Path]
    read: Callable[[Path, Path], Any]
    check: Callable[[Path, Path, Any], int]
    mutate: Callable[[Path, Path, bytes, np.random.Generator], Case]


def _names(base: Path, target: Path) -> tuple[str, ...]:
    return (target.name, target.parent.name, base.name)


def run_case(reader: Reader, base: Path, target: Path, case: Case, tally: Tally, timeout: float) -> None:
    """Write the case, read it as evo does, classify what happened, and put the clean input back."""
    tally.cases += 1
    if case.mutation == "file:fifo":  # a reader that handles a FIFO does so at once; reading one blocks
        timeout = min(timeout, 1.0)
    fail = lambda kind, detail, example="": tally.failures.append(  # noqa: E731
        Failure(reader.name, case.mutation, kind, detail, example))
    case.write(base)
    before = _snapshot(base)
    start, hung = time.perf_counter(), False
    try:
        with deadline(timeout):
            try:
                value = reader.read(base, target)
            except EvoError as exc:
                tally.refused += 1
                msg = str(exc)
                if "\n" in msg or not any(n and n in msg for n in _names(base, target)):
                    fail("message", "not one line naming the file", repr(msg[:300]))
                elif case.mutation.startswith("file:") and "dangling" not in case.mutation \
                        and os.path.lexists(case.path or target) \
                        and re.search(r"\bno such\b|: missing(;|$| \(| metadata)", msg):
                    fail("misleading", f"a {case.mutation[5:]} called missing", msg[:300])
                return
            tally.accepted += 1
            try:
                tally.estimated += reader.check(base, target, value)
            except Wrong as exc:
                fail("wrong", str(exc).split(":", 1)[0], str(exc)[:300])
            except _EstimatorFailure as exc:
                fail(exc.kind, exc.detail, exc.example)
            except EvoError as exc:  # a check's own reading refused it: that must be one line too
                if "\n" in str(exc):
                    fail("message", "not one line", repr(str(exc)[:300]))
    except Hang:
        hung = True
        fail("hang", f"past {timeout:g} s on {case.mutation}", case.mutation)
    except RecursionError as exc:
        fail("traceback", f"RecursionError in {_where(exc)}", "")
    except Exception as exc:  # noqa: BLE001 — any other exception is the failure looked for
        fail("traceback", f"{type(exc).__name__} in {_where(exc)}", f"{type(exc).__name__}: {str(exc)[:300]}")
    finally:
        took = time.perf_counter() - start
        if took > timeout and not hung:
            # compiled code (a parser in C, a numba loop) cannot be interrupted: timed instead
            fail("hang", f"past {timeout:g} s ({took:.0f} s) on {case.mutation}", case.mutation)
        after = _snapshot(base)
        if after != before:
            changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
            fail("changed", "reading changed an input", ", ".join(changed[:5]))


def warm_up() -> None:
    """Compile every estimator family once, untimed: on a fresh clone (CI runs the slow tests
    first, with numba's cache empty) the first case would otherwise carry half a minute of
    compiling and be called a hang."""
    if getattr(warm_up, "done", False):
        return
    from evo.estimator.registry import load_config

    extra = {"fits and read-out": load_config(ROOT / "runs" / "kalman" / "bank-all-fit-readout.toml")}
    for gyro in (False, True):
        sc = stream(gyro)
        run_estimators(sc.frames, sc.geometry)
        run_estimators(sc.frames, sc.geometry, extra)
    warm_up.done = True  # type: ignore[attr-defined]


def fuzz(reader: Reader, work: Path, count: int, seed: int, tally: Tally, timeout: float = 20.0,
         quick: bool = False) -> None:
    """``count`` structural mutations of the reader's valid input, each run as :func:`run_case`
    (``quick``: no 3 GiB file in place of the input)."""
    base = work / reader.name
    if base.exists():
        shutil.rmtree(base)
    base.mkdir(parents=True)
    target = reader.setup(base)
    clean = target.read_bytes()
    keep = base.parent / f"{reader.name}.clean"
    if keep.exists():
        shutil.rmtree(keep)
    shutil.copytree(base, keep, symlinks=True)
    value = reader.read(base, target)            # the clean input reads ...
    reader.check(base, target, value)            # ... and passes its own invariant
    warm_up()
    rng = np.random.default_rng(seed)
    _kinds.append(QUICK_FILE_KINDS if quick else FILE_KINDS)
    try:
        for _ in range(count):
            case = reader.mutate(base, target, clean, rng)
            run_case(reader, base, target, case, tally, timeout)
            _restore(base, keep)
    finally:
        _kinds.pop()


def fuzz_file_kinds(reader: Reader, work: Path, tally: Tally, kinds: tuple[str, ...] | None = None,
                    timeout: float = 20.0) -> None:
    """Each of ``kinds`` (default: :data:`QUICK_FILE_KINDS`) in place of the reader's input
    (for a session: of its samples file too)."""
    kinds = QUICK_FILE_KINDS if kinds is None else kinds
    base = work / reader.name
    if base.exists():
        shutil.rmtree(base)
    base.mkdir(parents=True)
    target = reader.setup(base)
    keep = base.parent / f"{reader.name}.clean"
    if keep.exists():
        shutil.rmtree(keep)
    shutil.copytree(base, keep, symlinks=True)
    files = [target] + ([target.parent / "samples.csv"] if target.name == "session.json" else [])
    for f in files:
        for kind in kinds:
            run_case(reader, base, target, file_kind_case(f, f.read_bytes(), kind), tally, timeout)
            _restore(base, keep)


def _restore(base: Path, keep: Path) -> None:
    """Put the clean folder back (files made by a case removed, links and FIFOs too)."""
    for p in sorted(base.rglob("*"), key=lambda q: -len(q.parts)):
        rel = p.relative_to(base)
        if not (keep / rel).exists() or p.is_symlink() or not (p.is_file() or p.is_dir()) \
                or p.is_dir() != (keep / rel).is_dir():
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            else:
                p.unlink()
    for p in keep.rglob("*"):
        rel = p.relative_to(keep)
        q = base / rel
        if p.is_dir():
            q.mkdir(exist_ok=True)
        elif not q.exists() or q.stat().st_size != p.stat().st_size or q.read_bytes() != p.read_bytes():
            shutil.copy2(p, q)
        if q.exists() and not q.is_symlink():
            os.chmod(q, p.stat().st_mode)


# --- file kinds in place of a file ----------------------------------------------------------

FILE_KINDS = ("folder", "fifo", "symlink loop", "dangling symlink", "symlink to a copy", "empty file",
              "unreadable file", "sparse 3 GiB file")
#: The kinds the bounded test runs (a sparse 3 GiB file costs seconds in a reader that reads it all).
QUICK_FILE_KINDS = FILE_KINDS[:-1]
_kinds: list[tuple[str, ...]] = [FILE_KINDS]  # what :func:`fuzz` draws from (``quick`` leaves out the last)


def _file_kind(rng: np.random.Generator) -> str:
    return _pick(rng, _kinds[-1])


def file_kind_case(target: Path, clean: bytes, kind: str) -> Case:
    """The target replaced by a folder, a FIFO, a link, an empty, unreadable or huge file."""
    def write(base: Path) -> None:
        target.unlink()
        if kind == "folder":
            target.mkdir()
            (target / "inside").write_bytes(clean)
        elif kind == "fifo":
            os.mkfifo(target)
        elif kind == "symlink loop":
            os.symlink(target.name, target)
        elif kind == "dangling symlink":
            os.symlink(target.parent / "no-such-file", target)
        elif kind == "symlink to a copy":
            copy_ = target.parent.parent / f"{target.parent.name}-{target.name}.copy"
            copy_.write_bytes(clean)
            os.symlink(copy_, target)
        elif kind == "empty file":
            target.write_bytes(b"")
        elif kind == "unreadable file":
            target.write_bytes(clean)
            os.chmod(target, 0)
        else:
            with open(target, "wb") as fh:
                fh.write(clean)
                fh.truncate(3 << 30)
    return Case(f"file:{kind}", write, target)


def _bytes_case(target: Path, data: bytes, mutation: str) -> Case:
    return Case(mutation, lambda base: target.write_bytes(data))


def tree_mutator(syntax: str, parse: Callable[[bytes], Any], emit: Callable[[Any], str],
                 file_kinds: float = 0.06) -> Callable[[Path, Path, bytes, np.random.Generator], Case]:
    """Mutations of a TOML or JSON file: parsed, mutated as a tree, written again."""
    def mutate(base: Path, target: Path, clean: bytes, rng: np.random.Generator) -> Case:
        if rng.random() < file_kinds:
            return file_kind_case(target, clean, _file_kind(rng))
        tree, name = mutate_tree(parse(clean), rng, syntax)
        return _bytes_case(target, emit(tree).encode("utf-8", "surrogatepass"), name)
    return mutate


def _toml_parse(b: bytes) -> Any:
    import tomllib

    return tomllib.loads(b.decode())


def _toml_emit(tree: Any) -> str:
    if isinstance(tree, (dict, Dup)):
        return to_toml(tree)
    return f"value = {_toml_value(tree)}\n"  # a root that is not a table: the nearest TOML


# --- the readers --------------------------------------------------------------------------

def _copy(src: Path, name: str) -> Callable[[Path], Path]:
    def setup(d: Path) -> Path:
        p = d / name
        shutil.copy(src, p)
        return p
    return setup


def _run(d: Path) -> Path:
    shutil.copytree(FIXTURES / "v2-ga-fast", d / "run")
    return d / "run"


def _check_config(d: Path, f: Path, config: Any) -> int:
    from evo.estimator.registry import config_from_dict, config_to_dict, dumps_config, load_config

    text = dumps_config(config)
    again = d / "roundtrip.toml"
    again.write_text(text)
    try:
        back = load_config(again)
    except EvoError as exc:
        raise Wrong(f"saved config does not load: {exc}") from None
    finally:
        again.unlink()
    if config_to_dict(back) != config_to_dict(config) or dumps_config(back) != text:
        raise Wrong("config changes through save and load: " + text[:200])
    config_from_dict(config_to_dict(config))
    return run_config(config)


def _check_space(d: Path, f: Path, codec: Any) -> int:
    from evo.estimator.registry import space_from_dict

    back = space_from_dict(codec.to_dict(), "<roundtrip>")
    if back.to_dict() != codec.to_dict():
        raise Wrong("space changes through save and load")
    mid = [float(g.from_unit(np.array([0.5]))[0]) for g in codec.genes.genes]
    try:
        config = codec.decode(mid)
    except EvoError:
        return 0
    return run_config(config)


def _resume_check(run: Path) -> Any:
    """What ``evo evolve --resume`` checks before it changes anything (the same function)."""
    from evo.search.folder import RunFolder
    from evo.search.run import build_loop, load_checkpoint

    rf = RunFolder(run)
    settings = rf.settings()
    loop = build_loop(rf, settings, progress=False)[0]
    return loop, load_checkpoint(rf, settings, loop)


def _history_rows(run: Path) -> list[dict[str, str]]:
    with open(run / "history.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def _check_resume(d: Path, f: Path, value: Any) -> int:
    """An accepted checkpoint: its generation is one the history has, its best is finite,
    and it is the best the history records."""
    loop, ck = value
    run = f.parent
    rows = _history_rows(run)
    gen = ck.get("generation")
    if not isinstance(gen, int) or isinstance(gen, bool) or not 0 <= gen <= len(rows):
        raise Wrong(f"checkpoint generation: {gen!r} with {len(rows)} history rows")
    best = ck.get("loop", {}).get("best_so_far")
    if not isinstance(best, float) or not math.isfinite(best):
        raise Wrong(f"checkpoint best_so_far: {best!r}")
    recorded = min(float(r["best"]) for r in rows[:gen]) if gen else best
    if best != recorded:
        raise Wrong(f"checkpoint best_so_far: {best!r}, the history's best is {recorded!r}")
    return 0


def _resign(payload_text: str) -> bytes:
    """A checkpoint's bytes signed exactly as :meth:`RunFolder.write_checkpoint` signs them."""
    from evo.search.folder import CHECKPOINT_MAGIC

    body = payload_text.encode("utf-8", "surrogatepass")
    return f"{CHECKPOINT_MAGIC} {len(body)} {hashlib.sha256(body).hexdigest()}\n".encode() + body


def _checkpoint_mutate(base: Path, target: Path, clean: bytes, rng: np.random.Generator) -> Case:
    r = rng.random()
    if r < 0.05:
        return file_kind_case(target, clean, _file_kind(rng))
    payload = json.loads(clean.partition(b"\n")[2])
    if r < 0.12:   # bytes after the end, or a header that lies about the length
        extra = _pick(rng, (b"\n", b"x", b"{}", clean))
        return _bytes_case(target, clean + extra, "appended bytes")
    tree, name = mutate_tree(payload, rng, "json")
    # The gene- and generation-level values the loop trusts: aim a third of the mutations there.
    if rng.random() < 0.35:
        tree, name = copy.deepcopy(payload), ""
        spot = _pick(rng, (("generation",), ("loop", "best_so_far"), ("loop", "best_generation"),
                           ("strategy", "generation"), ("strategy", "evaluations"), ("strategy", "hall"),
                           ("callbacks", "history.csv", "bytes"), ("loop", "elapsed_s")))
        if _has(tree, spot):
            new = _pick(rng, (*NUMBERS, *WRONG_TYPES))
            _set(tree, spot, new)
            name = f"{'.'.join(spot)} = {new if not isinstance(new, Raw) else 'big-int'}"
    return _bytes_case(target, _resign(to_json(tree)), f"re-signed {name}")


def _has(tree: Any, path: tuple) -> bool:
    try:
        _get(tree, path)
        return True
    except (KeyError, IndexError, TypeError):
        return False


def _hall_read(d: Path, f: Path) -> Any:
    from evo.cli.export import exported_config

    return exported_config(f.parent, 1)


def _check_hall(d: Path, f: Path, config: Any) -> int:
    """An accepted hall of fame: each row is an evaluation the run made (evaluations.csv has
    the genome at that generation and index with that score), ranks sorted by score."""
    run = f.parent
    with open(run / "hall_of_fame.csv", newline="") as fh:
        hall = list(csv.reader(fh))
    with open(run / "evaluations.csv", newline="") as fh:
        ev = list(csv.reader(fh))
    head_, rows = ev[0], ev[1:]
    si = head_.index("score")
    genes = hall[0][4:]
    gi = [head_.index(g) for g in genes]
    by = {(r[0], r[1]): r for r in rows}
    scores = []
    for line, row in enumerate(hall[1:], start=2):
        e = by.get((row[2], row[3]))
        if e is None or float(e[si]) != float(row[1]) or [float(e[i]) for i in gi] != [float(v) for v in row[4:]]:
            raise Wrong(f"hall of fame line {line} is no evaluation of the run: {','.join(row)[:120]}")
        scores.append(float(row[1]))
    if scores != sorted(scores):
        raise Wrong("hall of fame ranks not in score order")
    _check_config(d, f, config)
    return 0


def _settings_check(d: Path, f: Path, value: Any) -> int:
    from evo.search.folder import RunFolder
    from evo.search.settings import RunSettings

    settings = RunFolder(f.parent).settings()
    back = RunSettings.from_dict(settings.to_dict(), "<roundtrip>")
    if back.to_dict() != settings.to_dict() or back.digest() != settings.digest():
        raise Wrong("settings change through save and load")
    return _check_resume(d, f.parent / "checkpoint.json", value)


def _best_read(d: Path, f: Path) -> Any:
    from evo.report.contenders import run_contender

    return run_contender(f.parent)


def _check_best(d: Path, f: Path, contender: Any) -> int:
    """An accepted best.toml is the run's best: the hall of fame's rank 1 decoded."""
    from evo.cli.export import exported_config
    from evo.estimator.registry import config_to_dict

    n = _check_config(d, f, contender.config)
    hall = exported_config(f.parent, 1)
    strip = lambda c: {k: v for k, v in config_to_dict(c).items() if k != "provenance"}  # noqa: E731
    if strip(hall) != strip(contender.config):
        raise Wrong("best.toml is not the hall of fame's rank 1")
    return n


# frames ---------------------------------------------------------------------------------

def _frames_setup(suffix: str, gyro: bool) -> Callable[[Path], Path]:
    def setup(d: Path) -> Path:
        from evo.fitness.frames import write_frames

        p = d / f"frames.{suffix}"
        write_frames(stream(gyro).frames, p)
        return p
    return setup


def _frames_read(d: Path, f: Path) -> Any:
    from evo.fitness.frames import read_frames

    return read_frames(f)


def _raw_table(f: Path) -> tuple[list[str], list[list[Any]]]:
    """The file's own header and cells (CSV: the text; Parquet: pyarrow's values)."""
    if f.suffix == ".csv":
        with open(f, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
        return rows[0], [r for r in rows[1:] if r]
    import pyarrow.parquet as pq

    t = pq.read_table(f)
    return list(t.column_names), [list(r.values()) for r in t.to_pylist()] if len(set(t.column_names)) == \
        len(t.column_names) else [list(x) for x in zip(*[c.to_pylist() for c in t.columns])]


def _plain_float(v: Any) -> float | None:
    """A cell as the number it says, or None if it is not plainly one (text, bool, list)."""
    if isinstance(v, bool) or v is None:
        return None
    if isinstance(v, (int, float)):
        return float(v)
    if isinstance(v, str):
        try:
            return float(v)
        except ValueError:
            return None
    return None


def _check_frames(d: Path, f: Path, fr: Any) -> int:
    """Accepted frames read as what the file says: as many frames as rows, finite and
    increasing times, each used column a plain number equal to what was read, no repeated
    header."""
    from evo.fitness.frames import OBSERVED_COLUMNS
    from evo.fitness.scenario import ScenarioSpec

    n = len(fr.t)
    try:
        header, rows = _raw_table(f)
    except Exception as exc:  # noqa: BLE001
        raise Wrong(f"frames accepted but the raw table does not read: {exc}") from None
    dup = sorted({c for c in header if header.count(c) > 1})
    if dup:
        raise Wrong(f"frames with a repeated column accepted: {dup[:3]}")
    if len(rows) != n:
        raise Wrong(f"frames: {n} frames read from {len(rows)} rows")
    if not (np.all(np.isfinite(fr.t)) and np.all(np.diff(fr.t) > 0)):
        raise Wrong("frames: times not finite and increasing")
    if fr.observed.shape != (n, 3, 3) or not np.all(np.isfinite(fr.observed)):
        raise Wrong("frames: observed not finite (n, 3, 3)")
    used = ["t", *[c for c in OBSERVED_COLUMNS if c in header]]
    for c in used:
        j = header.index(c)
        for i, row in enumerate(rows):
            v = _plain_float(row[j]) if j < len(row) else None
            if v is None:
                raise Wrong(f"frames: column not plain numbers read as numbers: {c} row {i + 1}: {row[j]!r}")
    t_file = np.array([_plain_float(r[header.index("t")]) for r in rows])
    if not np.array_equal(t_file, fr.t):
        raise Wrong("frames: times differ from the file's")
    return run_estimators(fr, ScenarioSpec(seed=1).geometry)


def _frames_mutate(base: Path, target: Path, clean: bytes, rng: np.random.Generator) -> Case:
    import pandas as pd

    if rng.random() < 0.05:
        return file_kind_case(target, clean, _file_kind(rng))
    parquet = target.suffix == ".parquet"
    df = pd.read_parquet(io.BytesIO(clean)) if parquet else pd.read_csv(io.BytesIO(clean))
    kind = int(rng.integers(0, 11))
    name = ""
    cols = list(df.columns)
    c = _pick(rng, cols)
    if kind <= 1:                                                   # one cell hostile
        df = df.astype(object)
        df.iat[int(rng.integers(0, len(df))), cols.index(c)] = v = _pick(rng, CELLS)
        name = f"cell {c} = {v[:12]!r}"
    elif kind == 2:                                                 # a column of another type
        v = _pick(rng, ("bool", "str", "int", "list", "complex", "category", "nullable", "float16", "dates"))
        s = df[c]
        df[c] = {"bool": lambda: s > s.median(), "str": lambda: s.astype(str), "int": lambda: s.round().astype(int),
                 "list": lambda: [[x] for x in s] if parquet else s.map(lambda x: f"[{x}]"),
                 "complex": lambda: s.map(lambda x: f"{x}+1j"), "category": lambda: s.astype(str).astype("category"),
                 "nullable": lambda: s.astype("Float64").mask(s.index == 0),
                 "float16": lambda: s.astype(np.float16 if parquet else float) * (1e6 if not parquet else 1),
                 "dates": lambda: pd.to_datetime(s * 1e9) if parquet else s.map(lambda x: "2026-12-22")}[v]()
        name = f"column {c} as {v}"
    elif kind <= 4:                                                 # times
        t, name = _time_mutation(df["t"].to_numpy(dtype=float), rng)
        df["t"] = t
    elif kind == 5:                                                 # lengths
        n = int(_pick(rng, (0, 1, 2, 5000, 20_000)))
        df = df.iloc[:n] if n <= len(df) else pd.concat([df] * (n // len(df) + 1)).iloc[:n].assign(
            t=np.arange(n) * 0.03)
        name = f"{n} rows"
    elif kind == 6:                                                 # a repeated column
        df.insert(int(rng.integers(0, len(cols) + 1)), c, df[c] * _pick(rng, (1.0, 2.0, -1.0)),
                  allow_duplicates=True)
        name = f"repeated column {c}"
    elif kind == 7:                                                 # drop, rename, add
        op = int(rng.integers(0, 3))
        if op == 0:
            df = df.drop(columns=[c])
        elif op == 1:
            df = df.rename(columns={c: _pick(rng, (c.upper(), c + " ", "t", "o1x", "", "Unnamed: 0"))})
        else:
            df["extra"] = _pick(rng, (1.0, "text", True))
        name = f"column {c} {('dropped', 'renamed', 'extra')[op]}"
    elif kind == 8:                                                 # whole column hostile
        df[c] = _pick(rng, (NAN, INF, 1e308, 1e-308, -0.0, 0.0))
        name = f"column {c} constant"
    elif kind == 9:                                                 # header structure
        if parquet:
            df.columns = pd.MultiIndex.from_tuples([(x, _pick(rng, ("a", "b"))) for x in df.columns])
            name = "MultiIndex columns"
        else:
            text = clean.decode()
            header, _, rest = text.partition("\n")
            extra = _pick(rng, (header, ",".join(["0"] * len(header.split(","))), "# comment", "units," + header))
            return _bytes_case(target, (header + "\n" + extra + "\n" + rest).encode(), "extra header row")
    else:                                                           # a value scaled
        df[c] = df[c].astype(float) * float(_pick(rng, (1e300, 1e-300, -1.0, 1e9)))
        name = f"column {c} scaled"
    buf = io.BytesIO()
    try:
        if parquet:
            _write_parquet(df, buf)
        else:
            df.to_csv(buf, index=False)
    except Exception:  # noqa: BLE001 — the writer cannot make this table: a byte-level variant instead
        return _bytes_case(target, clean[: len(clean) // 2], "truncated (unwritable table)")
    return _bytes_case(target, buf.getvalue(), name)


def _write_parquet(df: Any, buf: Any) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    if len(set(map(str, df.columns))) != len(df.columns) or not all(isinstance(c, (str, tuple)) for c in df.columns):
        # pandas refuses repeated names; pyarrow writes them
        arrays = [pa.array(df.iloc[:, i].tolist()) for i in range(df.shape[1])]
        pq.write_table(pa.Table.from_arrays(arrays, names=[str(c) for c in df.columns]), buf)
    else:
        df.to_parquet(buf, index=False)


# BVH ------------------------------------------------------------------------------------

def _bvh_setup(d: Path) -> Path:
    text = (ROOT / "evo" / "data" / "mocap" / "cmu_02_09_swordplay.bvh").read_text().splitlines()
    i = next(k for k, line in enumerate(text) if line.startswith("Frames:"))
    n = 40
    p = d / "clip.bvh"
    p.write_text("\n".join([*text[:i], f"Frames: {n}", *text[i + 1:i + 2 + n]]) + "\n")
    return p


def _bvh_read(d: Path, f: Path) -> Any:
    from evo.mocap.bvh import read_bvh

    return read_bvh(f)


def _check_bvh(d: Path, f: Path, motion: Any) -> int:
    """An accepted clip has as many frames as it declares, finite values, and a finite pose."""
    from evo.mocap.bvh import forward_kinematics

    lines = f.read_text(errors="replace").splitlines()
    claim = int(next(x for x in lines if x.strip().startswith("Frames:")).split(":", 1)[1])
    if motion.values.shape[0] != claim:
        raise Wrong(f"bvh: {motion.values.shape[0]} frames read, the file declares {claim}")
    if not (np.all(np.isfinite(motion.values)) and math.isfinite(motion.frame_time) and motion.frame_time > 0):
        raise Wrong("bvh: non-finite values or frame time")
    pose = forward_kinematics(motion, slice(0, 3))
    if not np.all(np.isfinite(pose.positions)):
        raise Wrong("bvh: forward kinematics not finite")
    from evo.mocap import scenario as mocap

    mocap.fitted_clip.cache_clear()  # cached per path: the clean clip was fitted at this path
    mocap.angle_splines.cache_clear()
    sc = mocap.MocapSpec(clip=str(f)).simulate()
    if not (np.all(np.isfinite(sc.frames.t)) and np.all(np.diff(sc.frames.t) > 0)):
        raise Wrong("bvh: the clip's scenario times not finite and increasing")
    return run_estimators(sc.frames, sc.geometry)


def _bvh_mutate(base: Path, target: Path, clean: bytes, rng: np.random.Generator) -> Case:
    if rng.random() < 0.05:
        return file_kind_case(target, clean, _file_kind(rng))
    lines = clean.decode().splitlines()
    m = lines.index("MOTION")
    hier, fr_line, ft_line, rows = lines[:m], m + 1, m + 2, [r.split() for r in lines[m + 3:]]
    kind = int(rng.integers(0, 9))
    name = ""
    if kind == 0:                                                   # depth
        depth = int(_pick(rng, (10, 100, 1000, 10_000, 100_000)))
        k = next(i for i, x in enumerate(hier) if x.strip().startswith("JOINT"))
        nest = [f"JOINT deep{j} {{ OFFSET 0 0 0 CHANNELS 0" for j in range(depth)] + ["}"] * depth
        hier = hier[:k] + nest + hier[k:]
        name = f"depth {depth}"
    elif kind == 1:                                                 # Frames: claims
        v = _pick(rng, ("0", "-1", "1", "1000000", BIG_INT, "1.5", "x", "", str(len(rows) + 1), "١"))
        lines[fr_line] = f"Frames: {v}"
        name = f"Frames: {v[:10]}"
    elif kind == 2:                                                 # Frame Time
        v = _pick(rng, ("0", "-0.0", "nan", "inf", "1e-308", "1e308", "-1", "x", "1e-5", "10", BIG_INT))
        lines[ft_line] = f"Frame Time: {v}"
        name = f"Frame Time: {v[:10]}"
    elif kind <= 4:                                                 # motion cells
        i, j = int(rng.integers(0, len(rows))), int(rng.integers(0, len(rows[0])))
        v = _pick(rng, (*CELLS, "1e300", "-1e300"))
        rows[i][j] = v if v else "0"
        name = f"cell {v[:10]!r}"
    elif kind == 5:                                                 # a row short or long
        i = int(rng.integers(0, len(rows)))
        rows[i] = rows[i][:-1] if rng.random() < 0.5 else rows[i] + ["0"]
        name = "row width"
    elif kind == 6:                                                 # OFFSET / CHANNELS
        ks = [i for i, x in enumerate(hier) if x.strip().startswith(("OFFSET", "CHANNELS"))]
        k = _pick(rng, ks)
        words = hier[k].split()
        j = int(rng.integers(1, len(words)))
        words[j] = _pick(rng, ("nan", "inf", "1e308", "x", BIG_INT, "-1", "Xposition", "Wrotation", "99"))
        hier[k] = " ".join(words)
        name = f"{words[0]} {words[j][:10]}"
    elif kind == 7:                                                 # duplicate / missing joints
        ks = [i for i, x in enumerate(hier) if x.strip().startswith("JOINT")]
        k = _pick(rng, ks)
        if rng.random() < 0.5:
            hier[k] = hier[k].split()[0] + " " + hier[ks[0]].split()[1]
            name = "duplicate joint name"
        else:
            hier[k] = hier[k].split()[0] + " renamed"
            name = "joint renamed"
    else:                                                           # the whole scale
        f = _pick(rng, ("1e300", "1e-300", "-1"))
        rows = [[repr(float(x) * float(f)) for x in r] for r in rows]
        name = f"values x{f}"
    motion_head = lines[m:m + 3]
    text = "\n".join([*hier, *motion_head, *(" ".join(r) for r in rows)]) + "\n"
    return _bytes_case(target, text.encode(), name)


# sessions -------------------------------------------------------------------------------

def _session_setup(gyro: bool) -> Callable[[Path], Path]:
    def setup(d: Path) -> Path:
        from evo.live.axes import parse_mounts
        from evo.live.recorder import connect, record, session_meta
        from evo.live.session import SessionWriter

        m = parse_mounts(None)
        conn = connect(["upper", "fore", "hand"], "left", m, virtual="sim:slow:3", sim_clock=True, duration=1.0,
                       gyro=gyro)
        writer = SessionWriter(d / "take", session_meta(conn, "left", m), conn.clock.now)
        record(conn, writer, duration=0.6)
        return d / "take" / "session.json"
    return setup


def _session_read(d: Path, f: Path) -> Any:
    from evo.live.frames import session_frames
    from evo.live.session import read_session

    s = read_session(f.parent)
    return s, session_frames(s)[0]


def _sample_rows(folder: Path) -> tuple[list[str], list[list[str]], bool]:
    text = (folder / "samples.csv").read_text(encoding="ascii", errors="replace")
    lines = text.split("\n")
    truncated = lines[-1] != ""
    body = lines[1:-1]
    return lines[0].split(","), [x.split(",") for x in body], truncated


def _check_session(d: Path, f: Path, value: Any) -> int:
    """An accepted session: each unit's samples are its rows of samples.csv, times finite
    and in order; the frames' times finite and increasing; metadata numbers plain."""
    from evo.arm.geometry import DEFAULT_GEOMETRY

    s, frames = value
    header, rows, _ = _sample_rows(f.parent)
    for role, log in s.devices.items():
        mine = [r for r in rows if r[0] == role]
        if len(log.t) != len(mine):
            raise Wrong(f"session: {role} has {len(log.t)} samples for {len(mine)} rows")
        t = np.array([float(r[1]) for r in mine])
        if not np.array_equal(t, log.t) or not np.all(np.isfinite(log.t)):
            raise Wrong(f"session: {role} times differ from its rows")
        counts = np.array([[int(x) for x in r[2:5]] for r in mine])
        if not np.array_equal(counts, log.counts):
            raise Wrong(f"session: {role} counts differ from its rows")
    meta = json.loads(f.read_text())
    for i, dev in enumerate(meta.get("devices", [])):
        cal = dev.get("calibration", {})
        for key in ("zero", "one_g"):
            for v in cal.get(key, []):
                if not (isinstance(v, int) and not isinstance(v, bool)):
                    raise Wrong(f"session.json calibration not plain integers: devices[{i}].{key} holds {v!r}")
    if not (np.all(np.isfinite(frames.t)) and np.all(np.diff(frames.t) > 0)):
        raise Wrong("session frames: times not finite and increasing")
    if not np.all(np.isfinite(frames.observed)):
        raise Wrong("session frames: readings not finite")
    geometry = replace(DEFAULT_GEOMETRY, side=s.side)
    return run_estimators(frames, geometry)


SAMPLE_CELLS = ("nan", "inf", "-inf", "1e308", "1e12", "-1", "1024", "1.5", "true", "", " 5", "+5", "1_0", "0x1f",
                BIG_INT, "-0", "16384", "2", "1e-308")


def _samples_mutate(base: Path, target: Path, clean: bytes, rng: np.random.Generator) -> Case:
    folder = target.parent
    samples = folder / "samples.csv"
    if rng.random() < 0.06:
        return file_kind_case(samples, samples.read_bytes(), _file_kind(rng))
    header, rows, _ = _sample_rows(folder)
    rows = [list(r) for r in rows]
    kind = int(rng.integers(0, 8))
    if kind <= 1:                                                   # a cell
        i, j = int(rng.integers(0, len(rows))), int(rng.integers(0, len(header)))
        rows[i][j] = v = _pick(rng, SAMPLE_CELLS)
        name = f"samples cell {header[j]} = {v[:10]!r}"
    elif kind <= 3:                                                 # one role's times
        role = _pick(rng, ("upper", "fore", "hand"))
        idx = [i for i, r in enumerate(rows) if r[0] == role]
        t, name = _time_mutation(np.array([float(rows[i][1]) for i in idx]), rng)
        for i, v in zip(idx, t):
            rows[i][1] = repr(float(v))
        name = f"samples {role} {name}"
    elif kind == 4:                                                 # lengths
        role = _pick(rng, ("upper", "fore", "hand"))
        op = _pick(rng, ("none", "one", "many", "first"))
        if op == "none":
            rows = [r for r in rows if r[0] != role]
        elif op == "one":
            first = next(i for i, r in enumerate(rows) if r[0] == role)
            rows = [r for i, r in enumerate(rows) if r[0] != role or i == first]
        elif op == "first":
            rows = rows[:int(_pick(rng, (0, 1, 3)))]
        else:
            step = float(rows[-1][1]) + 0.01
            rows = rows + [[r[0], repr(float(r[1]) + step * k), *r[2:]] for k in range(1, 20) for r in rows]
        name = f"samples {role} rows: {op}"
    elif kind == 5:                                                 # header
        hv = _pick(rng, ("role,t,x,y,z", "role,t,x,y,z,gx,gy,gz,sx,sy,sz", "role,t,x,y,z,x", "t,role,x,y,z", ""))
        header = hv.split(",")
        name = f"samples header {hv!r}"
    elif kind == 6:                                                 # columns
        if rng.random() < 0.5:
            rows = [r + ["0"] for r in rows]
            name = "samples extra column"
        else:
            rows = [r[:-1] for r in rows]
            name = "samples column dropped"
    else:                                                           # a duplicated row
        i = int(rng.integers(0, len(rows)))
        rows.insert(i, list(rows[i]))
        name = "samples duplicated row"
    data = ("\n".join([",".join(header), *(",".join(r) for r in rows)]) + "\n").encode()
    return Case(name, lambda b: samples.write_bytes(data))


def _session_mutate(base: Path, target: Path, clean: bytes, rng: np.random.Generator) -> Case:
    if rng.random() < 0.4:
        return _samples_mutate(base, target, clean, rng)
    meta = json.loads(clean)
    if rng.random() < 0.4:  # aim at the device calibration, mounts, roles and side
        tree = copy.deepcopy(meta)
        i = int(rng.integers(0, len(tree["devices"])))
        spot = _pick(rng, (("devices", i, "calibration", "zero", int(rng.integers(0, 3))),
                           ("devices", i, "calibration", "one_g", int(rng.integers(0, 3))),
                           ("devices", i, "role"), ("devices", i, "mount"), ("side",), ("format",),
                           ("devices", i, "calibration", "zero"), ("devices", i, "motionplus")))
        if _has(tree, spot):
            new = _pick(rng, (*NUMBERS, *WRONG_TYPES, 512.0, 512.5, "512", 600, 400))
            _set(tree, spot, new)
            text = to_json(tree)
            return _bytes_case(target, text.encode(), f"session.json {'.'.join(map(str, spot))} = "
                               f"{new if not isinstance(new, Raw) else 'big-int'}")
    return tree_mutator("json", json.loads, to_json, file_kinds=0.08)(base, target, clean, rng)


# align.json -----------------------------------------------------------------------------

def _align_setup(d: Path) -> Path:
    import pandas as pd

    from evo.live.session import read_session

    _session_setup(False)(d)
    take = d / "take"
    s = read_session(take)
    lo = max(float(log.t[0]) for log in s.devices.values())
    hi = min(float(log.t[-1]) for log in s.devices.values())
    sc = stream(False)
    t = np.linspace(0.0, hi + 1.0, 60)
    truth = d / "truth.csv"
    pd.DataFrame({"t": t, **{f"a{i + 1}": np.interp(t, sc.frames.t, sc.frames.angles[:, i]) for i in range(7)}}
                 ).to_csv(truth, index=False)
    reg = {"truth": str(truth), "arm": "left", "tick": 0.03, "drift": True,
           "units": {r: {"a": 0.0, "b": 1.0, "drift_ppm": 0.0} for r in s.devices},
           "span": [lo + 0.01, hi - 0.01]}
    from evo.live import logs

    if hasattr(logs, "registration_digest"):  # an align.json tied to its session, as evo align --save writes it
        reg["fitted_on"] = logs.registration_digest(take)
    p = take / "align.json"
    p.write_text(json.dumps(reg, indent=2) + "\n")
    return p


def _align_read(d: Path, f: Path) -> Any:
    from evo.live.logs import LogSpec

    return LogSpec(str(f.parent)).simulate()


def _check_align(d: Path, f: Path, scen: Any) -> int:
    """An accepted registration: frames inside its span, finite increasing times, finite
    truth angles, and its values plain finite numbers of the right types."""
    reg = json.loads(f.read_text())
    fr = scen.frames
    if len(fr.t) == 0:
        raise Wrong("align: a registration giving no frames accepted")
    if not (np.all(np.isfinite(fr.t)) and np.all(np.diff(fr.t) > 0)):
        raise Wrong("align: frame times not finite and increasing")
    if fr.angles is None or not np.all(np.isfinite(fr.angles)):
        raise Wrong("align: truth angles not finite")
    span = reg["span"]
    if not (isinstance(span, list) and len(span) == 2 and all(_plain_float(v) is not None for v in span)):
        raise Wrong(f"align: span = {str(span)[:60]} accepted")
    lo, hi = span
    if not (fr.t[0] >= lo and fr.t[-1] <= hi):
        raise Wrong(f"align: frames outside the span {lo!r}..{hi!r}")
    for r, u in reg["units"].items():
        for k in ("a", "b"):
            if not (isinstance(u[k], float) or (isinstance(u[k], int) and not isinstance(u[k], bool))) \
                    or not math.isfinite(u[k]):
                raise Wrong(f"align: units.{r}.{k} = {u[k]!r} accepted")
    if not isinstance(reg["tick"], (int, float)) or isinstance(reg["tick"], bool):
        raise Wrong(f"align: tick = {reg['tick']!r} accepted")
    return run_estimators(fr, scen.geometry)


def _align_mutate(base: Path, target: Path, clean: bytes, rng: np.random.Generator) -> Case:
    reg = json.loads(clean)
    if rng.random() < 0.5:
        tree = copy.deepcopy(reg)
        spot = _pick(rng, (("tick",), ("span", 0), ("span", 1), ("span",), ("units", "upper", "a"),
                           ("units", "fore", "b"), ("units", "hand"), ("units",), ("arm",), ("truth",), ("drift",)))
        new = _pick(rng, (*NUMBERS, *WRONG_TYPES, 1e-6, 0.001, 1.0, 2.0, 1e7, "right"))
        _set(tree, spot, new)
        return _bytes_case(target, to_json(tree).encode(),
                           f"align {'.'.join(map(str, spot))} = {new if not isinstance(new, Raw) else 'big-int'}")
    return tree_mutator("json", json.loads, to_json)(base, target, clean, rng)


# the list --------------------------------------------------------------------------------

def readers() -> list[Reader]:
    from evo.estimator.registry import load_config, load_space
    from evo.search.folder import RunFolder

    toml = tree_mutator("toml", _toml_parse, _toml_emit)
    return [
        Reader("config", _copy(ROOT / "runs" / "all" / "best_export.toml", "config.toml"),
               lambda d, f: load_config(f), _check_config, toml),
        Reader("config_kalman", _copy(ROOT / "runs" / "kalman" / "fast-bank-tuned.toml", "config.toml"),
               lambda d, f: load_config(f), _check_config, toml),
        Reader("config_gyro", _copy(ROOT / "runs" / "kalman-gyro" / "kalman-gyro.toml", "config.toml"),
               lambda d, f: load_config(f), _check_config, toml),
        Reader("space", _copy(FIXTURES / "space.toml", "space.toml"), lambda d, f: load_space(f), _check_space, toml),
        Reader("settings", lambda d: _run(d) / "settings.toml",
               lambda d, f: (RunFolder(f.parent).settings(), _resume_check(f.parent))[1], _settings_check, toml),
        Reader("checkpoint", lambda d: _run(d) / "checkpoint.json", lambda d, f: _resume_check(f.parent),
               _check_resume, _checkpoint_mutate),
        Reader("hall_of_fame", lambda d: _run(d) / "hall_of_fame.csv", _hall_read, _check_hall, _hall_mutate),
        Reader("best_toml", lambda d: _run(d) / "best.toml", _best_read, _check_best, toml),
        Reader("frames_csv", _frames_setup("csv", False), _frames_read, _check_frames, _frames_mutate),
        Reader("frames_parquet", _frames_setup("parquet", True), _frames_read, _check_frames, _frames_mutate),
        Reader("bvh", _bvh_setup, _bvh_read, _check_bvh, _bvh_mutate),
        Reader("session", _session_setup(False), _session_read, _check_session, _session_mutate),
        Reader("session_gyro", _session_setup(True), _session_read, _check_session, _session_mutate),
        Reader("align", _align_setup, _align_read, _check_align, _align_mutate),
    ]


def _hall_mutate(base: Path, target: Path, clean: bytes, rng: np.random.Generator) -> Case:
    if rng.random() < 0.05:
        return file_kind_case(target, clean, _file_kind(rng))
    rows = list(csv.reader(io.StringIO(clean.decode())))
    kind = int(rng.integers(0, 6))
    i = int(rng.integers(1, len(rows)))
    if kind <= 2:
        j = int(rng.integers(0, len(rows[0])))
        v = _pick(rng, (*CELLS, "0.0", "1", "2", "-1", "0.1"))
        if kind == 2:  # a plausible edit: the score or a gene nudged
            j = int(_pick(rng, (1, int(rng.integers(4, len(rows[0]))))))
            v = repr(float(rows[i][j]) * float(_pick(rng, (0.5, 0.99, 1.01, 2.0))) if _plain_float(rows[i][j])
                     is not None else 0.0)
        rows[i][j] = v
        name = f"hall cell {rows[0][j]} = {v[:10]!r}"
    elif kind == 3:
        rows.insert(i, list(rows[i]))
        name = "hall duplicated row"
    elif kind == 4:
        rows[1], rows[i] = rows[i], rows[1]
        name = "hall rows swapped"
    else:
        rows = rows[:int(_pick(rng, (1, 2)))] if rng.random() < 0.5 else [rows[0], *rows[1:] * 50]
        name = f"hall length {len(rows) - 1}"
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return _bytes_case(target, buf.getvalue().encode(), name)
