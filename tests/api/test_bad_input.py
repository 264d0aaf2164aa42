"""Bad terrain input, through the API and the CLI: malformed and corrupt files, wrong dtypes, degenerate grids,
NaN and infinity, absurd cell sizes, files that declare 10^5 x 10^5 cells (refused before any large allocation),
and path-like or unicode ids and names. Each gets a clear 4xx from ``POST /terrains`` (the one error shape, no
traceback or server path), a one-line error with exit status 2 from ``hexcot terrain info``, and leaves nothing
in the data dir. See docs/hardening.md.
"""

from __future__ import annotations

import io
import resource
import struct
import tracemalloc
import warnings
import zipfile
import zlib
from contextlib import contextmanager
from urllib.parse import quote

import numpy as np
import pytest
from PIL import Image

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

from hexcot.api.app import create_app
from hexcot.api.cli import main as cli
from hexcot.api.settings import Settings
from hexcot.api.store import ID_PATTERN

HUGE = 100_000  # rows and columns a hostile header declares: 10^10 cells, 80 GB of float64
MEMORY_LIMIT = 16 * 1024 * 1024  # [bytes] traced allocations and RSS growth allowed while refusing one such file


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("bad-input-data")


@pytest.fixture(scope="module")
def client(data_dir):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        # hundreds of uploads from one client in seconds: the per-client limits (tests/api/test_access.py) lifted
        return TestClient(create_app(Settings(data_dir=data_dir, rate_uploads="100000/s", rate_queries="100000/s")))


def stored(data_dir) -> set[str]:
    """Every file in the store, temporaries (dot files) included."""
    return {p.name for p in (data_dir / "terrains").iterdir()}


def assert_clean_error(r, status: int, code: str, field: str | None = None) -> dict:
    assert r.status_code == status, r.text
    body = r.json()
    assert set(body) == {"error"} and body["error"]["code"] == code, body
    message = body["error"]["message"]
    assert message and "\n" not in message
    for leak in ("Traceback", "/tmp", "/work/", "site-packages", ".upload-", 'File "'):
        assert leak not in r.text, (leak, r.text)
    if field is not None:
        assert body["error"].get("field") == field, body
    return body["error"]


def run_cli(*argv) -> int:
    """``hexcot ARGV`` in process; argparse's own errors exit through SystemExit."""
    try:
        return cli(list(argv))
    except SystemExit as exc:
        return exc.code


def cli_error(capsys, path, *flags) -> str:
    """``hexcot terrain info PATH`` must exit 2 with one line naming the command."""
    status = run_cli("terrain", "info", str(path), *flags)
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert status == 2, captured.err
    assert len(lines) == 1 and lines[0].startswith("hexcot terrain info: error:"), captured.err
    assert "Traceback" not in captured.err and captured.out == ""
    return lines[0]


@contextmanager
def bounded_memory(limit: int = MEMORY_LIMIT):
    """Fail unless the block allocates less than ``limit`` bytes: Python and NumPy allocations (tracemalloc
    traces both) and the process's peak RSS (which also sees GDAL's and Pillow's own mallocs)."""
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux: KiB
    tracemalloc.start()
    try:
        yield
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    grown = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 - rss0
    assert peak < limit, f"traced peak {peak} bytes"
    assert grown < 4 * limit, f"RSS grew by {grown} bytes"


# --------------------------------------------------------------------------------------------------------------
# File builders


def npy(arr) -> bytes:
    buf = io.BytesIO()
    np.save(buf, arr, allow_pickle=True)  # object arrays must be built to be refused; nothing here loads them
    return buf.getvalue()


def npy_header(shape, descr="<f8") -> bytes:
    """A .npy header declaring ``shape`` followed by 64 bytes of data."""
    text = f"{{'descr': '{descr}', 'fortran_order': False, 'shape': {tuple(shape)!r}, }}".encode()
    text = text.ljust(117) + b"\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(text)) + text + b"\0" * 64


def npz_declaring(shape) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        z.writestr("heights.npy", npy_header(shape))
        z.writestr("cell_size.npy", npy(np.array(1.0)))
    return buf.getvalue()


def asc(rows, cols, cell="1", data=None, extra="") -> bytes:
    head = f"ncols {cols}\nnrows {rows}\nxllcorner 0\nyllcorner 0\ncellsize {cell}\n{extra}"
    if data is None:
        data = "\n".join(" ".join("0" for _ in range(min(cols, 50))) for _ in range(min(rows, 50)))
    return (head + data + "\n").encode()


def png_declaring(width, height, bits=16) -> bytes:
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, bits, 0, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 1024)) + chunk(b"IEND", b"")
    )


def png(arr, mode=None) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(arr, mode=mode).save(buf, format="PNG") if mode else Image.fromarray(arr).save(buf, "PNG")
    return buf.getvalue()


def tif_declaring(width, height) -> bytes:
    """A minimal little-endian TIFF: 64-bit float, one strip that is not there."""
    entries = [
        (256, 4, 1, width),
        (257, 4, 1, height),
        (258, 3, 1, 64),
        (259, 3, 1, 1),
        (262, 3, 1, 1),
        (273, 4, 1, 8),
        (277, 3, 1, 1),
        (278, 4, 1, height),
        (279, 4, 1, 2**31),
        (339, 3, 1, 3),
    ]
    ifd = struct.pack("<H", len(entries)) + b"".join(struct.pack("<HHII", *e) for e in entries) + b"\0" * 4
    return b"II*\x00" + struct.pack("<I", 8) + ifd


def tif(arr, *, transform=(1.0, 0.0, 0.0, 0.0, -1.0, 10.0), crs="EPSG:32616", nodata=None) -> bytes:
    from affine import Affine
    from rasterio.io import MemoryFile

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # NotGeoreferencedWarning for the identity transforms
        with MemoryFile() as mem:
            with mem.open(
                driver="GTiff",
                width=arr.shape[1],
                height=arr.shape[0],
                count=1,
                dtype=arr.dtype,
                transform=Affine(*transform),
                crs=crs,
                nodata=nodata,
            ) as ds:
                ds.write(arr, 1)
            return mem.read()


GOOD_TIF = tif(np.arange(64, dtype="float32").reshape(8, 8))


def corrupt(data: bytes) -> bytes:
    mid = len(data) // 3
    return data[:mid] + bytes(b ^ 0xFF for b in data[mid : mid + 64]) + data[mid + 64 :]


# --------------------------------------------------------------------------------------------------------------
# Malformed files: (name, file name, content, form fields, CLI flags, what the message must say)

ZEROS = np.zeros((4, 4))

BAD_FILES = [
    ("tif-truncated", "t.tif", GOOD_TIF[: len(GOOD_TIF) // 2], {}, [], "could not be read"),
    ("tif-corrupt", "t.tif", corrupt(GOOD_TIF), {}, [], "t.tif"),
    ("tif-not-a-tiff", "t.tif", b"II*\x00 this is not a tiff", {}, [], "could not be read"),
    ("tif-complex", "t.tif", tif(np.zeros((8, 8), "complex64")), {}, [], "real-valued"),
    ("tif-1x1", "t.tif", tif(np.zeros((1, 1), "float32")), {}, [], "at least 2 x 2"),
    ("tif-all-nodata", "t.tif", tif(np.full((4, 4), -1, "float32"), nodata=-1), {}, [], "no passable cell"),
    (
        "tif-cell-1e300",
        "t.tif",
        tif(np.zeros((4, 4), "float32"), transform=(1e300, 0, 0, 0, -1e300, 1)),
        {},
        [],
        "cell_size",
    ),
    (
        "tif-cell-nan",
        "t.tif",
        tif(np.zeros((4, 4), "float32"), transform=(float("nan"), 0, 0, 0, -1, 1)),
        {},
        [],
        "cell_size",
    ),
    ("npy-complex", "a.npy", npy(np.zeros((4, 4), complex)), {"cell_size": "1"}, ["--cell-size", "1"], "real-valued"),
    ("npy-bool", "a.npy", npy(np.zeros((4, 4), bool)), {"cell_size": "1"}, ["--cell-size", "1"], "real-valued"),
    (
        "npy-object",
        "a.npy",
        npy(np.array([[1, None], [2, 3]], dtype=object)),
        {"cell_size": "1"},
        ["--cell-size", "1"],
        "pickle",
    ),
    (
        "npy-strings",
        "a.npy",
        npy(np.array([["a", "b"], ["c", "d"]])),
        {"cell_size": "1"},
        ["--cell-size", "1"],
        "real-valued",
    ),
    (
        "npy-structured",
        "a.npy",
        npy(np.zeros((4, 4), dtype=[("z", "f8")])),
        {"cell_size": "1"},
        ["--cell-size", "1"],
        "real-valued",
    ),
    ("npy-1xN", "a.npy", npy(np.zeros((1, 10))), {"cell_size": "1"}, ["--cell-size", "1"], "at least 2 x 2"),
    ("npy-1d", "a.npy", npy(np.zeros(10)), {"cell_size": "1"}, ["--cell-size", "1"], "2-D"),
    (
        "npy-all-nan",
        "a.npy",
        npy(np.full((4, 4), np.nan)),
        {"cell_size": "1"},
        ["--cell-size", "1"],
        "no passable cell",
    ),
    (
        "npy-all-nodata",
        "a.npy",
        npy(np.full((4, 4), -9999.0)),
        {"cell_size": "1", "nodata": "-9999"},
        None,
        "no passable cell",
    ),
    (
        "npy-inf",
        "a.npy",
        npy(np.array([[0.0, np.inf], [0.0, 0.0]])),
        {"cell_size": "1"},
        ["--cell-size", "1"],
        "finite",
    ),
    (
        "npy-1e308",
        "a.npy",
        npy(np.array([[0.0, 1e308], [-1e308, 0.0]])),
        {"cell_size": "1"},
        ["--cell-size", "1"],
        "100000 m",
    ),
    (
        "npy-truncated",
        "a.npy",
        npy(np.zeros((40, 40)))[:500],
        {"cell_size": "1"},
        ["--cell-size", "1"],
        "could not be read",
    ),
    ("npy-no-magic", "a.npy", b"\x00" * 200, {"cell_size": "1"}, ["--cell-size", "1"], "magic"),
    ("npz-not-zip", "a.npz", b"PK\x03\x04 broken", {}, [], "npz"),
    ("npz-object", "a.npz", None, {}, [], "pickle"),
    ("asc-cell-0", "g.asc", asc(2, 2, "0"), {}, [], "cellsize"),
    ("asc-cell-negative", "g.asc", asc(2, 2, "-1"), {}, [], "cellsize"),
    ("asc-cell-nan", "g.asc", asc(2, 2, "nan"), {}, [], "cellsize"),
    ("asc-cell-1e300", "g.asc", asc(2, 2, "1e300"), {}, [], "cell_size"),
    ("asc-1xN", "g.asc", asc(1, 5), {}, [], "at least 2 x 2"),
    ("asc-inf-data", "g.asc", asc(2, 2, data="nan inf\n0 0"), {}, [], "finite"),
    ("asc-too-many-values", "g.asc", asc(2, 2, data="0 " * 100_000), {}, [], "more than"),
    ("asc-too-few-values", "g.asc", asc(3, 3, data="0 0"), {}, [], "values"),
    ("asc-words", "g.asc", asc(2, 2, data="0 0\n0 zero"), {}, [], "numbers"),
    ("asc-binary", "g.asc", b"\x00\xff" * 100, {}, [], "could not be read"),
    ("asc-negative-rows", "g.asc", asc(-2, 2), {}, [], "rows and columns"),
    (
        "png-rgb",
        "h.png",
        png(np.zeros((4, 4, 3), np.uint8)),
        {"cell_size": "1", "z_scale": "1"},
        ["--cell-size", "1", "--z-scale", "1"],
        "greyscale",
    ),
    (
        "png-not-png",
        "h.png",
        b"\x89PNG\r\n\x1a\n garbage",
        {"cell_size": "1", "z_scale": "1"},
        ["--cell-size", "1", "--z-scale", "1"],
        "h.png",
    ),
    (
        "png-1xN",
        "h.png",
        png(np.zeros((1, 9), np.uint8)),
        {"cell_size": "1", "z_scale": "1"},
        ["--cell-size", "1", "--z-scale", "1"],
        "at least 2 x 2",
    ),
    ("empty", "e.asc", b"", {}, None, "empty"),
    ("unknown-suffix", "e.exe", b"MZ\x90\x00", {}, None, "unsupported"),
]


def _npz_with_object() -> bytes:
    buf = io.BytesIO()
    np.savez(buf, heights=np.array([[1, None], [2, 3]], dtype=object), cell_size=np.array(1.0))
    return buf.getvalue()


BAD_FILES = [(*case[:2], _npz_with_object() if case[0] == "npz-object" else case[2], *case[3:]) for case in BAD_FILES]


@pytest.mark.parametrize("name, filename, content, form, flags, needle", BAD_FILES, ids=[c[0] for c in BAD_FILES])
def test_a_bad_file_is_a_clear_422_and_leaves_nothing(
    client, data_dir, tmp_path, capsys, name, filename, content, form, flags, needle
):
    before = stored(data_dir)
    r = client.post("/terrains", files={"file": (filename, content)}, data=form)
    err = assert_clean_error(r, 422, "bad_terrain", "file")
    assert needle in err["message"], err
    assert filename in err["message"]  # the client's own file name, not the server's temporary one
    assert stored(data_dir) == before
    if flags is not None:
        path = tmp_path / filename
        path.write_bytes(content)
        line = cli_error(capsys, path, *flags)
        assert needle in line


@pytest.mark.parametrize(
    "field, value",
    [
        ("cell_size", "0"),
        ("cell_size", "-1"),
        ("cell_size", "nan"),
        ("cell_size", "inf"),
        ("cell_size", "1e300"),
        ("cell_size", "5e-324"),
        ("cell_size", "true"),
        ("z_scale", "0"),
        ("z_scale", "-inf"),
    ],
)
def test_absurd_form_numbers_are_invalid_input(client, data_dir, field, value):
    before = stored(data_dir)
    form = {"cell_size": "1", "z_scale": "1", field: value}
    r = client.post("/terrains", files={"file": ("h.png", png(np.zeros((4, 4), np.uint8)))}, data=form)
    err = assert_clean_error(r, 422, "invalid_input", field)
    assert field in err["message"]
    assert stored(data_dir) == before


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "1e300", "5e-324"])
def test_the_cli_refuses_absurd_cell_sizes_in_one_line(capsys, tmp_path, value):
    path = tmp_path / "flat.npy"
    np.save(path, ZEROS)
    line = cli_error(capsys, path, "--cell-size", value)
    assert "cell-size" in line or "cell_size" in line, line


# --------------------------------------------------------------------------------------------------------------
# Huge declared dimensions: refused from the header, before any large allocation

HUGE_FILES = [
    ("asc", "big.asc", asc(HUGE, HUGE), {}, []),
    ("npy", "big.npy", npy_header((HUGE, HUGE)), {"cell_size": "1"}, ["--cell-size", "1"]),
    ("npz", "big.npz", npz_declaring((HUGE, HUGE)), {}, []),
    (
        "png",
        "big.png",
        png_declaring(HUGE, HUGE),
        {"cell_size": "1", "z_scale": "1"},
        ["--cell-size", "1", "--z-scale", "1"],
    ),
    (
        "png-just-over",
        "big.png",
        png_declaring(4097, 4096),
        {"cell_size": "1", "z_scale": "1"},
        ["--cell-size", "1", "--z-scale", "1"],
    ),
    ("tif", "big.tif", tif_declaring(HUGE, HUGE), {}, []),
]


@pytest.mark.parametrize("kind, filename, content, form, flags", HUGE_FILES, ids=[c[0] for c in HUGE_FILES])
def test_a_huge_declared_grid_is_refused_before_allocating(
    client, data_dir, tmp_path, capsys, kind, filename, content, form, flags
):
    assert len(content) < 64 * 1024  # a small file ...
    before = stored(data_dir)
    with bounded_memory():
        r = client.post("/terrains", files={"file": (filename, content)}, data=form)
    err = assert_clean_error(r, 422, "bad_terrain", "file")
    assert "max_cells" in err["message"], err  # ... refused for what it declares
    assert stored(data_dir) == before
    path = tmp_path / filename
    path.write_bytes(content)
    with bounded_memory():
        line = cli_error(capsys, path, *flags)
    assert "max_cells" in line


# --------------------------------------------------------------------------------------------------------------
# NaN and infinity where numbers are expected (Python's JSON parser would accept them)


@pytest.mark.parametrize(
    "text",
    [
        '{"terrain": "switchback_hill", "start": {"x": NaN, "y": 3}, "goal": {"x": 1, "y": 1}}',
        '{"terrain": "switchback_hill", "start": {"x": 0.25, "y": Infinity}, "goal": {"x": 1, "y": 1}}',
        '{"terrain": "switchback_hill", "start": {"row": 1, "col": 1}, "goal": {"row": 2, "col": 2}, '
        '"battery": {"capacity_wh": -Infinity}}',
        '{"terrain": "switchback_hill", "start": {"row": 1, "col": 1}, "goal": {"row": 2, "col": 2}, '
        '"surface": {"mu": NaN, "k_s": 100}}',
        '{"terrain": "switchback_hill", "start": {"row": 1e400, "col": 1}, "goal": {"row": 2, "col": 2}}',
    ],
)
def test_non_finite_json_numbers_are_invalid_input(client, text):
    r = client.post("/route", content=text, headers={"content-type": "application/json"})
    assert_clean_error(r, 422, "invalid_input")


# --------------------------------------------------------------------------------------------------------------
# Path-like and unicode ids, names and file names

HOSTILE_IDS = [
    "../../etc/passwd",
    "..",
    ".",
    "%2e%2e",
    "..%2f..%2fetc%2fpasswd",
    "a\x00b",
    "x" * 5000,
    "\u202etxt.exe",
    "switchback_hill/../rubble",
    "CONE_HILL",
    "switchback_hill.npz",
    "/etc/passwd",
    "~root",
    "terrains",
    " switchback_hill",
    "c:\\windows",
]


@pytest.mark.parametrize("tid", HOSTILE_IDS, ids=range(len(HOSTILE_IDS)))
def test_hostile_ids_are_not_found_and_touch_no_file(client, data_dir, tid):
    before = stored(data_dir)
    r = client.post("/route", json={"terrain": tid, "start": {"row": 0, "col": 0}, "goal": {"row": 1, "col": 1}})
    assert_clean_error(r, 404, "not_found", "terrain")
    r = client.get("/terrains/" + quote(tid, safe="").replace(".", "%2E"))  # no client-side '..' folding
    assert r.status_code == 404 and r.json()["error"]["code"] == "not_found", r.text
    assert stored(data_dir) == before


@pytest.mark.parametrize("name", ["a\x00b", "tab\there", "\u202eevil", "ltr\u200emark", "x" * 101, "", "   "])
def test_hostile_names_are_invalid_input(client, data_dir, name):
    before = stored(data_dir)
    r = client.post("/terrains", files={"file": ("f.npy", npy(ZEROS))}, data={"cell_size": "1", "name": name})
    assert_clean_error(r, 422, "invalid_input", "name")
    assert stored(data_dir) == before


@pytest.mark.parametrize(
    "name, filename",
    [
        ("../../etc/passwd", "f.npy"),
        ("שלום עולם", "f.npy"),
        ("🏔️ hill", "f.npy"),
        (None, "../../../etc/x.npy"),
        (None, "..\\..\\boot.npy"),
        (None, "\u202eyp.npy"),
        (None, "x" * 300 + ".npy"),
        (None, "%2e%2e%2fa.npy"),
    ],
)
def test_path_like_names_stay_labels_and_files_stay_in_the_store(client, data_dir, tmp_path, name, filename):
    before = stored(data_dir)
    form = {"cell_size": "1"} | ({"name": name} if name is not None else {})
    r = client.post("/terrains", files={"file": (filename, npy(ZEROS))}, data=form)
    assert r.status_code == 201, r.text
    out = r.json()
    assert ID_PATTERN.fullmatch(out["id"]), out["id"]
    assert stored(data_dir) - before == {f"{out['id']}.npz", f"{out['id']}.json"}
    assert "/" not in out["source_filename"] and "\\" not in out["source_filename"]
    assert out["source_filename"].isprintable() and len(out["source_filename"]) <= 255
    if name is not None:
        assert out["name"] == name  # a label, shown as given
    # nothing was written anywhere else: the only new files are the two in the store
    assert not any((tmp_path / p).exists() for p in ("etc", "boot.npy"))


# --------------------------------------------------------------------------------------------------------------
# Multipart edge cases


def _part(name: str, data: bytes, filename: str | None = None) -> bytes:
    disposition = f'form-data; name="{name}"' + (f'; filename="{filename}"' if filename else "")
    return f"--B\r\nContent-Disposition: {disposition}\r\n\r\n".encode() + data + b"\r\n"


_NPY = npy(ZEROS)
MULTIPART = [
    ("no-boundary", _part("file", _NPY, "a.npy") + b"--B--\r\n", "multipart/form-data", None),
    ("wrong-boundary", _part("file", _NPY, "a.npy") + b"--B--\r\n", "multipart/form-data; boundary=C", None),
    (
        "two-files",
        _part("file", _NPY, "a.npy") + _part("file", _NPY, "b.npy") + _part("cell_size", b"1") + b"--B--\r\n",
        "multipart/form-data; boundary=B",
        "file",
    ),
    (
        "two-cell-sizes",
        _part("file", _NPY, "a.npy") + _part("cell_size", b"1") + _part("cell_size", b"2") + b"--B--\r\n",
        "multipart/form-data; boundary=B",
        "cell_size",
    ),
    (
        "misspelt-field",
        _part("file", _NPY, "a.npy") + _part("cellsize", b"1") + b"--B--\r\n",
        "multipart/form-data; boundary=B",
        "cellsize",
    ),
    (
        "file-without-filename",
        _part("file", _NPY) + _part("cell_size", b"1") + b"--B--\r\n",
        "multipart/form-data; boundary=B",
        "file",
    ),
    (
        "2000-fields",
        b"".join(_part(f"f{i}", b"x") for i in range(2000)) + b"--B--\r\n",
        "multipart/form-data; boundary=B",
        None,
    ),
    (
        "1200-files",
        b"".join(_part(f"f{i}", b"x", "x.npy") for i in range(1200)) + b"--B--\r\n",
        "multipart/form-data; boundary=B",
        None,
    ),
    ("no-closing-boundary", _part("file", _NPY, "a.npy")[:-30], "multipart/form-data; boundary=B", "file"),
    (
        "not-utf8-number",
        _part("file", _NPY, "a.npy") + _part("cell_size", b"\xff\xfe") + b"--B--\r\n",
        "multipart/form-data; boundary=B",
        "cell_size",
    ),
    ("urlencoded", b"file=abc&cell_size=1", "application/x-www-form-urlencoded", None),  # 415 (not multipart)
    ("json", b'{"file": "abc", "cell_size": 1}', "application/json", None),
]


@pytest.mark.parametrize("name, body, ctype, field", MULTIPART, ids=[c[0] for c in MULTIPART])
def test_multipart_edge_cases_are_invalid_input(client, data_dir, name, body, ctype, field):
    before = stored(data_dir)
    r = client.post("/terrains", content=body, headers={"content-type": ctype})
    if ctype.startswith("multipart/form-data"):
        assert_clean_error(r, 422, "invalid_input", field)
    else:  # an upload is a multipart form: anything else is 415 (api/protocol.py)
        assert_clean_error(r, 415, "unsupported_media_type", None)
    assert stored(data_dir) == before
