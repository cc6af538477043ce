"""The run folder: the one reader and writer of a run's files (thesis: "Finding optimal
algorithm settings"; SPEC §6; docs/search.md "Run folders"). ``evo evolve``, ``export``,
``compare`` and ``convert-run`` go through :class:`RunFolder`.

A run lives in ``runs/NAME/``:

- ``settings.toml``: the resolved settings (:mod:`evo.search.settings`);
- ``history.csv``: one row per generation: generation, evaluations (so far), best, mean,
  median, worst, elapsed_s, best_so_far;
- ``evaluations.csv``: every evaluated genome: generation, index, the genes, score, the
  breakdown metrics (``<quantity>_<statistic>``) and the score per group (``group_<regime>``);
  a raced run adds :data:`RACING_COLUMNS` (whether the genome was scored on every scenario,
  the rungs it was scored on, its partial objective and its lower bound; a stopped genome's
  score is a ranking key and its breakdown covers the scenarios it was scored on);
- ``hall_of_fame.csv`` (rank, score, generation, index, genes) and ``best.toml``;
- ``validation.csv`` (``--validation`` runs only): the hall of fame at the last validation
  point with each entry's validation score (:mod:`evo.search.validation`);
- ``checkpoint.json``: data only (no pickle): a first line ``EVOCKPT2 <length> <sha256>``,
  then the JSON payload (strategy state with its RNG state, hall of fame, counters, the CSVs'
  byte lengths and SHA-256 up to the checkpoint, the settings' digest);
- ``.lock``: held (``flock``) while a process runs the run.

Numbers are written with Python's ``repr`` (shortest round-trip form), so they read back bit
for bit. No file of a run folder is opened through a symbolic link: a link is refused.
"""

from __future__ import annotations

import contextlib
import csv
import fcntl
import hashlib
import io
import json
import os
from pathlib import Path
from typing import Any, Iterator, Sequence

import numpy as np

from evo import __version__
from evo.atomic import WriteError, atomic_write_bytes, atomic_write_text
from evo.errors import EvoError, not_a_file, not_a_folder
from evo.limits import MAX_DATA_BYTES, parse_json, size_text
from evo.tomlfile import dumps_toml, read_toml

CHECKPOINT_MAGIC = "EVOCKPT2"
HISTORY_COLUMNS: tuple[str, ...] = ("generation", "evaluations", "best", "mean", "median", "worst",
                                    "elapsed_s", "best_so_far")
FILES: tuple[str, ...] = ("settings.toml", "history.csv", "evaluations.csv", "hall_of_fame.csv", "best.toml",
                          "checkpoint.json", ".lock", "validation.csv", "rescores.csv")
#: rescores.csv (a run with --refresh): each hall-of-fame entry's score on each new training
#: draw, the entry named by where it was first evaluated (evo/search/refresh.py).
RESCORE_COLUMNS: tuple[str, ...] = ("generation", "draw", "of_generation", "of_index", "score")
LEGACY_CHECKPOINT = "checkpoint.pkl"


def fmt(v: Any) -> str:
    """A CSV cell: bools lower-case, ints plain, floats by ``repr`` (exact round trip)."""
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v)).lower()
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    return str(v)


def csv_line(values: Sequence[Any]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([fmt(v) for v in values])
    return buf.getvalue()


#: The columns a raced run's evaluations.csv adds (:mod:`evo.search.racing`).
RACING_COLUMNS: tuple[str, ...] = ("complete", "rungs", "partial_score", "bound")


def evaluation_columns(genes: Sequence[str], breakdown: Sequence[str], groups: Sequence[str],
                       racing: bool = False) -> list[str]:
    return ["generation", "index", *genes, "score", *breakdown, *(f"group_{g}" for g in groups),
            *(RACING_COLUMNS if racing else ())]


def hall_columns(genes: Sequence[str]) -> list[str]:
    return ["rank", "score", "generation", "index", *genes]


def _is_number_text(v: str) -> bool:
    try:
        float(v)
    except ValueError:
        return False
    return len(v) <= 4300


#: The ranked files (at most 10,000 entries of a few hundred bytes each) and their size limit.
RANKED_FILES: tuple[str, ...] = ("hall_of_fame.csv", "validation.csv")
RANKED_BYTES = 64 * 2**20


class RunFolder:
    """A run's folder and its files (see the module docstring)."""

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)

    def file(self, name: str) -> Path:
        """The path of one of the run's files; refuses a symbolic link."""
        p = self.path / name
        if p.is_symlink():
            raise EvoError(f"{p}: is a symbolic link; a run folder's files must be plain files (refusing to follow it)")
        return p

    def exists(self, name: str) -> bool:
        return self.file(name).exists()

    # settings ---------------------------------------------------------------------------

    def check_is_run(self) -> None:
        why = not_a_folder(self.path) or not_a_file(self.file("settings.toml"))
        if why:
            raise EvoError(f"{self.path if not_a_folder(self.path) else self.file('settings.toml')}: {why}")
        if not self.path.is_dir():
            raise EvoError(f"{self.path}: no such run folder")
        if not self.file("settings.toml").is_file():
            raise EvoError(f"{self.path}: not a run folder (no settings.toml)")

    def settings(self) -> Any:
        """The run's :class:`~evo.search.settings.RunSettings`; one clear error otherwise."""
        from evo.search.settings import RunSettings

        self.check_is_run()
        path = self.file("settings.toml")
        return RunSettings.from_dict(read_toml(path, "settings file"), str(path))

    def write_settings(self, settings: Any) -> None:
        from evo.search.settings import RUN_FORMAT

        atomic_write_text(self.file("settings.toml"),
                          f"# evo evolve run settings (run format {RUN_FORMAT}); written by evo {__version__}\n"
                          + dumps_toml(settings.to_dict(), inline_arrays=False))

    # CSVs -------------------------------------------------------------------------------

    def append(self, name: str, text: str) -> int:
        """Append ``text``, flushed to disk; the file's new length."""
        try:
            fd = os.open(self.file(name), os.O_WRONLY | os.O_APPEND | os.O_NOFOLLOW)
            with os.fdopen(fd, "a") as fh:
                fh.write(text)
                fh.flush()
                os.fsync(fh.fileno())
                return fh.tell()
        except OSError as exc:  # a full disk: the checkpoint still holds the length before this append
            raise WriteError(f"{self.file(name)}: cannot write ({exc.strerror or exc}); resume the run with "
                             f"--resume once there is room") from None

    def prefix_digest(self, name: str, length: int) -> "hashlib._Hash":
        """SHA-256 of the first ``length`` bytes; :class:`EvoError` if the file is shorter."""
        path = self.file(name)
        if path.is_dir():
            raise EvoError(f"{path}: is a folder, not a file; refusing to resume")
        why = not_a_file(path)  # a FIFO would block the open
        if why and not path.is_symlink():
            raise EvoError(f"{path}: {why}; refusing to resume")
        try:
            fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
        except FileNotFoundError:
            raise EvoError(f"{path}: missing; refusing to resume") from None
        with os.fdopen(fd, "rb") as fh:
            size = os.fstat(fh.fileno()).st_size
            if size < length:
                raise EvoError(f"{path}: shorter ({size} bytes) than its checkpoint says ({length}); "
                               f"refusing to resume")
            h = hashlib.sha256(fh.read(length))
        return h

    def prefix(self, name: str, length: int) -> bytes:
        """The first ``length`` bytes of one of the run's files (never through a link)."""
        fd = os.open(self.file(name), os.O_RDONLY | os.O_NOFOLLOW)
        with os.fdopen(fd, "rb") as fh:
            return fh.read(length)

    def truncate(self, name: str, length: int) -> None:
        fd = os.open(self.file(name), os.O_WRONLY | os.O_NOFOLLOW)
        try:
            os.ftruncate(fd, length)
        finally:
            os.close(fd)

    def read_csv(self, name: str) -> list[list[str]]:
        """A run file's rows, its size checked before it is read (a ranked file, the hall of
        fame or validation.csv, holds at most :data:`RANKED_BYTES`; the logs
        :data:`~evo.limits.MAX_DATA_BYTES`)."""
        path = self.file(name)
        why = not_a_file(path)
        if why and not path.is_dir():
            raise EvoError(f"{path}: {why}")
        limit = RANKED_BYTES if name in RANKED_FILES else MAX_DATA_BYTES
        try:
            size = path.stat().st_size if path.is_file() else 0
            if size > limit:
                raise EvoError(f"{path}: {size_text(size)} is more than the {size_text(limit)} a run's {name} may hold")
            with open(path, newline="", encoding="utf-8") as fh:
                return list(csv.reader(fh))
        except IsADirectoryError:
            raise EvoError(f"{path}: is a folder, not a file") from None
        except FileNotFoundError:
            raise EvoError(f"{path}: missing") from None
        except (UnicodeDecodeError, csv.Error) as exc:
            raise EvoError(f"{path}: not a CSV file evo wrote ({exc})") from None

    def hall_of_fame(self, genes: Any) -> list[dict[str, Any]]:
        """The hall of fame's rows, validated against the run's :class:`GeneSpace`: rank, score,
        generation, index and a genome inside the space."""
        path = self.file("hall_of_fame.csv")
        why = not_a_file(path)
        if why:
            raise EvoError(f"{path}: {why}")
        if not path.is_file():
            raise EvoError(f"{self.path}: no hall_of_fame.csv yet (no generation has finished)")
        rows = self.read_csv("hall_of_fame.csv")
        want = hall_columns(genes.names)
        if not rows or rows[0] != want:
            raise EvoError(f"{path}: line 1: columns do not match the run's search space")
        out = []
        for line, row in enumerate(rows[1:], start=2):
            if len(row) != len(want):
                raise EvoError(f"{path}: line {line}: {len(row)} fields, the header has {len(want)}")
            try:
                rank, gen, index = int(row[0]), int(row[2]), int(row[3])
                score = float(row[1])
                genome = [float(v) for v in row[4:]]
            except ValueError:  # text, or an integer past Python's digit limit (whose hint is not for users)
                bad = next((v for v in row[:4] if not _is_number_text(v)), None)
                raise EvoError(f"{path}: line {line}: rank, generation and index must be integers and score and "
                               f"genes numbers" + (f", got {bad[:40]!r}" if bad is not None else "")) from None
            if rank != line - 1 or not np.isfinite(score) or not np.all(np.isfinite(genome)):
                raise EvoError(f"{path}: line {line}: rank {row[0]}, score {row[1]}: not a valid hall-of-fame row")
            try:
                genes.check_genome(genome)
            except EvoError as exc:
                raise EvoError(f"{path}: line {line}: {exc}") from None
            out.append({"rank": rank, "score": score, "generation": gen, "index": index, "genome": genome})
        return out

    # checkpoint -------------------------------------------------------------------------

    def write_checkpoint(self, payload: dict[str, Any]) -> None:
        body = json.dumps(payload, sort_keys=True).encode()
        head = f"{CHECKPOINT_MAGIC} {len(body)} {hashlib.sha256(body).hexdigest()}\n".encode()
        atomic_write_bytes(self.file("checkpoint.json"), head + body)

    def read_checkpoint(self) -> dict[str, Any]:
        """A checkpoint's payload, as plain data; :class:`EvoError` if missing, truncated,
        damaged or of an older evo (a pickle, which is never loaded here)."""
        path = self.file("checkpoint.json")
        if not path.exists() and self.file(LEGACY_CHECKPOINT).exists():
            raise EvoError(f"{self.path}: a run of an older evo (a pickle checkpoint, which evo no longer loads); "
                           f"if you trust where the folder came from, convert it with "
                           f"'evo convert-run {self.path} --trust'")
        why = not_a_file(path)  # a FIFO would block the open; a link is refused by O_NOFOLLOW below
        if why and not path.is_symlink():
            raise EvoError(f"{path}: {why}; refusing to resume")
        try:
            fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
            with os.fdopen(fd, "rb") as fh:
                size = os.fstat(fh.fileno()).st_size
                if size > MAX_DATA_BYTES:
                    raise EvoError(f"{path}: {size_text(size)} is more than the {size_text(MAX_DATA_BYTES)} "
                                   f"a checkpoint may hold; refusing to resume")
                blob = fh.read(MAX_DATA_BYTES + 1)
        except FileNotFoundError:
            raise EvoError(f"{path}: no checkpoint (the run stopped before its first generation ended); "
                           f"delete {self.path} and start the run again") from None
        except OSError as exc:
            raise EvoError(f"{path}: cannot read ({exc.strerror})") from None
        head, _, body = blob.partition(b"\n")
        parts = head.split(b" ")
        if len(parts) != 3 or parts[0] != CHECKPOINT_MAGIC.encode() or not parts[1].isdigit():
            raise EvoError(f"{path}: not an evo checkpoint, or truncated ({len(blob)} bytes); refusing to resume")
        n = int(parts[1])
        if len(body) > n:  # bytes appended after a whole checkpoint: not a truncation
            raise EvoError(f"{path}: {len(body) - n} extra bytes after the end of the checkpoint ({n} payload "
                           f"bytes); refusing to resume")
        if len(body) != n:
            raise EvoError(f"{path}: checkpoint truncated ({len(body)} of {n} payload bytes); refusing to resume")
        if hashlib.sha256(body).hexdigest().encode() != parts[2]:
            raise EvoError(f"{path}: checkpoint checksum mismatch (the file is damaged); refusing to resume")
        try:
            payload = parse_json(body.decode("utf-8"), str(path), EvoError)
        except UnicodeDecodeError as exc:
            raise EvoError(f"{path}: not valid checkpoint data ({exc}); refusing to resume") from None
        if not isinstance(payload, dict) or payload.get("run_format") != 2:
            raise EvoError(f"{path}: checkpoint of run format {payload.get('run_format') if isinstance(payload, dict) else None!r}, "
                           f"this evo reads 2")
        return payload

    # lock -------------------------------------------------------------------------------

    def is_locked(self) -> bool:
        """Whether an evo process holds the run's lock now (read-only: no lock file is made)."""
        path = self.file(".lock")
        if not path.is_file() or path.is_symlink():
            return False
        try:
            fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
        except OSError:
            return False  # unreadable: no process of ours made it
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        finally:
            os.close(fd)  # closing releases the shared lock taken
        return False

    @contextlib.contextmanager
    def lock(self) -> Iterator[None]:
        """Hold the run's exclusive lock (released by the kernel even on SIGKILL)."""
        path = self.file(".lock")
        try:
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_NOFOLLOW, 0o644)
        except OSError as exc:
            raise EvoError(f"{path}: cannot take the run's lock ({exc.strerror})") from None
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise EvoError(f"{self.path}: another evo process is running this run") from None
            yield
        finally:
            os.close(fd)
