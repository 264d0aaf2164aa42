"""``GET /terrains``, ``GET /terrains/{terrain_id}`` and ``POST /terrains`` (multipart upload)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

from fastapi import APIRouter, Depends, File, Form, Request, Response, UploadFile

from hexcot.planner import Terrain
from hexcot.planner.terrain import MAX_CELL_SIZE, MIN_CELL_SIZE

from ..access import Writer, rate_limit
from ..deps import GraphsDep, SettingsDep, StoreDep, TableDep
from ..errors import ApiError, from_store, responses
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


def _number(description: str, **rules):
    return Form(allow_inf_nan=False, description=description, **rules)


TEXT_PATTERN = r"^[^\x00-\x1f\x7f-\x9f\u061c\u200e\u200f\u202a-\u202e\u2066-\u2069]+$"
"""Form text (``name``, ``crs``): no control characters (C0, DEL, C1) and no bidirectional controls (which would
make a listed name display as something else)."""


UPLOAD_FIELDS = ("file", "name", "cell_size", "z_scale", "z_offset", "nodata", "crs")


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
            description=".npy, .asc: the grid's metric CRS, e.g. 'EPSG:32616'",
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
        )
        if v is not None
    }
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
