"""Atomic writes: a failed write leaves the old file and no temporary file behind."""

from __future__ import annotations

import pytest

from evo.atomic import atomic_path, atomic_write_text


def test_a_failed_write_keeps_the_old_file(tmp_path):
    target = tmp_path / "config.toml"
    atomic_write_text(target, "old = 1\n")
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("new = half")
            raise RuntimeError("disk pulled")
    assert target.read_text() == "old = 1\n"
    assert [p.name for p in tmp_path.iterdir()] == ["config.toml"]


def test_a_write_replaces_and_is_readable(tmp_path):
    target = tmp_path / "sub" / "x.csv"
    atomic_write_text(target, "a,b\n")
    atomic_write_text(target, "a,b\n1,2\n")
    assert target.read_text() == "a,b\n1,2\n"
    assert oct(target.stat().st_mode & 0o777) == "0o644"
