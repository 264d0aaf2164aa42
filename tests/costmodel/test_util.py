"""costmodel.util: atomic writes keep the old file on failure, leave no temporary, and use normal permissions;
jsonable, check_number and data_file."""

import math
import os
import stat

import numpy as np
import pytest

from hexcot.costmodel.errors import HexcotError, ParameterError
from hexcot.costmodel.util import atomic_write, atomic_write_text, check_number, data_file, jsonable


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


def test_jsonable_turns_numpy_and_non_finite_values_into_json():
    value = {
        1: (np.float64(1.5), np.int32(2), np.bool_(True)),
        "a": np.array([[math.inf, -1.0], [math.nan, 0]]),
        "s": "x",
        "n": None,
    }
    assert jsonable(value) == {"1": [1.5, 2, True], "a": [[None, -1.0], [None, 0.0]], "s": "x", "n": None}
    out = jsonable(value)
    assert type(out["1"][1]) is int and type(out["1"][2]) is bool


@pytest.mark.parametrize(
    "kwargs, value, message",
    [
        ({"gt": 0}, -1, "'x' must be finite and > 0: -1"),
        ({"gt": 0}, math.inf, "'x' must be finite and > 0: inf"),
        ({}, "3", "'x' must be a number: '3'"),
        ({}, True, "'x' must be a number: True"),
        ({"integer": True, "ge": 1}, 0, "'x' must be an integer >= 1: 0"),
        ({"integer": True, "ge": 1}, 2.0, "'x' must be an integer: 2.0"),
        ({"ge": 0, "le": 1, "unit": "-"}, 1.5, "'x' must be finite and >= 0 and <= 1 [-]: 1.5"),
    ],
)
def test_check_number_names_the_field_the_rule_and_the_value(kwargs, value, message):
    with pytest.raises(ParameterError) as err:
        check_number("x", value, error=ParameterError, **kwargs)
    assert str(err.value) == message
    assert isinstance(err.value, HexcotError) and isinstance(err.value, ValueError)


def test_check_number_returns_the_value_and_keeps_huge_integers_exact():
    assert check_number("x", np.float32(0.5), gt=0) == 0.5
    big = 10**400  # beyond float range: compared as an integer, not converted
    assert check_number("x", big, integer=True, ge=4) == big


def test_data_file_finds_the_shipped_table():
    assert data_file("cot_table.npz").is_file()


def test_one_file_lock_holder_at_a_time_and_a_waiter_may_give_up(tmp_path):
    from hexcot.costmodel.util import HAVE_FLOCK, file_lock, lock_fd

    if not HAVE_FLOCK:
        pytest.skip("no fcntl: locks are no-ops")
    path = tmp_path / ".lock"
    with file_lock(path):
        assert path.exists() and path.stat().st_size == 0  # created empty
        other = os.open(path, os.O_RDWR)  # another open file: another holder to flock
        try:
            assert not lock_fd(other, blocking=False)  # held
            waits = []

            def waiting():
                waits.append(1)
                if len(waits) == 3:
                    raise TimeoutError("gave up")

            with pytest.raises(TimeoutError), file_lock(path, poll_s=0.001, waiting=waiting):
                pass  # never reached: the lock is held above
            assert len(waits) == 3
        finally:
            os.close(other)
    other = os.open(path, os.O_RDWR)
    try:
        assert lock_fd(other, blocking=False)  # released at the end of the block
    finally:
        os.close(other)
    with file_lock(path, poll_s=0.001, waiting=lambda: pytest.fail("free: no wait")):
        pass
