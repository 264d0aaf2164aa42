"""``GET /terrains``, ``GET /terrains/{terrain_id}``, ``GET /terrains/{terrain_id}/heights`` and ``POST /terrains``
(multipart upload)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Depends, File, Form, Request, Response, UploadFile
from pydantic import BaseModel, Field

from hexcot.planner import Terrain, TerrainError
from hexcot.planner.io import DEFAULT_RESAMPLING, load_legend
from hexcot.planner.io.asc import PRJ_MAX_BYTES, parse_crs
from hexcot.planner.terrain import MAX_CELL_SIZE, MIN_CELL_SIZE

from ..access import Writer, rate_limit
from ..deps import GraphsDep, SettingsDep, StoreDep, TableDep
from ..errors import ApiError, from_store, responses
from ..images import height_raster
from ..protocol import form_body
from ..schemas import TerrainOut, TerrainsOut
from ..store import (
    UPLOAD_OPTIONS,
    UPLOAD_REQUIRED,
    StoreError,
    UploadError,
    clean_filename,
    keys_of,
    surface_ranges_ok,
)

router = APIRouter(prefix="/terrains", tags=["terrains"])


@router.get("", response_model=TerrainsOut, responses=responses(500))
def list_terrains(store: StoreDep) -> dict:
    """The bundled terrains, then the uploaded ones (oldest first), each with its summary."""
    data = [r.to_dict() for r in store.records()]
    return {"data": data, "count": len(data)}


@router.get("/{terrain_id}", response_model=TerrainOut, responses=responses(404, 422, 500))
def get_terrain(terrain_id: str, store: StoreDep) -> dict:
    """One terrain's summary: shape, cell size [m], bounds [m], CRS, height range [m], surface classes."""
    try:
        return store.record(terrain_id).to_dict()
    except StoreError as exc:
        raise from_store(exc) from None


class HeightsOut(BaseModel):
    """A terrain's heights as nested lists (``GET /terrains/{id}/heights``)."""

    terrain: str
    format: str = Field(description="'png'")
    shape: list[int] = Field(description="[rows, cols], row 0 at the north edge")
    png_base64: str = Field(
        description="16-bit greyscale PNG, base64: level 0 on impassable cells, else "
        "height_m = offset_m + (level - 1) * level_m"
    )
    offset_m: float = Field(description="the lowest passable height [m] (level 1)")
    level_m: float = Field(description="one level [m]: (max - min) / 65534 of the passable heights")


@router.get("/{terrain_id}/heights", response_model=HeightsOut, responses=responses(404, 410, 422, 500))
def get_heights(terrain_id: str, store: StoreDep) -> dict:
    """The terrain's heights [m] at every cell, as a 16-bit PNG raster in the format of a range's ``raster``
    (what the web page reads the height under the pointer from)."""
    try:
        terrain, record = store.terrain(terrain_id)
    except StoreError as exc:
        raise from_store(exc) from None
    return {"terrain": record.id, **height_raster(terrain)}


def _number(description: str, **rules):
    return Form(allow_inf_nan=False, description=description, **rules)


TEXT_PATTERN = r"^[^\x00-\x1f\x7f-\x9f\u061c\u200e\u200f\u202a-\u202e\u2066-\u2069]+$"
"""Form text (``name``, ``crs``): no control characters (C0, DEL, C1) and no bidirectional controls (which would
make a listed name display as something else)."""


UPLOAD_FIELDS = (
    "file",
    "name",
    "cell_size",
    "z_scale",
    "z_offset",
    "nodata",
    "crs",
    "prj",
    "band",
    "resampling",
    "classes",
    "legend",
)
LEGEND_MAX_BYTES = 1 << 20
"""The largest ``legend`` part read [bytes]."""


def _small_text(part: UploadFile, field: str, limit: int) -> str:
    """A small text part (``prj``, ``legend``) as text, refused past ``limit`` bytes or when not UTF-8."""
    data = part.file.read(limit + 1)
    if len(data) > limit:
        raise ApiError(422, "invalid_input", f"'{field}' must be at most {limit} bytes", field=field)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise ApiError(422, "invalid_input", f"'{field}' must be UTF-8 text", field=field) from None


def _legend(part: UploadFile) -> Any:
    """The ``legend`` part: a JSON object {class: {mu, k_s, name}}, validated."""
    text = _small_text(part, "legend", LEGEND_MAX_BYTES)
    try:
        data = json.loads(text)
        if not isinstance(data, dict):  # found by the fuzzer: "0" reached load_legend as a path
            raise json.JSONDecodeError(f"a JSON {type(data).__name__}, not an object", text, 0)
        return load_legend(data)
    except json.JSONDecodeError as exc:
        raise ApiError(
            422, "invalid_input", f"'legend' must be a JSON object {{class: {{mu, k_s, name}}}}: {exc}", field="legend"
        ) from None
    except TerrainError as exc:
        raise ApiError(422, "invalid_input", f"'legend': {exc}", field="legend") from None


def _prj(part: UploadFile) -> str:
    """The ``prj`` part (an .asc's sidecar, WKT), checked, as the loader's ``crs`` (read as a .prj beside the file
    would be)."""
    text = " ".join(_small_text(part, "prj", PRJ_MAX_BYTES).split())
    try:
        parse_crs(text, "'prj'")
    except TerrainError as exc:
        raise ApiError(422, "invalid_input", str(exc), field="prj") from None
    return text


async def each_field_once(request: Request) -> None:
    """422 for a form field given twice or one the upload does not know, as a JSON body's unknown field is:
    the form parser would silently keep the last of two ``file`` parts or ``cell_size`` values and drop a
    misspelt ``cellsize`` (found probing multipart edge cases, tests/api/test_bad_input.py). The form is
    parsed once; this reads FastAPI's parsed copy."""
    form = await request.form()
    seen: dict[str, int] = {}
    for key, _ in form.multi_items():
        seen[key] = seen.get(key, 0) + 1
    for key, count in seen.items():
        shown = key if len(key) <= 40 else key[:37] + "..."
        if key not in UPLOAD_FIELDS:
            raise ApiError(
                422,
                "invalid_input",
                f"{shown!r} is not a known field of an upload; the fields are {', '.join(UPLOAD_FIELDS)}",
                field=shown,
            )
        if count > 1:
            raise ApiError(422, "invalid_input", f"'{key}' is given {count} times; give it once", field=key)


BLANK_REFUSED = ("name", "crs")
"""Form text refused when empty or only whitespace (a form's empty field would otherwise count as left out)."""


async def no_blank_text(request: Request) -> None:
    """422 for a ``name`` or ``crs`` that is empty or only whitespace: leave the field out for the default."""
    form = await request.form()
    for key in BLANK_REFUSED:
        value = form.get(key)
        if isinstance(value, str) and not value.strip():
            raise ApiError(
                422,
                "invalid_input",
                f"'{key}' must not be blank (empty or only whitespace); leave it out for the default: {value!r:.40}",
                field=key,
            )


@router.post(
    "",
    status_code=201,
    response_model=TerrainOut,
    responses=responses(413, 415, 422, 429, 500, 507),
    dependencies=[
        Depends(form_body),
        Depends(each_field_once),
        Depends(no_blank_text),
        Depends(rate_limit("uploads")),
    ],
)
def upload_terrain(
    who: Writer,
    store: StoreDep,
    settings: SettingsDep,
    table: TableDep,
    file: Annotated[
        UploadFile,
        File(
            description="the terrain: GeoTIFF (.tif/.tiff), 8/16-bit greyscale PNG, "
            ".npy, .npz (planner.save_terrain's format) or ESRI ASCII grid (.asc); the "
            "format comes from the file name's suffix"
        ),
    ],
    cell_size: Annotated[
        float | None,
        _number(
            "cell size [m]: required for .png and .npy, and for a .tif without georeferencing",
            ge=MIN_CELL_SIZE,
            le=MAX_CELL_SIZE,
        ),
    ] = None,
    z_scale: Annotated[
        float | None,
        _number(
            "height per file unit [m]: required for .png (per grey level); optional for .tif (e.g. 0.3048 for feet)",
            gt=0,
        ),
    ] = None,
    z_offset: Annotated[float | None, _number(".png: height of grey level 0 [m]")] = None,
    nodata: Annotated[
        float | None, _number(".png: the grey level meaning 'no data'; .npy: the height value meaning 'no data'")
    ] = None,
    crs: Annotated[
        str | None,
        Form(
            min_length=1,
            max_length=4000,
            pattern=TEXT_PATTERN,
            description=".npy: the grid's metric CRS, e.g. 'EPSG:32616'; .asc: its CRS, metric or geographic "
            "(degrees: reprojected to UTM), e.g. 'EPSG:4326', or WKT (or send its .prj as 'prj')",
        ),
    ] = None,
    name: Annotated[
        str | None,
        Form(
            min_length=1,
            max_length=100,
            pattern=TEXT_PATTERN,
            description="a label, not blank; leading and trailing whitespace is stripped; default the file name's stem",
        ),
    ] = None,
    prj: Annotated[
        UploadFile | None,
        File(description=".asc: its .prj sidecar (WKT), instead of 'crs'; a geographic one is reprojected to UTM"),
    ] = None,
    band: Annotated[
        int | None,
        Form(ge=1, le=65535, description=".tif: the band of heights; required when the file has several bands"),
    ] = None,
    resampling: Annotated[
        Literal["nearest", "bilinear", "cubic"] | None,
        Form(
            description=".tif, .asc: how a geographic (degrees) grid is resampled onto its UTM grid (default "
            f"{DEFAULT_RESAMPLING}); nearest keeps every height a sample of the file"
        ),
    ] = None,
    classes: Annotated[
        UploadFile | None,
        File(
            description=".tif, .asc, with 'legend': a GeoTIFF of integer surface classes on the terrain's own grid "
            "(same shape, transform and CRS); cells where it has no data are impassable"
        ),
    ] = None,
    legend: Annotated[
        UploadFile | None,
        File(description='with \'classes\': JSON {"<class>": {"mu": .., "k_s": .. [N/m], "name": ..}}'),
    ] = None,
) -> dict:
    """Upload a terrain. It is parsed by ``planner.load_terrain``, stored as .npz with a JSON sidecar, and
    answered with its id (201). Files over ``max_upload_bytes`` get 413; unreadable ones 422 ``bad_terrain``;
    a refused upload leaves nothing on disk."""
    filename = clean_filename(file.filename)
    suffix = Path(filename).suffix.lower()
    given = {
        k: v
        for k, v in (
            ("cell_size", cell_size),
            ("z_scale", z_scale),
            ("z_offset", z_offset),
            ("nodata", nodata),
            ("crs", crs),
            ("band", band),
            ("resampling", resampling),
            ("classes", classes),
            ("legend", legend),
        )
        if v is not None
    }
    if prj is not None:
        if crs is not None:
            raise ApiError(422, "invalid_input", "give the grid's CRS as 'crs' or as 'prj', not both", field="prj")
        if suffix != ".asc":
            shown = suffix or "these"
            raise ApiError(422, "invalid_input", f"'prj' does not apply to {shown} files (only .asc)", field="prj")
        given["crs"] = _prj(prj)
    if not filename:
        raise ApiError(
            422,
            "invalid_input",
            "'file' must have a file name with a suffix (.tif, .png, .npy, .npz or .asc)",
            field="file",
        )
    if suffix in UPLOAD_OPTIONS:
        for key in given:
            if key not in UPLOAD_OPTIONS[suffix]:
                takes = sorted(s for s, opts in UPLOAD_OPTIONS.items() if key in opts)
                raise ApiError(
                    422,
                    "invalid_input",
                    f"'{key}' does not apply to {suffix} files (only to {', '.join(takes)})",
                    field=key,
                )
        for key in UPLOAD_REQUIRED.get(suffix, ()):
            if key not in given:
                raise ApiError(422, "invalid_input", f"'{key}' is required for {suffix} files", field=key)
    if (classes is None) != (legend is None):
        missing = "legend" if legend is None else "classes"
        rule = f"'classes' (a class raster) and 'legend' go together: '{missing}' is missing"
        raise ApiError(422, "invalid_input", rule, field=missing)
    attachments = {}
    if classes is not None and legend is not None:
        given["legend"] = _legend(legend)
        attachments["classes"] = (classes.file, classes.filename or "classes.tif")
        del given["classes"]

    def check(terrain: Terrain) -> None:
        problem = surface_ranges_ok(
            terrain, (float(table.mus[0]), float(table.mus[-1])), (float(table.kss[0]), float(table.kss[-1]))
        )
        if problem:
            raise UploadError("bad_terrain", f"{filename}: {problem}", "file")

    try:
        record = store.add(
            file.file,
            filename=filename,
            options=given,
            name=name.strip() if name is not None else None,
            max_bytes=settings.max_upload_bytes,
            check=check,
            owner=who.owner_id,
            attachments=attachments,
        )
    except StoreError as exc:
        raise from_store(exc) from None
    return record.to_dict()


@router.delete(
    "/{terrain_id}",
    status_code=204,
    responses=responses(404, 422, 429, 500),
    dependencies=[Depends(rate_limit("uploads"))],
)
def delete_terrain(terrain_id: str, who: Writer, store: StoreDep, graphs: GraphsDep, request: Request) -> Response:
    """Delete an uploaded terrain (the client that uploaded it, or an admin): its files and storage go at once,
    and so do this worker's cached graphs of it (another worker's can no longer be reached: every query looks
    the terrain up first). Bundled terrains cannot be deleted (403)."""
    try:
        record = store.record(terrain_id)
    except StoreError as exc:
        raise from_store(exc) from None
    if record.kind == "bundled":
        raise ApiError(403, "forbidden", f"{terrain_id!r} is a bundled terrain and cannot be deleted", field="terrain")
    if not who.may("admin") and record.owner != who.owner_id:
        raise ApiError(
            403, "forbidden", f"terrain {terrain_id!r} was uploaded by another client; an admin may delete it"
        )
    try:
        store.delete(terrain_id)
    except StoreError as exc:
        raise from_store(exc) from None
    graphs.evict(keys_of(terrain_id))  # this worker's graphs and hillshades of it
    hillshades = getattr(request.app.state, "hillshades", None)
    if hillshades is not None:
        hillshades.evict(keys_of(terrain_id))
    return Response(status_code=204)
