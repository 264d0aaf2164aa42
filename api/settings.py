"""Settings of the HTTP service: a frozen pydantic-settings model read from ``HEXCOT_*`` environment variables,
with defaults.

=========================  ===========================  =====================================================
field                      environment variable         default
=========================  ===========================  =====================================================
``data_dir``               ``HEXCOT_DATA_DIR``          ``$XDG_DATA_HOME/hexcot`` (``~/.local/share/hexcot``)
``max_upload_bytes``       ``HEXCOT_MAX_UPLOAD_BYTES``  33_554_432 (32 MiB)
``max_cells``              ``HEXCOT_MAX_CELLS``         :data:`planner.MAX_CELLS` (4096^2 = 16_777_216)
``graph_cache_size``       ``HEXCOT_GRAPH_CACHE_SIZE``  8
``max_settled``            ``HEXCOT_MAX_SETTLED``       20_000_000
``max_raster_cells``       ``HEXCOT_MAX_RASTER_CELLS``  1_048_576 (1024^2)
``max_concurrent_queries`` ``HEXCOT_MAX_QUERIES``       the number of CPUs
``max_storage_bytes``      ``HEXCOT_MAX_STORAGE_BYTES`` 1_073_741_824 (1 GiB)
``time_budget_s``          ``HEXCOT_TIME_BUDGET_S``     10.0
``settle_rate``            ``HEXCOT_SETTLE_RATE``       None: measured once per process
``cors_origins``           ``HEXCOT_CORS_ORIGINS``      none (no CORS headers)
``table_path``             ``HEXCOT_TABLE``             None: the shipped ``data/cot_table.npz``
``robot_grid``             ``HEXCOT_ROBOT_GRID``        None: the shipped table's grid (:class:`TableGrid`)
``max_build_queue``        ``HEXCOT_MAX_BUILD_QUEUE``   4
``table_cache_bytes``      ``HEXCOT_TABLE_CACHE_BYTES`` 268_435_456 (256 MiB)
``edge_table_bytes``       ``HEXCOT_EDGE_TABLE_BYTES``  16_777_216 (16 MiB)
``token_file``             ``HEXCOT_TOKEN_FILE``        None: no tokens (see ``anonymous_writes``)
``anonymous_writes``       ``HEXCOT_ANONYMOUS_WRITES``  true (``hexcot serve``: true on loopback only)
``rate_queries``           ``HEXCOT_RATE_QUERIES``      ``100/s burst 200`` per client: route, range
``rate_uploads``           ``HEXCOT_RATE_UPLOADS``      ``60/min burst 30`` per client: uploads
``rate_builds``            ``HEXCOT_RATE_BUILDS``       ``30/h burst 10`` per client: robot builds
=========================  ===========================  =====================================================

* ``token_file``: bearer tokens and their roles (:mod:`hexcot.api.auth`, docs/security.md): one ``ROLE sha256:HEX``
  line per token. With it every request but ``/health``, the page and the docs needs a token with the ``read``
  role, and writes ``write`` (``admin`` may delete anyone's uploads).
* ``anonymous_writes``: without a token file, whether anonymous clients may upload, add robots and delete;
  ``hexcot serve`` sets it from the bind address (loopback: yes) unless ``--allow-anonymous-writes``.
* ``rate_queries``, ``rate_uploads``, ``rate_builds``: per-client token buckets (the client is its token, else
  its address), per worker process; over them a request is refused with 429 ``rate_limited`` and ``Retry-After``.
* ``data_dir``: uploaded terrains live in ``data_dir/terrains/<id>.npz`` with a ``<id>.json`` sidecar.
* ``max_upload_bytes``: the largest terrain file ``POST /terrains`` accepts [bytes]; the whole request body may
  exceed it by :data:`FORM_OVERHEAD_BYTES` (form fields, multipart framing).
* ``max_cells``: the largest grid (rows x cols) an upload may declare, checked before its data are read.
* ``graph_cache_size``: how many prepared search graphs (``planner.prepare``) are kept, least recently used out.
* ``edge_table_bytes``: a cached graph whose every move's weight fits in this, per direction (8 bytes a move: 16
  MiB holds 362^2 cells at 16-connectivity), keeps them (``GridGraph.tabulate``): its searches run ~1.6x faster
  for the same result, at up to twice this in memory per cached graph; 0 turns it off.
* ``max_settled``: cells one search may settle before the query is refused (``over_limit``).
* ``max_raster_cells``: the largest terrain ``POST /range`` returns as a nested-list raster (``"raster": "array"``).
* ``max_concurrent_queries``: route and range searches running at once per worker; more wait their turn (a search
  is CPU-bound and needs ~40 bytes per cell of the terrain, so more at once would only cost memory). ``hexcot
  serve`` sets it, unless given, to the CPUs divided among its workers (at least 1).
* ``max_storage_bytes``: the most the stored terrains (``data_dir/terrains``) may take on disk [bytes]; an upload
  that would pass it is refused with 507 ``storage_full``.
* ``time_budget_s``: the search time one route or range request may take [s]. It is enforced as a cell budget,
  ``time_budget_s * settle_rate`` cells shared by the request's searches (two for a route with a battery or an
  out-and-back range), each also under ``max_settled``; a request over it is refused with 422 ``over_limit``.
* ``settle_rate``: cells per second a search settles [1/s]; None: measured once per process
  (:func:`hexcot.api.budget.measured_settle_rate`).
* ``cors_origins``: browser origins allowed to call the API cross-site (comma-separated in the variable, e.g.
  ``https://a.example,http://localhost:5173``, or ``*``); empty: no ``Access-Control-Allow-Origin`` header.
* ``table_path``: the default robot's COT table (a request without ``robot``); the same variable as
  :func:`costmodel.table.default_table_path` reads.
* ``robot_grid``: the grid the tables of added robots are built on: a :class:`~hexcot.costmodel.table.TableGrid`,
  or in the variable a JSON object of axes (``{"incline_rad": [0, 0.1, 0.2, 0.3], "course_rad": [...], "mu":
  [...], "k_s_n_per_m": [...]}``, missing axes the default grid's; :func:`costmodel.catalog.grid_from_dict`), the
  same variable the CLI's catalogue reads. Robots whose table ships with hexcot use the shipped one.
* ``max_build_queue``: robot tables that may wait for the one being built (``POST /robots``); one more is refused
  with 429 ``queue_full``.
* ``table_cache_bytes``: the most the loaded COT tables of robots may take in memory [bytes] (least recently used
  out, reloaded from ``data_dir/tables`` on demand); the default robot's table is always kept and not counted.
"""

from __future__ import annotations

import contextvars
import json
import math
import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar

from pydantic import Field, ValidationError, ValidationInfo, field_validator
from pydantic_settings import BaseSettings, EnvSettingsSource, PydanticBaseSettingsSource, SettingsConfigDict

from hexcot.costmodel.catalog import default_data_dir  # one helper for the data folder, the CLI's too
from hexcot.costmodel.errors import ParameterError
from hexcot.costmodel.table import TableGrid
from hexcot.costmodel.util import check_number
from hexcot.planner import MAX_CELLS

from .errors import SettingsError
from .ratelimit import Limit

FORM_OVERHEAD_BYTES = 65_536
"""Bytes a terrain upload's request body may carry beyond ``max_upload_bytes`` (form fields, multipart framing)."""

PREFIX = "HEXCOT_"
"""The prefix of the variables: ``HEXCOT_`` and the field's name in capitals, but for the two in :data:`ALIASES`."""
ALIASES = {"max_concurrent_queries": "HEXCOT_MAX_QUERIES", "table_path": "HEXCOT_TABLE"}
"""The variables not named after their field (``HEXCOT_TABLE`` is also :func:`costmodel.table.default_table_path`'s)."""

_MINIMUM = {
    "max_upload_bytes": 1,
    "max_cells": 4,
    "graph_cache_size": 1,
    "max_settled": 1,
    "max_raster_cells": 4,
    "max_concurrent_queries": 1,
    "max_storage_bytes": 1,
    "max_build_queue": 1,
    "table_cache_bytes": 1,
    "edge_table_bytes": 0,
}
RATE_FIELDS = ("rate_queries", "rate_uploads", "rate_builds")
"""The per-client rate limits (``RATE/PERIOD [burst N]``, :class:`hexcot.api.ratelimit.Limit`)."""
_BOOL = {"1": True, "true": True, "yes": True, "on": True, "0": False, "false": False, "no": False, "off": False}
_POSITIVE = ("time_budget_s", "settle_rate")  # finite numbers > 0 (settle_rate may be None: measured)
_PATHS = ("data_dir", "table_path", "token_file")
_FROM_ENV: contextvars.ContextVar[frozenset[str]] = contextvars.ContextVar("_FROM_ENV", default=frozenset())
"""The fields whose values are their variables' text (:meth:`Settings.from_env` validating them)."""
_ORIGIN = re.compile(r"\*|https?://[A-Za-z0-9.-]+(:[0-9]{1,5})?|https?://\[[0-9A-Fa-f:.]+\](:[0-9]{1,5})?")
"""A CORS origin: ``*``, or scheme://host[:port] (no path, no trailing slash)."""


def _grid(name: str, data: Any) -> TableGrid:
    """A :class:`TableGrid` from a dict of axes (SettingsError naming ``name`` when it breaks a rule)."""
    from hexcot.costmodel.catalog import grid_from_dict

    try:
        return grid_from_dict(data)
    except (ParameterError, ValueError, TypeError) as exc:
        raise SettingsError(f"{name}: {exc}"[:300]) from None


def _from_text(name: str, var: str, text: str) -> Any:
    """The value of field ``name`` from the text of its variable ``var``; SettingsError naming ``var``."""
    if name in _MINIMUM:
        lo = _MINIMUM[name]
        try:
            number = int(text.replace("_", ""))
        except ValueError:
            raise SettingsError(f"{var} must be an integer >= {lo}: {text!r}") from None
        if number < lo:
            raise SettingsError(f"{var} must be an integer >= {lo}: {text!r}")
        return number
    if name in _POSITIVE:
        try:
            real = float(text)
        except ValueError:
            raise SettingsError(f"{var} must be a finite number > 0: {text!r}") from None
        if not (math.isfinite(real) and real > 0):
            raise SettingsError(f"{var} must be a finite number > 0: {text!r}")
        return real
    if name == "robot_grid":
        try:
            data = json.loads(text)
        except ValueError as exc:
            raise SettingsError(f"{var} must be a JSON object of table axes: {exc}"[:300]) from None
        return _grid(var, data)
    if name == "anonymous_writes":
        flag = text.strip().lower()
        if flag not in _BOOL:
            raise SettingsError(f"{var} must be one of {sorted(_BOOL)}: {text!r}")
        return _BOOL[flag]
    if name in RATE_FIELDS:
        try:
            Limit.parse(var, text)
        except SettingsError as exc:
            raise SettingsError(str(exc)) from None
        return text.strip()
    if name == "cors_origins":
        origins = tuple(o.strip() for o in text.split(",") if o.strip())
        bad = [o for o in origins if not _ORIGIN.fullmatch(o)]
        if bad:
            raise SettingsError(f"{var} must be '*' or comma-separated scheme://host[:port] origins: {bad[0]!r}")
        return origins
    return Path(text)  # _PATHS


def _checked(name: str, value: Any) -> Any:
    """``value`` for field ``name`` as the field keeps it, or SettingsError naming the field, the rule, the value."""
    if name in _PATHS:
        if value is None:
            return default_data_dir() if name == "data_dir" else None
        return Path(value)
    if name == "anonymous_writes" and not isinstance(value, bool):
        raise SettingsError(f"'anonymous_writes' must be true or false: {value!r}")
    if name in RATE_FIELDS:
        Limit.parse(name, value)  # SettingsError naming the field
    if name == "robot_grid" and value is not None and not isinstance(value, TableGrid):
        return _grid("robot_grid", value)
    if name in _MINIMUM:
        return check_number(name, value, error=SettingsError, integer=True, ge=_MINIMUM[name])
    if name in _POSITIVE and not (value is None and name == "settle_rate"):
        return check_number(name, value, error=SettingsError, gt=0)
    if name == "cors_origins":
        if isinstance(value, str) or not all(isinstance(o, str) for o in value):
            raise SettingsError(f"'cors_origins' must be a sequence of origins: {value!r}")
        for origin in value:
            if not _ORIGIN.fullmatch(origin):
                raise SettingsError(f"'cors_origins' must be '*' or scheme://host[:port] origins (no path): {origin!r}")
        return tuple(value)
    return value


def _settings_error(exc: ValidationError) -> SettingsError:
    """The SettingsError a field's check raised inside pydantic's validation, or one naming what pydantic refused."""
    first = exc.errors()[0]
    cause = first.get("ctx", {}).get("error")
    if isinstance(cause, SettingsError):
        return cause
    where = ".".join(str(part) for part in first["loc"])
    return SettingsError(f"'{where}': {first['msg']}: {first.get('input')!r}"[:300])


class _Environment(EnvSettingsSource):
    """pydantic-settings' environment source over a given mapping (``os.environ`` by default): the variables of
    :data:`ENV` as they are spelled there (upper case); one set to blanks counts as unset."""

    def __init__(self, settings_cls: type[BaseSettings], environ: Mapping[str, str]):
        self._environ = {k: v for k, v in environ.items() if k in _FIELD_OF and isinstance(v, str) and v.strip()}
        super().__init__(settings_cls)

    def _load_env_vars(self) -> Mapping[str, str | None]:
        return {k.lower(): v for k, v in self._environ.items()}  # the source matches lower-cased names


class Settings(BaseSettings):
    """The service's limits and locations (see the module docstring for each field and its variable).

    ``Settings(...)`` takes the fields' values and reads no variable; :meth:`from_env` reads them. A value that
    breaks its field's rule raises SettingsError naming the field (or, from the environment, the variable)."""

    model_config: ClassVar[SettingsConfigDict] = SettingsConfigDict(
        frozen=True,
        extra="forbid",
        arbitrary_types_allowed=True,  # TableGrid
        env_prefix=PREFIX,
        case_sensitive=False,  # but only the upper-case spelling is read (_Environment)
        enable_decoding=False,  # every variable is text, parsed by its field (_from_text), not JSON-decoded
        validate_by_name=True,
        validate_by_alias=True,
    )

    data_dir: Path = Field(default_factory=default_data_dir)
    max_upload_bytes: int = 32 * 1024 * 1024
    max_cells: int = MAX_CELLS
    graph_cache_size: int = 8
    max_settled: int = 20_000_000
    max_raster_cells: int = 1024 * 1024
    max_concurrent_queries: int = Field(
        default_factory=lambda: os.cpu_count() or 2, validation_alias=ALIASES["max_concurrent_queries"]
    )
    max_storage_bytes: int = 1024**3
    time_budget_s: float = 10.0
    settle_rate: float | None = None
    cors_origins: tuple[str, ...] = ()
    table_path: Path | None = Field(default=None, validation_alias=ALIASES["table_path"])
    robot_grid: TableGrid | None = None
    max_build_queue: int = 4
    table_cache_bytes: int = 256 * 1024 * 1024
    edge_table_bytes: int = 16 * 1024 * 1024
    token_file: Path | None = None
    anonymous_writes: bool = True
    rate_queries: str = "100/s burst 200"
    rate_uploads: str = "60/min burst 30"
    rate_builds: str = "30/h burst 10"

    def __init__(self, **values: Any) -> None:
        try:
            super().__init__(**values)
        except ValidationError as exc:
            raise _settings_error(exc) from None

    @classmethod
    def settings_customise_sources(
        cls,
        settings_cls: type[BaseSettings],
        init_settings: PydanticBaseSettingsSource,
        env_settings: PydanticBaseSettingsSource,
        dotenv_settings: PydanticBaseSettingsSource,
        file_secret_settings: PydanticBaseSettingsSource,
    ) -> tuple[PydanticBaseSettingsSource, ...]:
        """The constructor's values only: the environment is read by :meth:`from_env`, on purpose."""
        return (init_settings,)

    @field_validator("*", mode="before")
    @classmethod
    def _check(cls, value: Any, info: ValidationInfo) -> Any:
        name = info.field_name
        assert name is not None
        if name in _FROM_ENV.get():
            value = _from_text(name, ENV[name], value)
        return _checked(name, value)

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None, **overrides: Any) -> Settings:
        """Settings from ``HEXCOT_*`` variables (``environ``, default ``os.environ``); ``overrides`` win.

        A variable that is set but malformed raises SettingsError naming it.
        """
        found = _Environment(cls, os.environ if environ is None else environ)()
        by_field = {
            _FIELD_OF.get(key, key): text  # an alias's key is its variable
            for key, text in found.items()
        }
        given = {k: v for k, v in overrides.items() if v is not None}
        token = _FROM_ENV.set(frozenset(by_field) - frozenset(given))
        try:
            return cls(**{**by_field, **given})
        finally:
            _FROM_ENV.reset(token)

    @property
    def max_body_bytes(self) -> int:
        """The largest request body of a terrain upload [bytes]: max_upload_bytes + FORM_OVERHEAD_BYTES."""
        return self.max_upload_bytes + FORM_OVERHEAD_BYTES

    def limits(self) -> dict:
        """The client-visible limits (no paths), for ``GET /health``."""
        return {
            "max_upload_bytes": self.max_upload_bytes,
            "max_cells": self.max_cells,
            "max_settled": self.max_settled,
            "max_raster_cells": self.max_raster_cells,
            "graph_cache_size": self.graph_cache_size,
            "max_concurrent_queries": self.max_concurrent_queries,
            "max_storage_bytes": self.max_storage_bytes,
            "time_budget_s": self.time_budget_s,
            "max_build_queue": self.max_build_queue,
            "table_cache_bytes": self.table_cache_bytes,
            "rate_limits_per_client": {name[5:]: getattr(self, name) for name in RATE_FIELDS},
        }


ENV = {name: ALIASES.get(name, PREFIX + name.upper()) for name in Settings.model_fields}
"""The environment variable of each field."""
_FIELD_OF = {var: name for name, var in ENV.items()}
