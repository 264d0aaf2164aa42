"""The time budget's settle rate (api/budget.py): the robust estimator on a fake clock with noisy runs, the CPU
clock that does not count waiting for a core, and the cell budget it gives."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from hexcot.api import budget

CELLS = 65_536
TRUE_S = 0.014  # a run of the calibration grid at full speed (4.7 M cells/s)


class FakeClock:
    """A clock that advances by the next run's duration each time a run finishes: ``durations`` in order."""

    def __init__(self, durations):
        self.durations = list(durations)
        self.now = 100.0
        self.calls = 0

    def __call__(self) -> float:
        self.calls += 1
        if self.calls % 2 == 0:  # the end of a run
            self.now += self.durations.pop(0)
        return self.now


def test_noise_that_slows_runs_does_not_lower_the_estimate():
    rng = np.random.default_rng(0)
    for trial in range(200):
        slow = 1.0 + rng.exponential(1.5, budget.CALIBRATION_RUNS)  # each run slowed by 0-10x
        if trial % 3 == 0:
            slow[0] = 40.0  # the first run loads the compiled search
        slow[rng.integers(1 if trial % 3 == 0 else 0, budget.CALIBRATION_RUNS)] = 1.0  # one had a core to itself
        clock = FakeClock(TRUE_S * slow)
        rate = budget.robust_rate(lambda: CELLS, clock=clock)
        assert rate == pytest.approx(CELLS / TRUE_S, rel=1e-9)
        assert not clock.durations  # every run timed


def test_the_old_best_of_three_was_2_5x_low_where_the_robust_estimate_is_not():
    slow = [2.5, 2.7, 2.5, 1.0, 3.0, 2.6, 1.2]  # a busy start: the first three runs shared the core
    best_of_three = budget.robust_rate(lambda: CELLS, runs=3, clock=FakeClock(slow[:3]))
    assert best_of_three == pytest.approx(CELLS / 2.5)
    assert budget.robust_rate(lambda: CELLS, clock=FakeClock(slow)) == pytest.approx(CELLS / 1.0)


def test_zero_cells_or_zero_time_do_not_divide_by_zero():
    assert budget.robust_rate(lambda: 0, runs=2, clock=FakeClock([0.0, 0.0])) == pytest.approx(1e6)
    with pytest.raises(ValueError, match="'runs' must be >= 1: 0"):
        budget.robust_rate(lambda: 1, runs=0)


def test_the_default_clock_does_not_count_waiting_for_a_core():
    """time.thread_time, the default: a run that sleeps (as if the scheduler took its core away) costs no time."""

    def run() -> int:
        t0 = time.thread_time()
        while time.thread_time() - t0 < 0.01:  # 10 ms of work
            pass
        time.sleep(0.05)  # 50 ms off the CPU
        return 1000

    rate = budget.robust_rate(run, runs=2)
    assert 1000 / 0.02 < rate <= 1000 / 0.01  # 10 ms of CPU per run: with the sleep it would be 1000 / 0.06


def test_the_calibration_is_measured_once_and_halved(monkeypatch):
    calls = []
    monkeypatch.setattr(budget, "_rate", None)
    monkeypatch.setattr(budget, "robust_rate", lambda run, **kw: calls.append(run()) or 4e6)
    threads = [threading.Thread(target=budget.measured_settle_rate) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert budget.measured_settle_rate() == budget.SAFETY * 4e6
    assert calls == [budget.CALIBRATION_SIDE**2]  # one real run of the calibration grid, fully settled


def test_the_cell_budget_from_the_rate():
    assert budget.cell_budget(20_000_000, 10.0, 2e6, 1) == (20_000_000, False)
    assert budget.cell_budget(20_000_000, 1.0, 2e6, 2) == (1_000_000, True)
