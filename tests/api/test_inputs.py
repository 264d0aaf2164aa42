"""The GIS inputs through the service and the CLI: lon/lat points, uploads of a degree .asc with its .prj, of
multi-band GeoTIFFs with a band, with a resampling, and with a class raster and its legend; the same flags in
``hexcot plan / range / terrain info``."""

import json
import warnings

import numpy as np
import pytest
import rasterio
from affine import Affine
from rasterio.warp import transform as warp_points

with warnings.catch_warnings():  # starlette's TestClient warns about its httpx dependency, not about our code
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

from hexcot.api.app import create_app
from hexcot.api.cli import main
from hexcot.api.settings import Settings
from hexcot.planner import Cell, LonLat, load_terrain, plan_route, sample_path

WGS84_PRJ = (
    'GEOGCS["GCS_WGS_1984",DATUM["D_WGS_1984",SPHEROID["WGS_1984",6378137.0,298.257223563]],'
    'PRIMEM["Greenwich",0.0],UNIT["Degree",0.0174532925199433]]'
)
LEGEND = {"1": {"mu": 0.6, "k_s": 1e4, "name": "asphalt"}, "2": {"mu": 0.4, "k_s": 300.0, "name": "grass"}}
START_LL, GOAL_LL = (-84.30, 36.55), (-84.20, 36.62)  # on jacksboro


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("hexcot-inputs")


@pytest.fixture(scope="module")
def client(data_dir):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return TestClient(create_app(Settings(data_dir=data_dir)))


def error_of(r, status, code, field):
    assert r.status_code == status, r.text
    err = r.json()["error"]
    assert err["code"] == code and err.get("field") == field, err
    assert "Traceback" not in r.text and "/tmp" not in r.text and ".upload-" not in r.text
    return err["message"]


def files_in(d):
    return {p.name for p in (d / "terrains").iterdir()} if (d / "terrains").is_dir() else set()


def tif_bytes(bands, *, transform, crs, dtype="float64", nodata=None) -> bytes:
    bands = bands[None] if bands.ndim == 2 else bands
    with rasterio.MemoryFile() as mem:
        with mem.open(
            driver="GTiff",
            width=bands.shape[2],
            height=bands.shape[1],
            count=bands.shape[0],
            dtype=dtype,
            transform=transform,
            crs=crs,
            nodata=nodata,
        ) as ds:
            ds.write(bands.astype(dtype))
        return mem.read()


def hills(nrows, ncols):
    r, c = np.mgrid[0:nrows, 0:ncols]
    return 500.0 + 300.0 * np.sin(r / 7.0) * np.cos(c / 9.0) + 0.5 * c


def asc_bytes(heights, *, west, south, cell) -> bytes:
    head = f"ncols {heights.shape[1]}\nnrows {heights.shape[0]}\nxllcorner {west!r}\nyllcorner {south!r}\n"
    head += f"cellsize {cell!r}\nNODATA_value -9999\n"
    return (head + "\n".join(" ".join(repr(float(v)) for v in row) for row in heights) + "\n").encode()


def upload(client, files: dict, **form):
    return client.post("/terrains", files=files, data={k: str(v) for k, v in form.items()})


def route_body(terrain, start, goal):
    return {"terrain": terrain, "start": start, "goal": goal}


# ---- points ------------------------------------------------------------------------------------------------


def test_route_from_lonlat_equals_route_from_the_projected_point(client):
    t = load_terrain(sample_path("jacksboro"))
    (x0, x1), (y0, y1) = warp_points("EPSG:4326", t.crs, [START_LL[0], GOAL_LL[0]], [START_LL[1], GOAL_LL[1]])
    ll = client.post(
        "/route",
        json=route_body("jacksboro", {"lon": START_LL[0], "lat": START_LL[1]}, {"lon": GOAL_LL[0], "lat": GOAL_LL[1]}),
    )
    xy = client.post("/route", json=route_body("jacksboro", {"x": x0, "y": y0}, {"x": x1, "y": y1}))
    assert ll.status_code == 200 == xy.status_code, ll.text
    a, b = ll.json(), xy.json()
    assert a["energy_j"] == b["energy_j"] and a["profile"]["row"] == b["profile"]["row"]
    assert a["profile"]["col"] == b["profile"]["col"]
    ref = plan_route(t, LonLat(*START_LL), LonLat(*GOAL_LL))
    assert a["energy_j"] == pytest.approx(ref.totals()["energy_j"], rel=1e-12)
    rng = client.post(
        "/range",
        json={
            "terrain": "jacksboro",
            "start": {"lon": START_LL[0] + 360, "lat": START_LL[1]},
            "battery": {"capacity_wh": 1e-3},
        },
    )
    assert rng.status_code == 200 and (rng.json()["start"]["row"], rng.json()["start"]["col"]) == tuple(
        t.cell_of(x0, y0)
    )


@pytest.mark.parametrize(
    "start, field, words",
    [
        ({"lon": -84.3}, "start", "must give both 'lon' and 'lat'"),
        ({"lon": -84.3, "lat": 36.5, "x": 1.0}, "start", "exactly one of"),
        ({"lon": -84.3, "lat": 36.5, "row": 1, "col": 1}, "start", "exactly one of"),
        ({"lon": -84.3, "lat": 91.0}, "start.lat", "90"),
        ({"lon": 400.0, "lat": 36.5}, "start.lon", "360"),
        ({"lon": "-84.3", "lat": 36.5}, "start.lon", "number"),
    ],
)
def test_bad_lonlat_points_are_422(client, start, field, words):
    r = client.post("/route", json=route_body("jacksboro", start, {"row": 5, "col": 5}))
    assert words in error_of(r, 422, "invalid_input", field)


def test_lonlat_on_a_terrain_without_crs_names_the_field(client):
    r = client.post("/route", json=route_body("cone_hill", {"row": 60, "col": 5}, {"lon": 0.0, "lat": 0.0}))
    assert "has no CRS" in error_of(r, 422, "invalid_input", "goal.lon")
    r = client.post("/route", json=route_body("jacksboro", {"lon": -80.0, "lat": 36.5}, {"row": 5, "col": 5}))
    assert "(lon, lat) = (-80.0, 36.5) deg" in error_of(r, 422, "out_of_terrain", "start")


def test_point_schema_has_the_three_forms(client):
    point = client.get("/openapi.json").json()["components"]["schemas"]["Point"]
    assert len(point["oneOf"]) == 3 and point["oneOf"][2]["required"] == ["lon", "lat"]


# ---- uploads -----------------------------------------------------------------------------------------------


def test_degree_asc_upload_needs_its_crs_and_equals_the_geotiff(client, data_dir):
    h = hills(40, 50)
    asc = asc_bytes(h, west=-84.5, south=36.6 - 0.4, cell=0.01)
    before = files_in(data_dir)
    r = upload(client, {"file": ("dem.asc", asc)})
    message = error_of(r, 422, "bad_terrain", "crs")
    assert "dem.asc: the grid has no CRS" in message and "look like degrees" in message and "'prj'" in message
    assert files_in(data_dir) == before  # nothing left behind
    with_prj = upload(client, {"file": ("dem.asc", asc), "prj": ("dem.prj", WGS84_PRJ.encode())})
    assert with_prj.status_code == 201, with_prj.text
    rec = with_prj.json()
    assert rec["crs"] == "EPSG:32616" and rec["reprojection"] == {
        "from_crs": "EPSG:4326",
        "to_crs": "EPSG:32616",
        "utm_zone": "16N",
        "zones_spanned": [16],
        "resampling": "bilinear",
    }
    tif = tif_bytes(h, transform=Affine(0.01, 0, -84.5, 0, -0.01, 36.6), crs="EPSG:4326")
    as_tif = upload(client, {"file": ("dem.tif", tif)}).json()
    for key in ("shape", "cell_size_m", "bounds_m", "height_range_m", "passable_fraction", "reprojection"):
        assert rec[key] == pytest.approx(as_tif[key]) if key != "reprojection" else rec[key] == as_tif[key], key
    by_crs = upload(client, {"file": ("dem.asc", asc)}, crs="EPSG:4326", resampling="nearest").json()
    assert by_crs["reprojection"]["resampling"] == "nearest" and by_crs["height_range_m"][1] in set(h.ravel())
    assert client.get(f"/terrains/{by_crs['id']}").json()["reprojection"]["resampling"] == "nearest"

    r = upload(client, {"file": ("dem.asc", asc), "prj": ("dem.prj", WGS84_PRJ.encode())}, crs="EPSG:4326")
    assert "not both" in error_of(r, 422, "invalid_input", "prj")
    r = upload(client, {"file": ("dem.asc", asc), "prj": ("dem.prj", b"GEOGCS[nonsense")})
    assert "'prj' is not a CRS" in error_of(r, 422, "invalid_input", "prj")
    r = upload(client, {"file": ("dem.tif", tif), "prj": ("dem.prj", WGS84_PRJ.encode())})
    assert "only .asc" in error_of(r, 422, "invalid_input", "prj")
    r = upload(client, {"file": ("dem.asc", asc)}, crs="EPSG:4326", resampling="lanczos")
    error_of(r, 422, "invalid_input", "resampling")


def test_multi_band_upload_needs_band(client, data_dir):
    rgb = np.stack([np.full((6, 7), 10.0 * (i + 1)) + np.arange(7) for i in range(3)])
    tif = tif_bytes(rgb, transform=Affine(1, 0, 600000, 0, -1, 4100000), crs="EPSG:32614", dtype="uint8")
    before = files_in(data_dir)
    message = error_of(upload(client, {"file": ("rgb.tif", tif)}), 422, "bad_terrain", "band")
    assert "rgb.tif: the file has 3 bands (red, green, blue)" in message and "upload field 'band'" in message
    assert files_in(data_dir) == before
    r = upload(client, {"file": ("rgb.tif", tif)}, band=2)
    assert r.status_code == 201 and r.json()["height_range_m"] == [20.0, 26.0]
    assert "1..3" in error_of(upload(client, {"file": ("rgb.tif", tif)}, band=4), 422, "bad_terrain", "band")
    r = upload(client, {"file": ("x.npz", b"PK")}, band=1)
    assert "does not apply to .npz" in error_of(r, 422, "invalid_input", "band")


def _class_upload_files(nrows=12, ncols=16, shift=0.0):
    transform = Affine(0.5, 0, 600000.0, 0, -0.5, 4100000.0)
    h = hills(nrows, ncols) * 0.001
    classes = np.where(np.add.outer(np.arange(nrows), np.arange(ncols)) % 5 < 2, 1, 2).astype(np.uint8)
    dem = tif_bytes(h, transform=transform, crs="EPSG:32614")
    cls = tif_bytes(
        classes, transform=Affine(0.5, 0, 600000.0 + shift, 0, -0.5, 4100000.0), crs="EPSG:32614", dtype="uint8"
    )
    return h, classes, dem, cls, transform


def test_class_raster_upload_routes_as_the_planner(client, data_dir, tmp_path):
    h, classes, dem, cls, transform = _class_upload_files()
    legend = json.dumps(LEGEND).encode()
    r = upload(client, {"file": ("dem.tif", dem), "classes": ("landcover.tif", cls), "legend": ("legend.json", legend)})
    assert r.status_code == 201, r.text
    rec = r.json()
    assert rec["has_surface_layers"] and [c["name"] for c in rec["surface_classes"]] == ["asphalt", "grass"]
    assert rec["size_bytes"] == len(dem)  # the terrain file's size; the class raster counts for the cap only
    (tmp_path / "dem.tif").write_bytes(dem)
    (tmp_path / "cls.tif").write_bytes(cls)
    (tmp_path / "legend.json").write_bytes(legend)
    local = load_terrain(tmp_path / "dem.tif", classes=tmp_path / "cls.tif", legend=tmp_path / "legend.json")
    out = client.post("/route", json=route_body(rec["id"], {"row": 0, "col": 0}, {"row": 11, "col": 15})).json()
    ref = plan_route(local, Cell(0, 0), Cell(11, 15))
    assert out["energy_j"] == pytest.approx(ref.totals()["energy_j"], rel=1e-12)
    assert not any(p.startswith(".upload-") for p in files_in(data_dir))


def test_bad_class_uploads_name_their_field(client, data_dir):
    _, _, dem, cls, _ = _class_upload_files()
    _, _, _, shifted, _ = _class_upload_files(shift=0.25)
    legend = ("legend.json", json.dumps(LEGEND).encode())
    before = files_in(data_dir)
    r = upload(client, {"file": ("dem.tif", dem), "classes": ("landcover.tif", shifted), "legend": legend})
    message = error_of(r, 422, "bad_terrain", "classes")
    assert message.startswith("dem.tif: 'classes' landcover.tif: must be aligned with the DEM")
    r = upload(client, {"file": ("dem.tif", dem), "classes": ("landcover.tif", cls)})
    assert "'legend' is missing" in error_of(r, 422, "invalid_input", "legend")
    r = upload(client, {"file": ("dem.tif", dem), "classes": ("c.tif", cls), "legend": ("l.json", b"{oops")})
    assert "must be a JSON object" in error_of(r, 422, "invalid_input", "legend")
    one = ("l.json", json.dumps({"1": LEGEND["1"]}).encode())
    r = upload(client, {"file": ("dem.tif", dem), "classes": ("c.tif", cls), "legend": one})
    assert "missing [2]" in error_of(r, 422, "bad_terrain", "legend")
    r = upload(client, {"file": ("dem.npz", b"PK"), "classes": ("c.tif", cls), "legend": legend})
    error_of(r, 422, "invalid_input", "classes")
    assert files_in(data_dir) == before


# ---- the CLI -----------------------------------------------------------------------------------------------


def run_json(capsys, argv):
    assert main([*argv, "--json"]) == 0, capsys.readouterr().err
    return json.loads(capsys.readouterr().out)


def test_cli_lonlat_points(capsys):
    t = load_terrain(sample_path("jacksboro"))
    (x0, x1), (y0, y1) = warp_points("EPSG:4326", t.crs, [START_LL[0], GOAL_LL[0]], [START_LL[1], GOAL_LL[1]])
    ll = run_json(capsys, ["plan", "jacksboro", "--start-lonlat=-84.30,36.55", "--goal-lonlat=-84.20,36.62"])
    xy = run_json(capsys, ["plan", "jacksboro", "--start", f"{x0!r},{y0!r}", "--goal", f"{x1!r},{y1!r}"])
    assert ll["energy_j"] == xy["energy_j"] and ll["profile"] == xy["profile"]
    mixed = run_json(capsys, ["plan", "jacksboro", "--start-lonlat=275.70,36.55", "--goal", f"{x1!r},{y1!r}"])
    assert mixed["energy_j"] == xy["energy_j"]  # 275.70 E is 84.30 W
    rng = run_json(capsys, ["range", "jacksboro", "--start-lonlat=-84.30,36.55", "--battery-wh", "1e-3"])
    assert (rng["start"]["row"], rng["start"]["col"]) == tuple(t.cell_of(x0, y0))

    assert main(["plan", "cone_hill", "--start-lonlat=0,0", "--goal", "3,3"]) == 2
    err = capsys.readouterr().err
    assert "--start-lonlat 0,0: the terrain cone_hill has no CRS" in err and "give --start X,Y" in err
    for argv, words in (
        (["--start-lonlat=-84.3,99", "--goal", "3,3"], "--start-lonlat must be a longitude"),
        (["--start-lonlat=-84.3,36.5", "--start", "1,1", "--goal", "3,3"], "not allowed with argument"),
        (["--goal", "3,3"], "one of the arguments --start --start-lonlat is required"),
    ):
        with pytest.raises(SystemExit) as exit_:
            main(["plan", "jacksboro", *argv])
        assert exit_.value.code == 2 and words in capsys.readouterr().err
    assert main(["plan", "jacksboro", "--start-lonlat=-84.3,36.5", "--goal-lonlat=-84.2,36.6", "--px"]) == 2
    assert "--px" in capsys.readouterr().err


def test_cli_terrain_flags(capsys, tmp_path):
    h = hills(40, 50)
    asc = tmp_path / "dem.asc"
    asc.write_bytes(asc_bytes(h, west=-84.5, south=36.2, cell=0.01))
    assert main(["terrain", "info", str(asc)]) == 2
    assert "look like degrees" in capsys.readouterr().err
    (tmp_path / "dem.prj").write_text(WGS84_PRJ)
    assert main(["terrain", "info", str(asc), "--resampling", "nearest"]) == 0
    text = capsys.readouterr().out
    assert "reprojected     from EPSG:4326 (degrees) to EPSG:32616, UTM zone 16N (its centre's), nearest" in text
    info = run_json(capsys, ["terrain", "info", str(asc)])
    assert info["reprojection"]["resampling"] == "bilinear" and info["crs"] == "EPSG:32616"
    assert "reprojected     none" in (main(["terrain", "info", "cone_hill"]), capsys.readouterr().out)[1]
    wide = tmp_path / "wide.tif"  # 123.0 .. 117.1 W: zones 10 and 11, centre in 10
    wide.write_bytes(tif_bytes(hills(30, 59), transform=Affine(0.1, 0, -123.0, 0, -0.1, 36.6), crs="EPSG:4326"))
    assert main(["terrain", "info", str(wide)]) == 0
    assert "to EPSG:32610, UTM zone 10N (its centre's; the file spans zones 10, 11)" in capsys.readouterr().out

    rgb = tmp_path / "rgb.tif"
    rgb.write_bytes(
        tif_bytes(np.stack([hills(6, 7) + i for i in range(3)]), transform=Affine(1, 0, 0, 0, -1, 6), crs="EPSG:32614")
    )
    assert main(["terrain", "info", str(rgb)]) == 2
    assert "(CLI --band N, upload field 'band') (flag --band)" in capsys.readouterr().err
    assert run_json(capsys, ["terrain", "info", str(rgb), "--band", "3"])["height_range_m"][0] == pytest.approx(
        h[:6, :7].min() + 2
    )

    _, _, dem, cls, _ = _class_upload_files()
    _, _, _, shifted, _ = _class_upload_files(shift=0.25)
    for name, data in (("dem.tif", dem), ("cls.tif", cls), ("shifted.tif", shifted)):
        (tmp_path / name).write_bytes(data)
    (tmp_path / "legend.json").write_text(json.dumps(LEGEND))
    flags = ["--classes", str(tmp_path / "cls.tif"), "--legend", str(tmp_path / "legend.json")]
    route = run_json(capsys, ["plan", str(tmp_path / "dem.tif"), "--start", "0,0", "--goal", "11,15", "--px", *flags])
    local = load_terrain(tmp_path / "dem.tif", classes=tmp_path / "cls.tif", legend=tmp_path / "legend.json")
    assert route["energy_j"] == plan_route(local, Cell(0, 0), Cell(11, 15)).totals()["energy_j"]
    assert route["surface"] == "the terrain's surface layers"
    info = run_json(capsys, ["terrain", "info", str(tmp_path / "dem.tif"), *flags])
    assert [c["class_id"] for c in info["surface_classes"]] == [1, 2]
    bad = ["--classes", str(tmp_path / "shifted.tif"), "--legend", str(tmp_path / "legend.json")]
    assert main(["terrain", "info", str(tmp_path / "dem.tif"), *bad]) == 2
    assert "must be aligned with the DEM dem.tif" in capsys.readouterr().err
    assert main(["terrain", "info", str(tmp_path / "dem.tif"), "--classes", str(tmp_path / "cls.tif")]) == 2
    assert "'legend' is missing" in capsys.readouterr().err
