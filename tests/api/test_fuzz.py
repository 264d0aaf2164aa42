"""Schemathesis against hexcot's own OpenAPI schema, in process: every operation gets schema-valid and
schema-breaking requests (a fixed seed, a bounded number of examples each), and every answer must be documented
(status code, content type, body matching the schema, the error shape), no request may produce a 5xx, and
schema-breaking input must be refused. A schema-valid request may still be refused, but only for a rule the
schema cannot state (a point outside the terrain, no route, a file that is not a terrain, ...): the codes each
operation may answer such a request with are listed in SEMANTIC below.

The fuzzed app has small limits (50 000 settled cells per search, 64 KiB uploads, 4 096-cell terrains) so that a
route or range query costs milliseconds, and builds the tables of the robots the fuzzer adds on a tiny grid (108
points, about a second each; two may wait). See docs/hardening.md.
"""

from __future__ import annotations

import atexit
import io
import re
import shutil
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

schemathesis = pytest.importorskip("schemathesis")
from fuzzing import examples  # noqa: E402
from hypothesis import HealthCheck, given  # noqa: E402
from hypothesis import settings as hyp_settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra import numpy as hnp  # noqa: E402
from schemathesis.specs.openapi.checks import positive_data_acceptance  # noqa: E402

from hexcot.api.app import create_app  # noqa: E402
from hexcot.api.settings import Settings  # noqa: E402
from hexcot.api.store import BUNDLED  # noqa: E402
from hexcot.costmodel.catalog import grid_from_dict  # noqa: E402

MAX_EXAMPLES = 60
"""Hypothesis examples per operation and phase (the coverage phase adds its boundary cases on top)."""

_DATA_DIR = Path(tempfile.mkdtemp(prefix="hexcot-fuzz-"))
atexit.register(shutil.rmtree, _DATA_DIR, ignore_errors=True)

SETTINGS = Settings(
    data_dir=_DATA_DIR,
    # the fuzzer is one client sending thousands of requests: the per-client limits (tests/api/test_access.py) lifted
    rate_queries="100000/s",
    rate_uploads="100000/s",
    rate_builds="100000/s",
    max_upload_bytes=65536,
    max_cells=4096,
    max_settled=50_000,
    max_raster_cells=400,
    graph_cache_size=4,
    max_concurrent_queries=2,
    max_storage_bytes=64 * 1024 * 1024,
    time_budget_s=5.0,
    robot_grid=grid_from_dict(
        {
            "incline_rad": [0, 0.1, 0.2, 0.3],
            "course_rad": [0, 1.5707963267948966, 3.141592653589793],
            "mu": [0.3, 0.5, 0.8],
            "k_s_n_per_m": [50, 100, 1000],
        }
    ),
    max_build_queue=2,
)
APP = create_app(SETTINGS)

with warnings.catch_warnings():
    warnings.simplefilter("ignore")  # schemathesis's own deprecation notices, not about our code
    schema = schemathesis.openapi.from_asgi("/openapi.json", APP)

_NOT_READY = {("robot_not_ready", "robot")}  # 409: a robot whose table is not built (yet)
SEMANTIC = {
    # operation: {(code, field or None)} a schema-valid request may be refused with (422 unless noted)
    "POST /route": _NOT_READY
    | {
        ("out_of_terrain", "start"),
        ("out_of_terrain", "goal"),
        ("no_route", None),
        ("no_route", "start"),
        ("no_route", "goal"),
        ("over_limit", None),
        ("invalid_input", "surface.layers"),
        # a {lon, lat} point on a terrain without a CRS
        ("invalid_input", "start.lon"),
        ("invalid_input", "goal.lon"),
        # a battery 'efficiency' other than 1 for a robot whose electrical model has its own drivetrain
        ("invalid_input", "battery"),
        # a k_s spread above 1/3 on a terrain's own surfaces; a sampled model out of range
        ("invalid_input", "uncertainty.mu_sd"),
        ("invalid_input", "uncertainty.ks_rel_sd"),
        ("invalid_input", "uncertainty"),
        # a legend class spread on a terrain without that class, or outside the table's axes
        ("invalid_input", "uncertainty.classes"),
        ("invalid_input", "uncertainty.classes_vary"),
        # 'robust' without 'uncertainty'; 'confidence' without 'uncertainty' and a battery
        ("invalid_input", "robust"),
        ("invalid_input", "confidence"),
    },
    "POST /range": _NOT_READY
    | {
        ("out_of_terrain", "start"),
        ("no_route", "start"),
        ("no_route", None),
        ("over_limit", None),
        ("over_limit", "raster"),
        ("invalid_input", "surface.layers"),
        ("invalid_input", "start.lon"),  # a {lon, lat} point on a terrain without a CRS
        ("invalid_input", "battery"),  # a battery 'efficiency' beside a robot's own drivetrain
        ("invalid_input", "uncertainty.mu_sd"),  # a k_s spread above 1/3 on a terrain's own surfaces
        ("invalid_input", "uncertainty.ks_rel_sd"),
        ("invalid_input", "uncertainty"),  # a sampled electrical model out of range
        ("invalid_input", "uncertainty.classes"),  # a legend class the terrain lacks, a spread off the table
        ("invalid_input", "uncertainty.classes_vary"),
    },
    # With 'course', 'slope' is a plane's incline and must be >= 0 (docs/api.md, GET /cot); another robot's table
    # may cover fewer surfaces than the default one the schema states.
    "GET /cot": _NOT_READY | {("invalid_input", "slope"), ("invalid_input", "mu"), ("invalid_input", "ks")},
    "GET /cot/curve": _NOT_READY | {("invalid_input", "mu"), ("invalid_input", "ks")},
    "GET /robots/{robot_id}": {("robot_not_ready", "robot")},
    "DELETE /robots/{robot_id}": {("robot_not_ready", None)},  # 409 while its table builds: delete it after
    # A mission's waypoints (waypoints[i], numbered as "waypoints[]" here) may coincide, lie off the terrain, or be
    # impassable or unreachable, which no schema can tell.
    "POST /mission": _NOT_READY
    | {
        ("out_of_terrain", "start"),
        ("out_of_terrain", "end"),
        ("out_of_terrain", "waypoints[]"),
        ("no_route", None),
        ("no_route", "start"),
        ("no_route", "end"),
        ("no_route", "waypoints[]"),
        ("invalid_input", "waypoints[]"),
        ("invalid_input", None),
        ("invalid_input", "priorities"),  # one per waypoint: a rule between two fields
        ("invalid_input", "end"),  # not with return_to_start
        # a {lon, lat} point on a terrain without a CRS
        ("invalid_input", "start.lon"),
        ("invalid_input", "end.lon"),
        ("invalid_input", "waypoints[].lon"),
        ("over_limit", None),
        ("invalid_input", "surface.layers"),
        # 'confidence' without 'uncertainty' and a battery; the uncertainty refusals of /route and /range
        ("invalid_input", "confidence"),
        ("invalid_input", "battery"),
        ("invalid_input", "uncertainty"),
        ("invalid_input", "uncertainty.mu_sd"),
        ("invalid_input", "uncertainty.ks_rel_sd"),
        ("invalid_input", "uncertainty.classes"),
        ("invalid_input", "uncertainty.classes_vary"),
    },
    # Rules between parameters (hip_spacing <= body_length / 2, alpha_0 + alpha_step < pi/2), a robot that cannot
    # walk (a simulation's verdict), a name taken by another robot, and the build queue's limit.
    "POST /robots": {
        ("invalid_input", "params.hip_spacing"),
        ("invalid_input", "params.alpha_0"),
        ("invalid_input", "params"),
        ("invalid_input", "electrical"),  # a drivetrain given both as 'efficiency' and as 'motor'
        ("name_taken", "name"),
        ("queue_full", None),
    },
    # A terrain file's content and which options its format takes (the suffix is in the part's file name)
    # are beyond a JSON schema.
    "POST /terrains": {
        ("bad_terrain", "file"),
        ("invalid_input", "file"),
        ("invalid_input", "cell_size"),
        ("invalid_input", "z_scale"),
        ("invalid_input", "z_offset"),
        ("invalid_input", "nodata"),
        ("invalid_input", "crs"),
        ("too_large", "file"),
        ("storage_full", "file"),
        # the GIS inputs: 'prj' with 'crs' or on another format, a band or class raster the file does not fit,
        # 'classes' without 'legend' (and back), a legend that is not one, options of other formats
        ("invalid_input", "prj"),
        ("invalid_input", "band"),
        ("invalid_input", "resampling"),
        ("invalid_input", "classes"),
        ("invalid_input", "legend"),
        ("bad_terrain", "band"),
        ("bad_terrain", "crs"),
        ("bad_terrain", "classes"),
        ("bad_terrain", "legend"),
        ("bad_terrain", "resampling"),
        ("too_large", "classes"),
    },
}
"""Refusals of schema-valid requests that are the service working as documented (docs/api.md, Errors)."""


def _positive_refusals_are_semantic(ctx, response, case) -> None:
    """A schema-valid request gets 2xx, 404 (an unknown terrain id), or a refusal listed in SEMANTIC."""
    meta = case.meta
    if meta is None or not meta.generation.mode.is_positive or response.status_code < 400:
        return None
    if response.status_code == 404:
        return None
    err = response.json()["error"]
    allowed = SEMANTIC.get(case.operation.label, set())
    field = re.sub(r"\[\d+\]", "[]", err.get("field") or "") or None
    assert (err["code"], field) in allowed, (
        f"{case.operation.label}: a schema-valid request was refused with {response.status_code} "
        f"{err['code']} (field {err.get('field')!r}): {err['message']}"
    )
    return None


def _errors_are_clean(ctx, response, case) -> None:
    """Every error has the one body shape, and no traceback or server path."""
    if response.status_code < 400:
        return None
    body = response.json()
    assert set(body) == {"error"} and {"code", "message"} <= set(body["error"]), body
    text = response.text
    for leak in ("Traceback", str(_DATA_DIR), "/work/", "site-packages", '.py"'):
        assert leak not in text, (leak, text)
    return None


@schema.parametrize()
@hyp_settings(max_examples=examples(MAX_EXAMPLES), suppress_health_check=list(HealthCheck))
def test_every_answer_is_documented(case):
    response = case.call()
    case.validate_response(
        response,
        excluded_checks=[positive_data_acceptance],
        additional_checks=[_positive_refusals_are_semantic, _errors_are_clean],
    )


# --------------------------------------------------------------------------------------------------------------
# The same checks with the terrain id fixed to a bundled one and, half the time, points inside it: the fuzzer's
# own ids are almost always unknown (404), so without this the searches would hardly run.

BUNDLED_IDS = tuple(BUNDLED)
_IN_GRID = st.fixed_dictionaries({"row": st.integers(0, 400), "col": st.integers(0, 400)})


def _on_bundled(case, data) -> None:
    body = case.body
    body["terrain"] = data.draw(st.sampled_from(BUNDLED_IDS), label="terrain")
    for key in ("start", "goal"):
        if key in body and data.draw(st.booleans(), label=f"{key} in the grid"):
            body[key] = data.draw(_IN_GRID, label=key)


@hyp_settings(max_examples=examples(3 * MAX_EXAMPLES), suppress_health_check=list(HealthCheck))
@given(case=schema["/route"]["POST"].as_strategy() | schema["/range"]["POST"].as_strategy(), data=st.data())
def test_queries_on_the_bundled_terrains(case, data):
    _on_bundled(case, data)
    response = case.call()
    case.validate_response(
        response,
        excluded_checks=[positive_data_acceptance],
        additional_checks=[_positive_refusals_are_semantic, _errors_are_clean],
    )


# --------------------------------------------------------------------------------------------------------------
# Uploads of well-formed files with fuzzed contents (the schema's "binary" is random bytes, which no loader
# reads): shapes from 1 x 1 past max_cells, any float (NaN, inf, 1e308, subnormals) or integer dtype, and
# any cell size, through each format. Every answer is 201 or a documented refusal, and only a 201 leaves files.

_ARRAYS = st.tuples(st.integers(1, 70), st.integers(1, 70)).flatmap(
    lambda shape: st.one_of(
        hnp.arrays(np.float64, shape, elements=st.floats(allow_nan=True, allow_infinity=True)),
        hnp.arrays(np.float32, shape, elements=st.floats(-1e4, 1e4, width=32)),
        hnp.arrays(np.int16, shape),
        hnp.arrays(np.uint16, shape),
    )
)
_CELL = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.05, 1.0, 30.0]))


def _file(kind: str, heights: np.ndarray, cell: float) -> tuple[str, bytes, dict]:
    text = repr(float(cell))
    if kind == "npy":
        buf = io.BytesIO()
        np.save(buf, heights)
        return "f.npy", buf.getvalue(), {"cell_size": text}
    if kind == "asc":
        rows, cols = heights.shape
        head = f"ncols {cols}\nnrows {rows}\nxllcorner 0\nyllcorner 0\ncellsize {text}\nNODATA_value -9999\n"
        body = "\n".join(" ".join(repr(float(v)) for v in row) for row in heights)
        return "f.asc", (head + body + "\n").encode(), {}
    levels = np.clip(np.nan_to_num(heights), 0, 65535).astype(np.uint16)
    buf = io.BytesIO()
    Image.fromarray(levels).save(buf, format="PNG")
    return "f.png", buf.getvalue(), {"cell_size": text, "z_scale": "0.001"}


@hyp_settings(max_examples=examples(2 * MAX_EXAMPLES), suppress_health_check=list(HealthCheck))
@given(kind=st.sampled_from(["npy", "asc", "png"]), heights=_ARRAYS, cell=_CELL)
def test_uploads_of_fuzzed_files(kind, heights, cell):
    filename, content, form = _file(kind, heights, cell)
    before = _stored()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        from fastapi.testclient import TestClient
    response = TestClient(APP).post("/terrains", files={"file": (filename, content)}, data=form)
    assert response.status_code in (201, 413, 422, 507), response.text
    schema["/terrains"]["POST"].validate_response(response)
    _errors_are_clean(None, response, None)
    after = _stored()
    if response.status_code == 201:
        tid = response.json()["id"]
        assert after - before == {f"{tid}.npz", f"{tid}.json"}
        assert response.json()["shape"] == list(heights.shape)
    else:
        assert after == before, after ^ before


def _stored() -> set[str]:
    return {p.name for p in (_DATA_DIR / "terrains").iterdir()}
