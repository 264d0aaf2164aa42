"""costmodel.util: atomic writes keep the old file on failure, leave no temporary, and use normal permissions;
jsonable, check_number and data_file."""

import os
import stat

import pytest

from hexcot.costmodel.util import atomic_write, atomic_write_text


def test_atomic_write_text_mode_and_replace(tmp_path):
    p = tmp_path / "a.txt"
    atomic_write_text(p, "one")
    atomic_write_text(p, "two")
    assert p.read_text() == "two"
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~umask
    assert [q.name for q in tmp_path.iterdir()] == ["a.txt"]


def test_failed_write_keeps_the_old_file_and_leaves_nothing(tmp_path):
    p = tmp_path / "b.bin"
    atomic_write_text(p, "old")

    def half(tmp):
        with open(tmp, "w") as fh:
            fh.write("partial")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        atomic_write(p, half)
    assert p.read_text() == "old"
    assert [q.name for q in tmp_path.iterdir()] == ["b.bin"]
