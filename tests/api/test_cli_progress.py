"""The CLI's notice of a first run that compiles the search kernels (on a terminal only)."""

import io

import numpy as np

from hexcot.api.cli.progress import compiled_cache_missing, note_first_compile
from hexcot.planner import Cell, Terrain, _search, plan_route


class Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_the_notice_says_so_only_when_the_kernel_cache_is_missing_and_only_on_a_terminal(monkeypatch, tmp_path):
    plan_route(Terrain(np.zeros((4, 4)), 1.0), Cell(0, 0), Cell(3, 3))  # compiled (and cached) by now
    cache_file = _search.grid_search._cache._cache_file
    assert not compiled_cache_missing()
    quiet = Tty()
    note_first_compile(quiet)
    assert quiet.getvalue() == ""
    monkeypatch.setattr(cache_file, "_index_path", str(tmp_path / "no-such.nbi"))
    assert compiled_cache_missing()
    loud, piped = Tty(), io.StringIO()
    note_first_compile(loud)
    note_first_compile(piped)
    assert "first run: compiling the search kernels" in loud.getvalue() and piped.getvalue() == ""
