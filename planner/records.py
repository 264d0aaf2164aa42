"""The parts of the planner's results as records: frozen dataclasses whose fields are their JSON fields.

A record's fields carry their units in their names (``energy_j``, ``distance_m``) and a description in their
metadata (:func:`quantity`); :meth:`Record.to_dict` is their one serialisation, and the service's response models
are built from the same fields (``hexcot.api.schemas.record_model``), so a field added here appears in the library's
``to_dict()``, the CLI's ``--json`` and the HTTP answers at once. A record also reads like the dict it replaces
(``far["x"]``, ``dict(totals)``), for scripts written against the dicts.
"""

from __future__ import annotations

import dataclasses
import functools
import typing
from collections.abc import Iterator
from typing import Any, ClassVar


def quantity(
    description: str, *, finite: bool = True, flatten: bool = False, omit_none: bool = False, **kwargs: Any
) -> Any:
    """A record's field with its description (units in the field's name). ``finite=False``: a number (or numbers)
    that may be NaN or infinite, null in JSON, so the response model allows null. ``flatten``: a record whose
    fields are written in place of the field. ``omit_none``: left out of :meth:`Record.to_dict` when None (a
    key that appears only with an option, e.g. a leg's battery left without a battery)."""
    meta = {"description": description, "finite": finite, "flatten": flatten, "omit_none": omit_none}
    if omit_none:
        kwargs.setdefault("default", None)
    return dataclasses.field(metadata=meta, **kwargs)


@dataclasses.dataclass(frozen=True)
class Record:
    """Base of the results' parts: :meth:`to_dict` from the fields, read-only mapping access for old scripts.

    ``DERIVED`` names properties written after the fields (e.g. a battery's ``budget_j``), typed by their return
    annotation and described by their docstring's first line.
    """

    DERIVED: ClassVar[tuple[str, ...]] = ()

    def to_dict(self) -> dict[str, Any]:
        """The fields as a dict (records inside as dicts), in declaration order, then the derived values."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.metadata.get("omit_none") and value is None:
                continue
            if f.metadata.get("flatten") and isinstance(value, Record):
                out.update(value.to_dict())
            else:
                out[f.name] = _plain(value)
        for name in self.DERIVED:
            out[name] = _plain(getattr(self, name))
        return out

    # -- reads like the dict it replaces ------------------------------------------------------------------------
    def keys(self) -> list[str]:
        """The JSON field names, in order."""
        return list(self.to_dict())

    def items(self) -> list[tuple[str, Any]]:
        """(name, JSON value) pairs, in order."""
        return list(self.to_dict().items())

    def __getitem__(self, key: str) -> Any:
        d = self.to_dict()
        if key not in d:
            raise KeyError(key)
        return d[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self.keys())


def _plain(value: Any) -> Any:
    if isinstance(value, Record):
        return value.to_dict()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


@functools.cache
def json_keys(cls: type[Record]) -> tuple[str, ...]:
    """The keys of a record class's :meth:`~Record.to_dict`, in order (flattened records' keys in place)."""
    out: list[str] = []
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if f.metadata.get("flatten"):
            out.extend(json_keys(hints[f.name]))
        else:
            out.append(f.name)
    return (*out, *cls.DERIVED)
