"""docs/api.md's worked /route example is what the service answers today (not a transcript that drifts)."""

import json
import re
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from hexcot.api.app import create_app
from hexcot.api.settings import Settings

DOC = Path(__file__).resolve().parents[2] / "docs" / "api.md"
EXAMPLE = re.compile(
    r"```\n\$ curl -s -X POST localhost:8000/route -H 'content-type: application/json' \\\n"
    r"\s+-d '(?P<body>\{[^\n]*\})'\n```\n\n```json\n(?P<answer>\{.*?\n\})\n```",
    re.S,
)


def close(got, want, where="answer"):
    """Equal JSON, floats to 1e-12 relative (the same arithmetic; a libm may differ in the last bit)."""
    if isinstance(want, dict):
        assert isinstance(got, dict) and got.keys() == want.keys(), where
        for k in want:
            close(got[k], want[k], f"{where}.{k}")
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), where
        for i, (g, w) in enumerate(zip(got, want, strict=True)):
            close(g, w, f"{where}[{i}]")
    elif isinstance(want, float) and not isinstance(got, bool):
        assert got == pytest.approx(want, rel=1e-12, abs=1e-15), where
    else:
        assert got == want, where


def test_the_route_example_is_the_services_answer(tmp_path):
    examples = EXAMPLE.findall(DOC.read_text(encoding="utf-8"))
    assert len(examples) == 1, "docs/api.md should hold one worked /route example (curl, then its JSON)"
    body, answer = (json.loads(x) for x in examples[0])
    with TestClient(create_app(Settings(data_dir=tmp_path))) as client:
        r = client.post("/route", json=body)
    assert r.status_code == 200, r.text
    close(r.json(), answer)
    assert answer["vertices"] == len(answer["geojson"]["geometry"]["coordinates"]) == 6  # the doc's words
