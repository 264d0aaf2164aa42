"""Uncertain inputs and Monte Carlo ranges and routes: the chance of getting there and back.

Every figure the planner gives is for one friction coefficient mu and one stiffness k_s per surface, one battery
capacity and one electrical model. Here some of them are distributions (:class:`Distribution`: a normal with
bounds, a uniform, or a list of samples), gathered in :class:`Uncertainty` with the number of samples and the
seed. :func:`uncertain_range` and :func:`uncertain_route` draw N samples of every uncertain input from one
``numpy.random.Generator`` seeded with the seed (common random numbers: each input has its own column of uniform
draws, so the same seed gives the same result, and a wider spread moves every sample further from the nominal
value along the same quantile), and run one exact search per sample on that sample's own edge costs (the COT
table's curves on the sampled surface, the sampled electrical model). The terrain's parts of a graph (its surface
classes, neighbour table, gradients and clear cells) are made once and shared by every sample; only the cost
curves and the search weights are made per sample. Samples run in threads (the compiled search releases the GIL).

What comes back: per cell the probability of reaching it (and of reaching it and returning, out and back) with
the Monte Carlo standard error sqrt(p (1 - p) / N); for a route, the distribution of each sample's least-energy
route's energy (mean, p5, p50, p95, with bootstrap standard errors from the same seed) and the probability that
the sample's battery covers it (and the way back).

Without uncertainty (:data:`NO_UNCERTAINTY`, or every spread zero) the answers are the nominal ones exactly.

Examples
--------
>>> from hexcot.planner.uncertainty import Distribution, Uncertainty
>>> Distribution.of("mu", {"mean": 0.5, "sd": 0.05, "min": 0.4, "max": 0.6})
Distribution(kind='normal', mean=0.5, sd=0.05, lo=0.4, hi=0.6, values=())
>>> Distribution.of("mu", {"uniform": [0.4, 0.6]}).mean
0.5
>>> Uncertainty(samples=64, seed=1, mu=Distribution.of("mu", {"mean": 0.5, "sd": 0.05})).uncertain
True
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from statistics import NormalDist
from typing import Any

import numpy as np

from hexcot.costmodel.electrical import ElectricalModel
from hexcot.costmodel.errors import HexcotError
from hexcot.costmodel.params import Surface
from hexcot.costmodel.table import CotTable

from .battery import Battery
from .costs import TableEdgeCost, battery_curves
from .errors import NoRouteError, UncertaintyError
from .graph import MAX_SETTLED, GridGraph, _assemble, _sample
from .mission import Mission, plan_mission
from .query import Query
from .reach import Range, range_on
from .route import Route, build_route, check_battery, route_on, way_back_cost
from .terrain import Point, Terrain

__all__ = [
    "CLASSES_VARY",
    "DEFAULT_LEVELS",
    "MODEL_INPUTS",
    "MAX_SAMPLES",
    "NO_UNCERTAINTY",
    "Distribution",
    "EnergyQuantiles",
    "Uncertainty",
    "UncertainRange",
    "UncertainRoute",
    "uncertain_range",
    "uncertain_route",
    "split_legend",
]

MAX_SAMPLES = 4096
"""The most samples one call may ask for (each is one or two exact searches)."""

DEFAULT_LEVELS = (0.5, 0.9, 0.95)
"""The probability levels whose contours a range reports by default."""

MAX_REL_SD = 1.0 / 3.0
"""The largest relative spread of the battery's capacity: its normal is cut at +-3 sd, which stays > 0."""

_NORMAL = NormalDist()
_BOOTSTRAP = 200  # resamples for a quantile's standard error


# ---- a distribution of one scalar ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Distribution:
    """The distribution of one scalar: ``kind`` "normal" (``mean``, ``sd``, cut to [``lo``, ``hi``]), "uniform"
    (on [``lo``, ``hi``]) or "samples" (each of ``values`` equally likely). Build it with :meth:`of` or the
    class methods; :meth:`quantile` maps uniform draws in (0, 1) to values (inverse CDF), so common random numbers
    carry from one spread to another."""

    kind: str
    mean: float
    sd: float = 0.0
    lo: float = -math.inf
    hi: float = math.inf
    values: tuple[float, ...] = ()

    def __post_init__(self):
        if self.kind not in ("normal", "uniform", "samples"):
            raise UncertaintyError(f"a distribution's 'kind' must be normal, uniform or samples: {self.kind!r}")

    @classmethod
    def normal(
        cls, name: str, mean: float, sd: float, lo: float | None = -math.inf, hi: float | None = math.inf
    ) -> Distribution:
        """A normal of ``mean`` and ``sd`` cut to [lo, hi] (None: unbounded; ``name`` names the input in errors)."""
        mean = _finite(f"{name}.mean", mean)
        sd = _finite(f"{name}.sd", sd)
        if sd < 0:
            raise UncertaintyError(f"'{name}.sd' must be >= 0: {sd!r}")
        lo = -math.inf if lo is None else _number(f"{name}.min", lo)
        hi = math.inf if hi is None else _number(f"{name}.max", hi)
        if not lo <= mean <= hi:
            raise UncertaintyError(f"'{name}.mean' must lie within min and max [{lo!r}, {hi!r}]: {mean!r}")
        return cls("normal", float(mean), float(sd), float(lo), float(hi))

    @classmethod
    def uniform(cls, name: str, lo: float, hi: float) -> Distribution:
        """A uniform on [lo, hi]."""
        lo, hi = _finite(f"{name}.uniform[0]", lo), _finite(f"{name}.uniform[1]", hi)
        if hi < lo:
            raise UncertaintyError(f"'{name}.uniform' must be [lo, hi] with lo <= hi: {[lo, hi]!r}")
        return cls("uniform", 0.5 * (lo + hi), (hi - lo) / math.sqrt(12.0), float(lo), float(hi))

    @classmethod
    def samples(cls, name: str, values: Iterable[float]) -> Distribution:
        """Each of ``values`` equally likely (e.g. a calibration's bootstrap)."""
        vals = tuple(_finite(f"{name}[{i}]", v) for i, v in enumerate(values))
        if not vals:
            raise UncertaintyError(f"'{name}' must list at least one sample: []")
        arr = np.asarray(vals)
        return cls("samples", float(arr.mean()), float(arr.std()), float(arr.min()), float(arr.max()), vals)

    @classmethod
    def of(cls, name: str, spec: Any) -> Distribution:
        """From JSON: ``{"mean", "sd", "min", "max"}`` (min and max optional), ``{"uniform": [lo, hi]}``, or a
        list of samples. UncertaintyError naming ``name``, the rule and the value otherwise."""
        if isinstance(spec, Distribution):
            return spec
        if isinstance(spec, (list, tuple)):
            return cls.samples(name, spec)
        if isinstance(spec, dict):
            if "uniform" in spec:
                extra = sorted(set(spec) - {"uniform"})
                bounds = spec["uniform"]
                if extra or not isinstance(bounds, (list, tuple)) or len(bounds) != 2:
                    raise UncertaintyError(f"'{name}' must be {{\"uniform\": [lo, hi]}}: {spec!r}"[:300])
                return cls.uniform(name, bounds[0], bounds[1])
            extra = sorted(set(spec) - {"mean", "sd", "min", "max"})
            if extra or "mean" not in spec or "sd" not in spec:
                raise UncertaintyError(
                    f'\'{name}\' must be {{"mean": .., "sd": .., "min": .., "max": ..}} (min, max optional), '
                    f'{{"uniform": [lo, hi]}} or a list of samples: {spec!r}'[:300]
                )
            return cls.normal(name, spec["mean"], spec["sd"], spec.get("min"), spec.get("max"))
        raise UncertaintyError(f"'{name}' must be a distribution (an object or a list of samples): {spec!r}"[:300])

    @property
    def spread(self) -> bool:
        """Whether it varies at all (False: every draw is ``mean``)."""
        if self.kind == "normal":
            return self.sd > 0 and self.lo < self.hi
        return self.lo < self.hi

    def quantile(self, u: np.ndarray) -> np.ndarray:
        """The values at probabilities ``u`` in (0, 1) (the inverse CDF; exactly ``mean`` without spread)."""
        u = np.asarray(u, dtype=float)
        if not self.spread:
            return np.full(u.shape, self.mean)
        if self.kind == "uniform":
            return self.lo + (self.hi - self.lo) * u
        if self.kind == "samples":
            vals = np.asarray(self.values)
            return vals[np.minimum((u * vals.size).astype(np.int64), vals.size - 1)]
        a = _NORMAL.cdf((self.lo - self.mean) / self.sd) if math.isfinite(self.lo) else 0.0
        b = _NORMAL.cdf((self.hi - self.mean) / self.sd) if math.isfinite(self.hi) else 1.0
        p = np.clip(a + (b - a) * u, 1e-15, 1 - 1e-15)
        z = np.array([_NORMAL.inv_cdf(float(x)) for x in p.ravel()]).reshape(p.shape)
        return np.clip(self.mean + self.sd * z, self.lo, self.hi)

    def within(self, name: str, lo: float, hi: float, what: str) -> Distribution:
        """The distribution with its support inside [lo, hi] (``what`` says whose range that is): a normal
        without bounds is cut there; a mean, bound, or sample outside is refused."""
        if not lo <= self.mean <= hi:
            raise UncertaintyError(f"'{name}.mean' must lie within {what} [{lo:g}, {hi:g}]: {self.mean!r}")
        if self.kind == "normal":
            new_lo, new_hi = max(self.lo, lo), min(self.hi, hi)
            for key, given in (("min", self.lo), ("max", self.hi)):
                if math.isfinite(given) and not lo <= given <= hi:
                    raise UncertaintyError(f"'{name}.{key}' must lie within {what} [{lo:g}, {hi:g}]: {given!r}")
            return replace(self, lo=new_lo, hi=new_hi)
        if self.lo < lo or self.hi > hi:
            bad = self.lo if self.lo < lo else self.hi
            raise UncertaintyError(f"'{name}' must lie within {what} [{lo:g}, {hi:g}]: {bad!r}")
        return self

    def to_dict(self) -> dict:
        """As JSON, in the form :meth:`of` reads (a normal's missing bounds null)."""
        if self.kind == "uniform":
            return {"uniform": [self.lo, self.hi]}
        if self.kind == "samples":
            return {"samples": list(self.values)}
        out: dict[str, float | None] = {"mean": self.mean, "sd": self.sd}
        out["min"] = self.lo if math.isfinite(self.lo) else None
        out["max"] = self.hi if math.isfinite(self.hi) else None
        return out


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise UncertaintyError(f"'{name}' must be a number: {value!r}"[:300])
    if math.isnan(value):
        raise UncertaintyError(f"'{name}' must be a number: {value!r}")
    return float(value)


def _finite(name: str, value: Any) -> float:
    value = _number(name, value)
    if not math.isfinite(value):
        raise UncertaintyError(f"'{name}' must be finite: {value!r}")
    return value


# ---- what is uncertain ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Uncertainty:
    """What is uncertain, and how many samples to draw from which seed.

    Attributes
    ----------
    samples : N, the number of Monte Carlo samples, 1 to :data:`MAX_SAMPLES`.
    seed : the seed of the ``numpy.random.Generator`` (the same seed, the same result).
    mu, k_s : the one surface's friction coefficient and stiffness [N/m] (needs one surface for every cell: the
        query's ``surface``); None: the nominal surface's value.
    capacity_rel_sd : the battery capacity's relative standard deviation (a normal of mean 1 cut at +-3 sd).
    idle_power_w : the electrical model's idle power [W] (cut at 0); needs an electrical model or sets one.
    efficiency : the drivetrain efficiency, battery to legs (cut to (0, 1]); with a motor model, its gearbox's.
    workers : threads running samples (default: the machine's cores).
    """

    samples: int = 1
    seed: int = 0
    mu: Distribution | None = None
    k_s: Distribution | None = None
    capacity_rel_sd: float = 0.0
    idle_power_w: Distribution | None = None
    efficiency: Distribution | None = None
    workers: int | None = field(default=None, compare=False)
    classes: Any = ()
    """Per class of the terrain's legend, its mu and k_s distributions: a mapping {code: {"mu": spec, "k_s": spec}}
    (each spec as :meth:`Distribution.of` takes it, either optional), kept as a tuple of (code, mu, k_s)."""
    together: bool = False
    """With ``classes``: whether the classes vary together (one uniform draw per sample shared by every class's
    mu, one by every k_s: a wet day makes every surface slippery) or independently (each its own)."""
    layer_mu_sd: float = 0.0
    """On the terrain's own surfaces (its per-cell layers or legend, no single ``surface``): the sd of one normal
    shift per sample added to every cell's mu (cut at +-3 sd, then to the table's mu axis): the layer's map is
    kept, its level is uncertain."""
    resistance_ohm: Distribution | None = None
    """A DC motor model's winding resistance [ohm] (cut at 0)."""
    model_correlation: tuple[tuple[float, ...], ...] = ()
    """The correlation matrix of (idle power, efficiency, resistance), in that order (:data:`MODEL_INPUTS`), drawn
    through a Gaussian copula (each keeps its own distribution); () or the identity: independent. A calibration's
    (:meth:`from_calibration`)."""
    layer_ks_rel_sd: float = 0.0
    """Likewise the relative sd of one normal factor per sample on every cell's k_s (at most 1/3, cut at +-3 sd, so
    the factor stays > 0; then cut to the table's k_s axis)."""

    def __post_init__(self):
        if isinstance(self.samples, bool) or not isinstance(self.samples, (int, np.integer)):
            raise UncertaintyError(f"'samples' must be an integer: {self.samples!r}")
        if not 1 <= self.samples <= MAX_SAMPLES:
            raise UncertaintyError(f"'samples' must be between 1 and {MAX_SAMPLES}: {self.samples!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise UncertaintyError(f"'seed' must be an integer >= 0: {self.seed!r}")
        rel = _finite("capacity_rel_sd", self.capacity_rel_sd)
        if not 0 <= rel <= MAX_REL_SD:
            raise UncertaintyError(f"'capacity_rel_sd' must be in [0, {MAX_REL_SD:.4g}]: {rel!r}")
        for name in ("mu", "k_s", "idle_power_w", "efficiency", "resistance_ohm"):
            value = getattr(self, name)
            if value is not None and not isinstance(value, Distribution):
                raise UncertaintyError(f"'{name}' must be a Distribution or None: {value!r}"[:300])
        if self.workers is not None and (not isinstance(self.workers, int) or self.workers < 1):
            raise UncertaintyError(f"'workers' must be an integer >= 1: {self.workers!r}")
        object.__setattr__(self, "classes", _class_spreads(self.classes))
        if not isinstance(self.together, bool):
            raise UncertaintyError(f"'together' must be true or false: {self.together!r}")
        if self.classes and (self.mu is not None or self.k_s is not None):
            raise UncertaintyError("give 'mu' and 'k_s' (one surface) or 'classes' (the legend's), not both")
        object.__setattr__(self, "model_correlation", _correlation_matrix(self.model_correlation))
        layer_mu = _finite("layer_mu_sd", self.layer_mu_sd)
        layer_ks = _finite("layer_ks_rel_sd", self.layer_ks_rel_sd)
        if layer_mu < 0:
            raise UncertaintyError(f"'layer_mu_sd' must be >= 0: {layer_mu!r}")
        if not 0 <= layer_ks <= MAX_REL_SD:
            raise UncertaintyError(
                f"'layer_ks_rel_sd' must be in [0, {MAX_REL_SD:.4g}] (a factor cut at +-3 sd stays > 0): {layer_ks!r}"
            )
        if (layer_mu or layer_ks) and (self.classes or self.mu is not None or self.k_s is not None):
            raise UncertaintyError(
                "give the layers' spreads ('layer_mu_sd', 'layer_ks_rel_sd'), one surface's ('mu', 'k_s') or the "
                "legend classes' ('classes'), not two of them"
            )

    @property
    def uncertain(self) -> bool:
        """Whether any input varies."""
        per_class = [d for _, m, k in self.classes for d in (m, k)]
        spread = [
            d.spread
            for d in (self.mu, self.k_s, self.idle_power_w, self.efficiency, self.resistance_ohm, *per_class)
            if d is not None
        ]
        return any(spread) or self.capacity_rel_sd > 0 or self.layer_mu_sd > 0 or self.layer_ks_rel_sd > 0

    def to_dict(self) -> dict:
        """The inputs as JSON (units in the names)."""
        return {
            "samples": int(self.samples),
            "seed": int(self.seed),
            "mu": None if self.mu is None else self.mu.to_dict(),
            "k_s_n_per_m": None if self.k_s is None else self.k_s.to_dict(),
            "capacity_rel_sd": self.capacity_rel_sd,
            "idle_power_w": None if self.idle_power_w is None else self.idle_power_w.to_dict(),
            "efficiency": None if self.efficiency is None else self.efficiency.to_dict(),
            **({} if self.resistance_ohm is None else {"resistance_ohm": self.resistance_ohm.to_dict()}),
            **(
                {
                    "model_correlation": {
                        "inputs": list(MODEL_INPUTS),
                        "matrix": [list(r) for r in self.model_correlation],
                    }
                }
                if self.model_correlation
                else {}
            ),
            **(
                {
                    "classes": {
                        str(code): {
                            "mu": None if m is None else m.to_dict(),
                            "k_s_n_per_m": None if k is None else k.to_dict(),
                        }
                        for code, m, k in self.classes
                    },
                    "classes_vary": "together" if self.together else "independently",
                }
                if self.classes
                else {}
            ),
            **(
                {"layers": {"mu_sd": self.layer_mu_sd, "ks_rel_sd": self.layer_ks_rel_sd}}
                if self.layer_mu_sd or self.layer_ks_rel_sd
                else {}
            ),
        }

    @classmethod
    def from_calibration(cls, calibration: Any, *, samples: int, seed: int = 0, **more: Any) -> Uncertainty:
        """The electrical model's fitted parameters as a calibration reports them (a
        :class:`~hexcot.planner.calibrate.Calibration`, or the JSON of ``hexcot calibrate --json``): each a normal
        of its value and sd (idle power cut at 0, the efficiency or a motor's gearbox efficiency to (0, 1], a
        motor's resistance at 0), drawn jointly with the fit's correlations; ``more``: the other fields (e.g.
        ``mu``, ``capacity_rel_sd``). The query's electrical model should be the calibrated one (its other values
        are kept)."""
        return cls(samples=samples, seed=seed, **_from_calibration(calibration), **more)

    @classmethod
    def around(cls, query: Query, *, samples: int, seed: int = 0, **spreads: Any) -> Uncertainty:
        """:meth:`of` around ``query``'s nominal values: its surface, and its electrical model's idle power and
        drivetrain efficiency (the spreads' centres); ``spreads`` as :meth:`of` takes them (the CLI's flags and the
        service's ``uncertainty`` fields)."""
        model = query.electrical
        return cls.of(
            samples=samples,
            seed=seed,
            surface=query.surface,
            idle_power_w=None if model is None else model.idle_power_w,
            efficiency=None if model is None else model.drivetrain_efficiency,
            **spreads,
        )

    @classmethod
    def of(
        cls,
        *,
        samples: int,
        seed: int = 0,
        surface: Surface | None = None,
        mu_sd: float | None = None,
        ks_rel_sd: float | None = None,
        capacity_rel_sd: float | None = None,
        idle_power_w: float | None = None,
        idle_power_sd_w: float | None = None,
        efficiency: float | None = None,
        efficiency_sd: float | None = None,
        classes: Any = None,
        classes_vary: str | None = None,
    ) -> Uncertainty:
        """The CLI's spreads around nominal values: ``mu_sd`` absolute and ``ks_rel_sd`` relative around
        ``surface``, ``idle_power_sd_w`` absolute around ``idle_power_w``, ``efficiency_sd`` absolute around
        ``efficiency`` (each a normal; cut to the table's grid when the search checks it); ``classes`` the legend
        classes' distributions ({code: {"mu": spec, "k_s": spec}}, e.g. from :func:`split_legend`) varying
        ``classes_vary`` ("independently", the default, or "together")."""
        if classes_vary is not None and classes_vary not in CLASSES_VARY:
            raise UncertaintyError(f"'classes_vary' must be one of {list(CLASSES_VARY)}: {classes_vary!r}"[:300])
        if classes_vary is not None and not classes:
            raise UncertaintyError(
                f"'classes_vary' {classes_vary!r} needs class spreads ('classes', or distributions in the legend)"
            )
        mu = ks = idle = eff = None
        layer_mu = layer_ks = 0.0
        if (mu_sd is not None or ks_rel_sd is not None) and surface is None:
            # the terrain's own surfaces (layers or legend): one shift of every cell's mu, one factor on its k_s
            layer_mu = 0.0 if mu_sd is None else _spread("mu_sd", mu_sd)
            if ks_rel_sd is not None:
                layer_ks = _spread("ks_rel_sd", ks_rel_sd)
                if layer_ks > MAX_REL_SD:
                    raise UncertaintyError(
                        f"'ks_rel_sd' on the terrain's own surfaces must be at most {MAX_REL_SD:.4g} (one factor on "
                        f"every cell's k_s, cut at +-3 sd, stays > 0): {layer_ks!r}"
                    )
        elif mu_sd is not None or ks_rel_sd is not None:
            assert surface is not None
            if mu_sd is not None:
                mu = Distribution.normal("mu", surface.mu, _spread("mu_sd", mu_sd))
            if ks_rel_sd is not None:
                ks = Distribution.normal("k_s", surface.k_s, _spread("ks_rel_sd", ks_rel_sd) * surface.k_s)
        if idle_power_sd_w is not None:
            idle = Distribution.normal("idle_power_w", idle_power_w or 0.0, _spread("idle_power_sd_w", idle_power_sd_w))
        if efficiency_sd is not None:
            eff = Distribution.normal(
                "efficiency", 1.0 if efficiency is None else efficiency, _spread("efficiency_sd", efficiency_sd)
            )
        rel = 0.0 if capacity_rel_sd is None else _spread("capacity_rel_sd", capacity_rel_sd)
        return cls(
            samples=samples,
            seed=seed,
            mu=mu,
            k_s=ks,
            capacity_rel_sd=rel,
            idle_power_w=idle,
            efficiency=eff,
            classes=classes or (),
            together=classes_vary == "together",
            layer_mu_sd=layer_mu,
            layer_ks_rel_sd=layer_ks,
        )


def _calibrated(cal: Any) -> tuple[dict[str, tuple[float, float]], dict[str, dict[str, float]]]:
    """A calibration's fitted parameters {name: (value, sd)} and correlations {name: {name: r}} from a
    :class:`~hexcot.planner.calibrate.Calibration` or its JSON (``hexcot calibrate --json``)."""
    if hasattr(cal, "to_dict"):
        cal = cal.to_dict()
    if not isinstance(cal, dict):
        raise UncertaintyError(f"'calibration' must be a calibration or its JSON object: {type(cal).__name__}")
    fitted: dict[str, tuple[float, float]] = {}
    for name in ("idle_power_w", "efficiency", "gearbox_efficiency", "resistance_ohm"):
        sd = cal.get(f"{name}_sd")
        if name in cal and sd is not None:
            fitted[name] = (_finite(f"calibration.{name}", cal[name]), _finite(f"calibration.{name}_sd", sd))
    if not fitted:
        raise UncertaintyError(
            "'calibration' has no fitted parameter with its sd (idle_power_w, efficiency, gearbox_efficiency, "
            "resistance_ohm and their '_sd'): is it the JSON of hexcot calibrate --json?"
        )
    corr: dict[str, dict[str, float]] = {}
    block = cal.get("correlation") or {}
    names, matrix = block.get("parameters"), block.get("matrix")
    if names and matrix:
        for i, a in enumerate(names):
            for j, b in enumerate(names):
                corr.setdefault(a, {})[b] = _finite(f"calibration.correlation[{i}][{j}]", matrix[i][j])
    return fitted, corr


def _from_calibration(cal: Any) -> dict[str, Any]:
    """The Uncertainty fields a calibration sets: each fitted parameter a normal of its value and sd (idle power
    cut at 0, an efficiency to (0, 1], a resistance at 0), and their correlation matrix."""
    fitted, corr = _calibrated(cal)
    eff_name = "gearbox_efficiency" if "gearbox_efficiency" in fitted else "efficiency"
    source = {"idle_power_w": "idle_power_w", "efficiency": eff_name, "resistance_ohm": "resistance_ohm"}
    bounds = {"idle_power_w": (0.0, None), "efficiency": (1e-6, 1.0), "resistance_ohm": (0.0, None)}
    out: dict[str, Any] = {}
    for field_name, name in source.items():
        if name in fitted:
            value, sd = fitted[name]
            if sd < 0:
                raise UncertaintyError(f"'calibration.{name}_sd' must be >= 0: {sd!r}")
            lo, hi = bounds[field_name]
            out[field_name] = Distribution.normal(field_name, min(max(value, lo), hi or value), sd, lo, hi)
    k = len(MODEL_INPUTS)
    c = np.eye(k)
    for i, a in enumerate(MODEL_INPUTS):
        for j, b in enumerate(MODEL_INPUTS):
            if i != j and source[a] in fitted and source[b] in fitted:
                c[i, j] = corr.get(source[a], {}).get(source[b], 0.0)
    if not np.array_equal(c, np.eye(k)):
        out["model_correlation"] = tuple(tuple(float(v) for v in row) for row in c)
    return out


def _class_spreads(classes: Any) -> tuple[tuple[int, Distribution | None, Distribution | None], ...]:
    """``Uncertainty.classes`` as a sorted tuple of (code, mu, k_s); UncertaintyError naming the entry."""
    if isinstance(classes, tuple) and all(isinstance(c, tuple) and len(c) == 3 for c in classes):
        return classes
    if not isinstance(classes, dict):
        raise UncertaintyError(f"'classes' must map class codes to {{'mu': .., 'k_s': ..}}: {classes!r}"[:300])
    out = []
    for key, entry in classes.items():
        try:
            code = int(key)
        except (TypeError, ValueError):
            raise UncertaintyError(f"'classes' keys must be integer class codes: {key!r}") from None
        if not isinstance(entry, dict) or not entry or set(entry) - {"mu", "k_s"}:
            raise UncertaintyError(f"'classes[{code}]' must hold 'mu' and/or 'k_s': {entry!r}"[:300])
        mu = Distribution.of(f"classes[{code}].mu", entry["mu"]) if entry.get("mu") is not None else None
        ks = Distribution.of(f"classes[{code}].k_s", entry["k_s"]) if entry.get("k_s") is not None else None
        out.append((code, mu, ks))
    return tuple(sorted(out, key=lambda c: c[0]))


def split_legend(legend: Any) -> tuple[Any, dict[str, dict[str, Distribution]]]:
    """A legend whose classes may give ``mu`` and ``k_s`` as distributions (any form :meth:`Distribution.of`
    reads: ``{"mean", "sd", "min", "max"}``, ``{"uniform": [lo, hi]}``, a list of samples): (the legend with each
    distribution replaced by its mean, the nominal surface, and the distributions per class as
    :attr:`Uncertainty.classes` takes them, ``{code: {"mu": .., "k_s": ..}}``, empty when every value is a number).
    The nominal legend is validated where it is used (:func:`hexcot.planner.io.load_legend`); UncertaintyError
    naming the class and the quantity for a malformed distribution."""
    if not isinstance(legend, dict):
        return legend, {}
    nominal: dict[Any, Any] = {}
    spreads: dict[str, dict[str, Distribution]] = {}
    for code, entry in legend.items():
        if not isinstance(entry, dict):
            nominal[code] = entry
            continue
        item = dict(entry)
        for key in ("mu", "k_s"):
            value = entry.get(key)
            if isinstance(value, (dict, list, tuple)):
                d = Distribution.of(f"legend[{code}].{key}", value)
                item[key] = d.mean
                spreads.setdefault(str(code), {})[key] = d
        nominal[code] = item
    return nominal, spreads


CLASSES_VARY = ("independently", "together")
"""How the legend classes' spreads vary (:attr:`Uncertainty.together`): each its own draw, or one draw for all."""


MODEL_INPUTS = ("idle_power_w", "efficiency", "resistance_ohm")
"""The electrical model's sampled inputs, in the order of :attr:`Uncertainty.model_correlation`."""


def _correlation_matrix(value: Any) -> tuple[tuple[float, ...], ...]:
    """``model_correlation`` checked: () or a symmetric 3 x 3 positive definite matrix of unit diagonal."""
    if value is None or (isinstance(value, tuple) and not value):
        return ()
    try:
        c = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise UncertaintyError(f"'model_correlation' must be a 3 x 3 matrix of numbers: {value!r}"[:300]) from None
    k = len(MODEL_INPUTS)
    if c.shape != (k, k) or not np.all(np.isfinite(c)):
        raise UncertaintyError(f"'model_correlation' must be a finite {k} x {k} matrix: {value!r}"[:300])
    if not np.allclose(c, c.T, atol=1e-12) or not np.allclose(np.diag(c), 1.0, atol=1e-12) or np.any(abs(c) > 1):
        raise UncertaintyError(
            f"'model_correlation' must be symmetric with unit diagonal, within [-1, 1]: {value!r}"[:300]
        )
    if np.linalg.eigvalsh(c).min() <= -1e-12:
        raise UncertaintyError(f"'model_correlation' must be positive semi-definite: {value!r}"[:300])
    return tuple(tuple(float(v) for v in row) for row in c)


def _copula(corr: tuple[tuple[float, ...], ...], u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The uniform draws ``u`` (3 x n: idle power, efficiency, resistance) made correlated by a Gaussian copula of
    ``corr`` (each row still uniform); unchanged without correlation (the same bits)."""
    if not corr or np.array_equal(np.array(corr), np.eye(len(corr))):
        return u[0], u[1], u[2]
    c = np.array(corr)
    try:  # lower triangular: the idle power keeps its own draw, the efficiency leans on it, ...
        root = np.linalg.cholesky(c)
    except np.linalg.LinAlgError:  # semi-definite (a perfect correlation): a symmetric square root
        w, v = np.linalg.eigh(c)
        root = v * np.sqrt(np.maximum(w, 0.0))
    z = np.array([[_NORMAL.inv_cdf(float(x)) for x in row] for row in u])
    zc = root @ z
    out = np.array([[_NORMAL.cdf(float(x)) for x in row] for row in zc])
    out = np.clip(out, 1e-12, 1 - 1e-12)
    return out[0], out[1], out[2]


def _spread(name: str, value: float) -> float:
    value = _finite(name, value)
    if value < 0:
        raise UncertaintyError(f"'{name}' must be >= 0: {value!r}")
    return value


NO_UNCERTAINTY = Uncertainty()
"""One sample, nothing uncertain: the nominal answer."""


# ---- the samples ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Draws:
    """N samples of every input: the surfaces (None: the query's), the electrical models (None: the query's) and
    the capacity factors (1: the nominal battery)."""

    surfaces: tuple[Surface | tuple[Surface, ...] | None, ...]
    electrical: tuple[ElectricalModel | None, ...]
    capacity: np.ndarray


def draw(unc: Uncertainty, query: Query, terrain: Terrain | None = None, surfaces: Sequence[Surface] = ()) -> Draws:
    """The samples of ``unc`` around ``query``'s nominal values: one Generator from the seed, one column of
    uniform draws per input in a fixed order (mu, k_s, capacity, idle power, efficiency), drawn whether the input
    is uncertain or not (common random numbers), then, for ``classes``, two more per class (one pair shared by all
    when they vary together). Distributions are checked against the table's grid first. With ``classes`` a sample's
    surface is the tuple of the graph's ``surfaces`` (its surface classes, from ``terrain``'s legend) with each
    uncertain class's drawn; with ``layer_mu_sd`` or ``layer_ks_rel_sd`` the tuple of every one of them shifted
    (mu) and scaled (k_s) by the sample's draws of columns 0 and 1."""
    n = int(unc.samples)
    rng = np.random.default_rng(unc.seed)
    u = rng.random((6, n))
    u = np.clip(u, 1e-12, 1 - 1e-12)
    if unc.classes:
        per_sample = _class_surfaces(unc, query, terrain, tuple(surfaces), rng)
        cap, models = _capacity_and_models(unc, query, u)
        return Draws(per_sample, models, cap)
    if unc.layer_mu_sd or unc.layer_ks_rel_sd:
        cap, models = _capacity_and_models(unc, query, u)
        return Draws(_layer_surfaces(unc, query, tuple(surfaces), u), models, cap)
    mu_d, ks_d = _surface_distributions(unc, query)
    one: list[Surface | None] = [None] * n
    if mu_d is not None or ks_d is not None:
        assert query.surface is not None
        mus = mu_d.quantile(u[0]) if mu_d is not None else np.full(n, query.surface.mu)
        kss = ks_d.quantile(u[1]) if ks_d is not None else np.full(n, query.surface.k_s)
        one = [_surface(float(m), float(k)) for m, k in zip(mus, kss, strict=True)]
    cap, models = _capacity_and_models(unc, query, u)
    return Draws(tuple(one), models, cap)


def _capacity_and_models(unc: Uncertainty, query: Query, u: np.ndarray):
    """The capacity factors and electrical models of :func:`draw`, from its columns 2 to 4."""
    n = u.shape[1]
    cap = np.ones(n)
    if unc.capacity_rel_sd > 0:
        cap = Distribution.normal("capacity", 1.0, unc.capacity_rel_sd, 1 - 3 * unc.capacity_rel_sd).quantile(u[2])
        cap = np.minimum(cap, 1 + 3 * unc.capacity_rel_sd)
    models: list[ElectricalModel | None] = [None] * n
    if unc.idle_power_w is not None or unc.efficiency is not None or unc.resistance_ohm is not None:
        models = _models(unc, query.electrical, *_copula(unc.model_correlation, u[3:6]))
    return cap, tuple(models)


def _class_surfaces(
    unc: Uncertainty, query: Query, terrain: Terrain | None, surfaces: tuple[Surface, ...], rng
) -> tuple[tuple[Surface, ...], ...]:
    """Each sample's surface classes: the graph's ``surfaces`` with every uncertain legend class's drawn (the class
    found by its nominal mu and k_s; two classes of one surface cannot vary apart)."""
    n = int(unc.samples)
    legend = getattr(terrain, "legend", None)
    if query.surface is not None or not legend or not surfaces:
        raise UncertaintyError(
            "'classes' spreads the terrain's legend: give a terrain with 'classes' and 'legend' and no single 'surface'"
        )
    k = len(unc.classes)
    extra = np.clip(rng.random((2 * k, n)), 1e-12, 1 - 1e-12)
    table: CotTable | None = query.table
    lo_mu, hi_mu = (float(table.mus[0]), float(table.mus[-1])) if table is not None else (1e-9, math.inf)
    lo_ks, hi_ks = (float(table.kss[0]), float(table.kss[-1])) if table is not None else (1e-9, math.inf)
    index = {(s.mu, s.k_s): j for j, s in enumerate(surfaces)}
    columns: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    for c, (code, mu_d, ks_d) in enumerate(unc.classes):
        if code not in legend:
            raise UncertaintyError(f"'classes[{code}]': the terrain's legend has no class {code}: {sorted(legend)}")
        entry = legend[code]
        j = index.get((float(entry["mu"]), float(entry["k_s"])))
        if j is None:
            raise UncertaintyError(f"'classes[{code}]': class {code} is on no passable cell")
        if j in columns:
            raise UncertaintyError(
                f"'classes[{code}]': another uncertain class has the same surface (mu {entry['mu']}, k_s "
                f"{entry['k_s']}): one surface class cannot vary two ways"
            )
        row = 0 if unc.together else 2 * c
        mus = np.full(n, float(entry["mu"]))
        kss = np.full(n, float(entry["k_s"]))
        if mu_d is not None:
            mus = mu_d.within(f"classes[{code}].mu", lo_mu, hi_mu, "the COT table's mu axis").quantile(extra[row])
        if ks_d is not None:
            ks_d = ks_d.within(f"classes[{code}].k_s", lo_ks, hi_ks, "the COT table's k_s axis [N/m]")
            kss = ks_d.quantile(extra[row + 1])
        columns[j] = (mus, kss)
    out = []
    for i in range(n):
        sample = list(surfaces)
        for j, (mus, kss) in columns.items():
            sample[j] = _surface(float(mus[i]), float(kss[i]))
        out.append(tuple(sample))
    return tuple(out)


def _layer_surfaces(unc: Uncertainty, query: Query, surfaces: tuple[Surface, ...], u: np.ndarray):
    """Each sample's surfaces when the terrain's own vary (:attr:`Uncertainty.layer_mu_sd`, ``layer_ks_rel_sd``):
    every surface of the graph with the sample's one mu shift (draw column 0) and one k_s factor (column 1), cut
    to the table's axes."""
    if query.surface is not None or not surfaces:
        raise UncertaintyError(
            "'layer_mu_sd' and 'layer_ks_rel_sd' shift the terrain's own surfaces: give no single 'surface' (with "
            "one, 'mu' and 'k_s' spread it)"
        )
    sd, rel = unc.layer_mu_sd, unc.layer_ks_rel_sd
    shift = Distribution.normal("layer_mu_sd", 0.0, sd, -3 * sd, 3 * sd).quantile(u[0])
    factor = Distribution.normal("layer_ks_rel_sd", 1.0, rel, 1 - 3 * rel, 1 + 3 * rel).quantile(u[1])
    table: CotTable | None = query.table
    lo_mu, hi_mu = (float(table.mus[0]), float(table.mus[-1])) if table is not None else (1e-9, math.inf)
    lo_ks, hi_ks = (float(table.kss[0]), float(table.kss[-1])) if table is not None else (1e-9, math.inf)
    return tuple(
        tuple(
            _surface(
                float(np.clip(s.mu + shift[i], lo_mu, hi_mu)) if sd else s.mu,
                float(np.clip(s.k_s * factor[i], lo_ks, hi_ks)) if rel else s.k_s,
            )
            for s in surfaces
        )
        for i in range(shift.size)
    )


def _surface(mu: float, k_s: float) -> Surface:
    try:
        return Surface(mu=mu, k_s=k_s)
    except HexcotError as exc:
        raise UncertaintyError(str(exc)) from None


def _surface_distributions(unc: Uncertainty, query: Query) -> tuple[Distribution | None, Distribution | None]:
    if unc.mu is None and unc.k_s is None:
        return None, None
    if query.surface is None:
        raise UncertaintyError(
            "an uncertain 'mu' or 'k_s' is for one surface on every cell: give the query a 'surface' (the terrain's "
            "own surfaces take 'layer_mu_sd' and 'layer_ks_rel_sd', or per legend class 'classes')"
        )
    table: CotTable | None = query.table
    mu, ks = unc.mu, unc.k_s
    if table is not None:
        if mu is not None:
            mu = mu.within("mu", float(table.mus[0]), float(table.mus[-1]), "the COT table's mu axis")
        if ks is not None:
            ks = ks.within("k_s", float(table.kss[0]), float(table.kss[-1]), "the COT table's k_s axis [N/m]")
    else:
        if mu is not None:
            mu = mu.within("mu", 1e-9, math.inf, "a friction coefficient's range")
        if ks is not None:
            ks = ks.within("k_s", 1e-9, math.inf, "a stiffness's range [N/m]")
    return mu, ks


def _models(unc: Uncertainty, model: ElectricalModel | None, u_idle, u_eff, u_res) -> list[ElectricalModel | None]:
    base = model if model is not None else ElectricalModel(provenance=(("idle_power_w", "sampled"),))
    idle = eff = res = None
    if unc.idle_power_w is not None:
        idle = unc.idle_power_w.within("idle_power_w", 0.0, math.inf, "the idle power's range [W]").quantile(u_idle)
    if unc.efficiency is not None:
        eff = unc.efficiency.within("efficiency", 1e-6, 1.0, "an efficiency's range").quantile(u_eff)
    if unc.resistance_ohm is not None:
        if base.motor is None:
            raise UncertaintyError("'resistance_ohm' is a DC motor's: the robot's electrical model has no 'motor'")
        res = unc.resistance_ohm.within("resistance_ohm", 0.0, math.inf, "a resistance's range [ohm]").quantile(u_res)
    out: list[ElectricalModel | None] = []
    for i in range(len(u_idle)):
        m = base
        try:
            if idle is not None:
                m = replace(m, idle_power_w=float(idle[i]))
            if eff is not None:
                if m.motor is not None:
                    m = replace(m, motor=replace(m.motor, gearbox_efficiency=float(eff[i])))
                else:
                    m = replace(m, efficiency=float(eff[i]))
            if res is not None:
                assert m.motor is not None
                m = replace(m, motor=replace(m.motor, resistance_ohm=float(res[i])))
        except HexcotError as exc:
            raise UncertaintyError(str(exc)) from None
        out.append(m)
    return out


# ---- one graph per sample, the terrain's parts shared ----------------------------------------------------------------


class SampleGraphs:
    """Makes each sample's graph: the query's graph with the sample's surface and electrical model. The terrain's
    parts (surface classes, neighbour table, gradients, clear cells) and the table's edge cost are made once; a
    custom ``edge_cost`` falls back to :func:`~hexcot.planner.graph.prepare_query` per sample."""

    def __init__(self, terrain: Terrain, query: Query, nominal: GridGraph):
        self.terrain = terrain
        self.query = query
        self.nominal = nominal
        self.shared = query.edge_cost is None

    def graph(self, surface: Surface | tuple[Surface, ...] | None, electrical: ElectricalModel | None) -> GridGraph:
        """The graph of one sample (the nominal graph itself when neither input is sampled): ``surface`` the one
        surface, or a tuple of the graph's surface classes (a legend's classes sampled)."""
        if surface is None and electrical is None:
            return self.nominal
        q = self.query
        changes: dict[str, Any] = {}
        if surface is not None and not isinstance(surface, tuple):
            changes["surface"] = surface
        if electrical is not None:
            changes["electrical"] = electrical
        q = replace(q, **changes)
        if not self.shared:
            if isinstance(surface, tuple):
                raise UncertaintyError(
                    "sampling the terrain's own surfaces ('classes', 'layer_mu_sd', 'layer_ks_rel_sd') needs the COT "
                    "table's cost, not a custom 'edge_cost'"
                )
            from .graph import prepare_query

            return prepare_query(self.terrain, q)
        g = self.nominal
        edge_cost = g.edge_cost
        assert isinstance(edge_cost, TableEdgeCost)
        surfaces = g.surfaces if surface is None else surface if isinstance(surface, tuple) else (surface,)
        curves = _sample(edge_cost, list(surfaces), edge_cost.max_grade, q.regen)
        if q.electrical is not None:
            curves = battery_curves(curves, edge_cost, q.electrical, q.robot)
        return _assemble(
            self.terrain, q.robot, g.nbr, g.classes, tuple(surfaces), curves, q.objective, q.time_cost_w, g.clear,
            edge_cost, g.grad, None, q,
        )  # fmt: skip


def _nominal_graph(terrain: Terrain, query: Query) -> GridGraph:
    """The query's graph, made as :func:`prepare_query` makes it (the same numbers)."""
    from .graph import prepare_query

    return prepare_query(terrain, query)


def _run(fn: Callable[[int], Any], n: int, workers: int | None) -> Iterable[Any]:
    workers = min(n, workers or os.cpu_count() or 1)
    if workers <= 1:
        return map(fn, range(n))
    pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="hexcot-mc")
    return _drain(pool, fn, n, workers)


def _drain(pool: ThreadPoolExecutor, fn, n: int, workers: int):
    """Results in order, at most 2 x workers samples in flight (the maps kept, not N graphs)."""
    with pool:
        futures: list[Future] = []
        nxt = 0
        for _ in range(n):
            while nxt < n and len(futures) < 2 * workers:
                futures.append(pool.submit(fn, nxt))
                nxt += 1
            yield futures.pop(0).result()


def standard_error(p: np.ndarray | float, n: int) -> np.ndarray | float:
    """The Monte Carlo standard error of a probability estimated from ``n`` samples: sqrt(p (1 - p) / n)."""
    return np.sqrt(np.asarray(p) * (1 - np.asarray(p)) / n)


# ---- ranges -------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class UncertainRange:
    """A range under uncertainty: the nominal :class:`~hexcot.planner.Range` (as without uncertainty, bit for bit)
    and, per cell, the fraction of the N samples in which the cell is reached within the sample's battery
    (``probability_reach``) and, out and back, reached and returned from (``probability_return``).
    """

    nominal: Range
    uncertainty: Uncertainty
    probability_reach: np.ndarray
    probability_return: np.ndarray | None
    levels: tuple[float, ...] = DEFAULT_LEVELS

    @property
    def samples(self) -> int:
        """N, the number of samples."""
        return int(self.uncertainty.samples)

    @property
    def probability(self) -> np.ndarray:
        """The probability the range is about: of returning (out and back) or of reaching (one way)."""
        if self.nominal.round_trip:
            assert self.probability_return is not None
            return self.probability_return
        return self.probability_reach

    def standard_error(self) -> np.ndarray:
        """Per cell, the standard error of :attr:`probability`: sqrt(p (1 - p) / N)."""
        return np.asarray(standard_error(self.probability, self.samples))

    def contour(self, level: float) -> np.ndarray:
        """The cells whose probability is >= ``level``."""
        return self.probability >= level

    def contours(self, terrain: Terrain) -> dict:
        """The contours at :attr:`levels` as GeoJSON polygons: {level: geometry}, with the areas."""
        from .geojson import _Coords, mask_polygons

        coords = _Coords(terrain)
        out = {}
        for level in self.levels:
            mask = self.contour(level)
            polygons = []
            for rings in mask_polygons(mask, terrain):
                out_rings = []
                for ring in rings:
                    u, v = coords.xy(ring[:, 0], ring[:, 1])
                    out_rings.append([[a, b] for a, b in zip(u, v, strict=True)])
                polygons.append(out_rings)
            geometry = {"type": "MultiPolygon", "coordinates": polygons}
            out[f"{level:g}"] = {
                "level": level,
                "area_m2": float(mask.sum()) * self.nominal.cell_area_m2,
                "cells": int(mask.sum()),
                "geometry": geometry,
            }
        return out

    def summary(self) -> dict:
        """The inputs, N and seed, the expected area [m^2] and the area at each level."""
        p = self.probability
        return {
            **self.uncertainty.to_dict(),
            "what": "probability of reaching and returning (out and back)"
            if self.nominal.round_trip
            else "probability of reaching",
            "expected_area_m2": float(p.sum()) * self.nominal.cell_area_m2,
            "levels": list(self.levels),
            "area_m2_at_level": {f"{lv:g}": float((p >= lv).sum()) * self.nominal.cell_area_m2 for lv in self.levels},
        }

    def to_dict(self, terrain: Terrain, *, raster: bool = False) -> dict:
        """The nominal range's JSON, with ``uncertainty`` (the inputs, the expected area), ``probability_contours``
        (GeoJSON per level) and ``standard_error`` (the largest per-cell one, and the formula)."""
        out = self.nominal.to_dict(raster=raster)
        out["uncertainty"] = self.summary()
        out["probability_contours"] = self.contours(terrain)
        se = self.standard_error()
        out["standard_error"] = {
            "probability_max": float(se.max()) if se.size else 0.0,
            "formula": "sqrt(p (1 - p) / N) per cell, N = samples",
        }
        return out


def uncertain_range(
    terrain: Terrain,
    start: Point,
    battery: Battery,
    uncertainty: Uncertainty,
    *,
    query: Query,
    round_trip: bool = False,
    levels: Sequence[float] = DEFAULT_LEVELS,
    max_settled: int = MAX_SETTLED,
    graph: GridGraph | None = None,
    executor: Executor | None = None,
) -> UncertainRange:
    """The range of ``battery`` from ``start`` under ``uncertainty``: the nominal range, and per cell the
    probability of reaching it (out and back: and returning) over N samples, each an exact search on the sample's
    own costs within the sample's battery. ``graph``: the query's prepared graph, when the caller has it (a
    service's cache); else it is prepared here. ``executor``: run the samples there instead of in local threads,
    e.g. a Dask cluster's (``Client.get_executor()``; :func:`hexcot.planner.study.study_executor`): the samples
    are split into one share per worker (:func:`_range_share`, the terrain, query and battery sent once with each
    share), each share returns its counts, and the maps are the same as on one machine, bit for bit."""
    if not isinstance(uncertainty, Uncertainty):
        raise UncertaintyError(f"'uncertainty' must be an Uncertainty: {uncertainty!r}"[:300])
    levels = _levels(levels)
    nominal_graph = _nominal_graph(terrain, query) if graph is None else graph
    draws = draw(uncertainty, query, terrain, nominal_graph.surfaces)
    nominal = range_on(nominal_graph, start, battery, round_trip=round_trip, max_settled=max_settled)
    graphs = SampleGraphs(terrain, query, nominal_graph)
    src = int(nominal.start[0]) * terrain.shape[1] + int(nominal.start[1])
    budget = battery.budget_j

    def one(i: int) -> tuple[np.ndarray, np.ndarray | None]:
        return _sample_reach(graphs, draws, i, battery, src, round_trip, max_settled)

    n = int(uncertainty.samples)
    reach_count = np.zeros(terrain.shape, dtype=np.int64)
    return_count = np.zeros(terrain.shape, dtype=np.int64) if round_trip else None
    if all(s is None for s in draws.surfaces) and all(m is None for m in draws.electrical):
        # only the battery varies: one search (two out and back) to the largest budget serves every sample, the
        # costs of the cells within each smaller budget being final in it
        g = nominal_graph.for_objective(nominal_graph.budget_objective)
        top = budget * float(draws.capacity.max())
        out = g.search(src, max_cost=top, max_settled=max_settled).cost
        back = g.search(src, max_cost=top, reverse=True, max_settled=max_settled).cost if round_trip else None
        for factor in draws.capacity:
            b = budget * float(factor)
            reach_count += out <= b
            if return_count is not None:
                assert back is not None
                return_count += (out + back) <= b
        samples: Iterable[tuple[np.ndarray, np.ndarray | None]] = ()
    elif executor is not None:
        shares = _shares(n, executor)
        futures = [
            executor.submit(
                _range_share, terrain, query, nominal.start, battery, uncertainty, round_trip, max_settled, idx
            )  # fmt: skip
            for idx in shares
        ]
        for f in futures:
            share_reach, share_return = f.result()
            reach_count += share_reach
            if return_count is not None:
                assert share_return is not None  # a round trip's shares count their way back
                return_count += share_return
        samples = ()
    else:
        samples = _run(one, n, uncertainty.workers)
    for reach, both in samples:
        reach_count += reach
        if return_count is not None:
            assert both is not None  # a round trip's samples carry their way back
            return_count += both
    p_reach = reach_count / n
    p_return = None if return_count is None else return_count / n
    for a in (p_reach, p_return):
        if a is not None:
            a.setflags(write=False)
    return UncertainRange(nominal, uncertainty, p_reach, p_return, levels)


def _shares(n: int, executor: Executor) -> list[np.ndarray]:
    """The sample indices 0..n-1 in one contiguous share per worker of ``executor`` (its ``_max_workers`` or a Dask
    client's workers, else 2), at most n shares."""
    workers = getattr(executor, "_max_workers", None)
    client = getattr(executor, "_client", None)
    if client is not None:
        try:
            workers = len(client.scheduler_info().get("workers", {}))
        except Exception:  # a client that cannot say: the default below
            workers = None
    k = max(1, min(n, int(workers or 2)))
    return [a for a in np.array_split(np.arange(n), k) if a.size]


def _range_share(
    terrain: Terrain, query: Query, start: Any, battery: Battery, uncertainty: Uncertainty, round_trip: bool,
    max_settled: int, indices: np.ndarray,
) -> tuple[np.ndarray, np.ndarray | None]:  # fmt: skip
    """The reach (and return) counts of the samples ``indices`` of :func:`uncertain_range`, computed where this
    runs (a cluster's worker): the draws are made again from the seed (the same samples), the query's graph is
    prepared once here, and each sample is searched exactly as in local threads."""
    nominal_graph = _nominal_graph(terrain, query)
    draws = draw(uncertainty, query, terrain, nominal_graph.surfaces)
    graphs = SampleGraphs(terrain, query, nominal_graph)
    src = int(start[0]) * terrain.shape[1] + int(start[1])
    reach = np.zeros(terrain.shape, dtype=np.int64)
    back_count = np.zeros(terrain.shape, dtype=np.int64) if round_trip else None
    for i in (int(j) for j in indices):
        got, both = _sample_reach(graphs, draws, i, battery, src, round_trip, max_settled)
        reach += got
        if back_count is not None:
            assert both is not None
            back_count += both
    return reach, back_count


def _sample_reach(
    graphs: SampleGraphs, draws: Draws, i: int, battery: Battery, src: int, round_trip: bool, max_settled: int
) -> tuple[np.ndarray, np.ndarray | None]:
    """Sample ``i`` of a range: the cells reached within its battery (and, out and back, reached and returned
    from), one exact search each way on its own graph."""
    g = graphs.graph(draws.surfaces[i], draws.electrical[i])
    if draws.electrical[i] is not None:
        check_battery(g, battery)  # a sampled drivetrain and a battery's own efficiency are one too many
    g = g.for_objective(g.budget_objective)
    b = battery.budget_j * float(draws.capacity[i])
    out = g.search(src, max_cost=b, max_settled=max_settled)
    reach = out.cost <= b
    if not round_trip:
        return reach, None
    back = g.search(src, max_cost=b, reverse=True, max_settled=max_settled)
    return reach, (out.cost + back.cost) <= b


def _check_confidence(confidence: Any, battery: Battery | None, why: str) -> None:
    """UncertaintyError unless ``confidence`` is None or a number in (0, 1] given with a battery."""
    if confidence is None:
        return
    c = _number("confidence", confidence)
    if not 0.0 < c <= 1.0:
        raise UncertaintyError(f"'confidence' must be in (0, 1]: {confidence!r}")
    if battery is None:
        raise UncertaintyError(f"'confidence' needs a battery ({why})")


def _levels(levels: Sequence[float]) -> tuple[float, ...]:
    out = []
    for i, lv in enumerate(levels):
        lv = _finite(f"levels[{i}]", lv)
        if not 0 < lv <= 1:
            raise UncertaintyError(f"'levels[{i}]' must be in (0, 1]: {lv!r}")
        out.append(lv)
    if not out:
        raise UncertaintyError("'levels' must list at least one probability: []")
    return tuple(out)


# ---- routes ---------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class EnergyQuantiles:
    """The distribution of a route's battery energy over the samples [J]: mean, p5, p50, p95 (order statistics,
    no interpolation; inf when a sample had no route), and their standard errors (the mean's sd / sqrt(N); the
    quantiles' from a seeded bootstrap)."""

    mean: float
    p5: float
    p50: float
    p95: float
    standard_error: dict

    def to_dict(self) -> dict:
        """As JSON (inf as null)."""
        return {
            "mean": _json(self.mean),
            "p5": _json(self.p5),
            "p50": _json(self.p50),
            "p95": _json(self.p95),
            "standard_error": {k: _json(v) for k, v in self.standard_error.items()},
        }


def _json(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _q(values: np.ndarray, p: float) -> float:
    return float(np.quantile(values, p, method="inverted_cdf"))


def energy_quantiles(values: np.ndarray, seed: int) -> EnergyQuantiles:
    """:class:`EnergyQuantiles` of ``values`` (bootstrap generator seeded from ``seed``)."""
    values = np.asarray(values, dtype=float)
    n = values.size
    same = bool(np.all(values == values[0]))
    mean = float(values[0]) if same else float(math.fsum(values) / n) if np.isfinite(values).all() else math.inf
    qs = {"p5": _q(values, 0.05), "p50": _q(values, 0.5), "p95": _q(values, 0.95)}
    se: dict[str, float] = {}
    if same:
        se = {"mean": 0.0, "p5": 0.0, "p50": 0.0, "p95": 0.0}
    else:
        se["mean"] = float(values.std(ddof=1) / math.sqrt(n)) if np.isfinite(values).all() else math.inf
        rng = np.random.default_rng([seed, 1])
        boot = values[rng.integers(0, n, size=(_BOOTSTRAP, n))]
        for key, p in (("p5", 0.05), ("p50", 0.5), ("p95", 0.95)):
            b = np.quantile(boot, p, axis=1, method="inverted_cdf")
            se[key] = float(b.std(ddof=1)) if np.isfinite(b).all() else math.inf
    return EnergyQuantiles(mean, qs["p5"], qs["p50"], qs["p95"], se)


@dataclass(frozen=True)
class _SampledEnergies:
    """What the Monte Carlo route and mission share: each sample's battery energy [J] of the thing asked
    (``energies``; inf where a sample cannot walk it), each sample's budget (``budgets``; None without a battery),
    and from them the quantiles and the probability that the battery covers it."""

    uncertainty: Uncertainty
    energies: np.ndarray
    budgets: np.ndarray | None

    @property
    def quantiles(self) -> EnergyQuantiles:
        """The energies' mean, p5, p50, p95 and their standard errors."""
        return energy_quantiles(self.energies, int(self.uncertainty.seed))

    @property
    def success_probability(self) -> float | None:
        """The fraction of samples whose battery covers it; None without a battery."""
        if self.budgets is None:
            return None
        return float(np.mean(self.energies <= self.budgets))

    def _with_fields(self, out: dict, uncertainty: dict) -> dict:
        """``out`` (the nominal result's JSON) with ``uncertainty``, ``energy_quantiles_j``,
        ``success_probability`` and ``standard_error``."""
        p = self.success_probability
        out["uncertainty"] = uncertainty
        out["energy_quantiles_j"] = self.quantiles.to_dict()
        out["success_probability"] = p
        out["standard_error"] = {
            "success_probability": None if p is None else float(standard_error(p, self.energies.size)),
            "formula": "sqrt(p (1 - p) / N), N = samples",
        }
        return out


@dataclass(frozen=True)
class RobustRoute:
    """The robust route (:func:`uncertain_route` with ``robust=True``): among the nominal route and every sample's
    own least-cost route (each out and back for a round trip), the one path that arrives within the battery on the
    most samples when the robot follows it whatever the ground turns out to be, each candidate priced exactly on
    every sample's edge costs; ties go to the lowest p95 battery energy, then to the nominal route. Without a
    battery the lowest p95 energy decides.

    ``route`` is that path on the nominal inputs (its profile, battery use and point of no return as
    :func:`~hexcot.planner.plan_route` reports them), ``back`` its way back (round trip), ``energies`` its battery
    energy [J] on each sample (there and back; inf where a sample cannot walk it), ``source`` where it came from
    ("nominal" or "sample <i>", 0-based), ``candidates`` the distinct paths compared, and ``nominal_energies`` the
    nominal route followed on every sample, for comparison."""

    route: Route
    back: Route | None
    energies: np.ndarray
    budgets: np.ndarray | None
    source: str
    candidates: int
    nominal_energies: np.ndarray

    @property
    def success_probability(self) -> float | None:
        """The share of samples whose battery covers this path (there and back); None without a battery."""
        return None if self.budgets is None else float(np.mean(self.energies <= self.budgets))

    @property
    def nominal_success_probability(self) -> float | None:
        """The same for the nominal route followed on every sample; None without a battery."""
        return None if self.budgets is None else float(np.mean(self.nominal_energies <= self.budgets))

    def to_dict(self, seed: int, nominal: Route) -> dict:
        """JSON: where the path came from, the candidates, its energy quantiles and success probability on the
        samples with standard errors, and the nominal route's (its energy on the nominal inputs, its success
        followed on every sample). The route itself is the report's (:meth:`UncertainRoute.to_dict`)."""
        n = self.energies.size
        p, q = self.success_probability, self.nominal_success_probability
        return {
            "source": self.source,
            "candidates": self.candidates,
            "success_probability": p,
            "energy_quantiles_j": energy_quantiles(self.energies, seed).to_dict(),
            "nominal_energy_j": nominal.energy_j,
            "nominal_battery_j": nominal.battery_j,
            "nominal_success_probability": q,
            "standard_error": {
                "success_probability": None if p is None else float(standard_error(p, n)),
                "nominal_success_probability": None if q is None else float(standard_error(q, n)),
                "formula": "sqrt(p (1 - p) / N), N = samples",
            },
        }


@dataclass(frozen=True)
class NoReturn:
    """The point of no return at a confidence (:func:`uncertain_route` with ``confidence``): per vertex of the
    route followed, the share of samples on which the robot, having walked there on the sample's costs, can still
    get back to the start on what the sample's battery has left (its least-cost way back on those costs), and the
    last vertex where that share is at least ``confidence`` (None: not even the start)."""

    confidence: float
    probability: np.ndarray
    index: int | None

    def to_dict(self, route: Route) -> dict:
        """JSON: the confidence, the point of no return (a vertex, as the battery report's), the probability at
        each vertex and its standard errors' largest value."""
        n = self.probability.size
        vertex = None
        if self.index is not None:
            i = self.index
            vertex = {
                "index": i, "x": float(route.xy[i, 0]), "y": float(route.xy[i, 1]), "row": int(route.cells[i, 0]),
                "col": int(route.cells[i, 1]), "distance_m": float(route.cum_distance_m[i]),
            }  # fmt: skip
        return {
            "confidence": self.confidence,
            "point_of_no_return": vertex,
            "return_probability": [float(p) for p in self.probability],
            "vertices": n,
        }


@dataclass(frozen=True)
class UncertainRoute(_SampledEnergies):
    """A route under uncertainty: the nominal :class:`~hexcot.planner.Route` (as without uncertainty), each
    sample's least-cost route's battery energy [J] (``energies``; inf where a sample had none; out and back:
    there and back), the sample's budget (``budgets``), and from them the quantiles and the probability that the
    battery covers it (and the way back, out and back); ``robust`` the :class:`RobustRoute` when asked for."""

    nominal: Route
    round_trip: bool = False
    robust: RobustRoute | None = None
    no_return: NoReturn | None = None

    @property
    def route(self) -> Route:
        """The route to follow: the robust one when asked for, else the nominal one."""
        return self.nominal if self.robust is None else self.robust.route

    def to_dict(self, *, profile: bool = True) -> dict:
        """:attr:`route`'s JSON (the robust route's when asked for) with ``uncertainty``, ``energy_quantiles_j`` and
        ``success_probability`` (each sample's own least-cost route), ``standard_error``, and ``robust`` (null
        unless asked for: :meth:`RobustRoute.to_dict`, with the nominal route's figures)."""
        unc = {**self.uncertainty.to_dict(), "round_trip": self.round_trip, "robust": self.robust is not None}
        if self.no_return is not None:
            unc["confidence"] = self.no_return.confidence
        out = self._with_fields(self.route.to_dict(profile=profile), unc)
        out["robust"] = None if self.robust is None else self.robust.to_dict(int(self.uncertainty.seed), self.nominal)
        out["no_return"] = None if self.no_return is None else self.no_return.to_dict(self.route)
        return out


def uncertain_route(
    terrain: Terrain,
    start: Point,
    goal: Point,
    uncertainty: Uncertainty,
    *,
    query: Query,
    battery: Battery | None = None,
    round_trip: bool = False,
    robust: bool = False,
    confidence: float | None = None,
    max_settled: int = MAX_SETTLED,
    graph: GridGraph | None = None,
) -> UncertainRoute:
    """The route from ``start`` to ``goal`` under ``uncertainty``: the nominal route (as :func:`plan_route`),
    and over N samples the battery energy of each sample's own least-cost route (``round_trip``: plus its
    least-cost way back), and the probability that the sample's battery covers it. ``robust``: also the
    :class:`RobustRoute`, a second pass over the samples pricing every candidate path on each (each sample's graph
    is made twice; the searches are not repeated). ``confidence`` (in (0, 1], with a battery): also the
    :class:`NoReturn` of the route followed (the robust one if asked for), one more pass with one way-back search
    per sample. ``graph``: as for :func:`uncertain_range`."""
    if not isinstance(uncertainty, Uncertainty):
        raise UncertaintyError(f"'uncertainty' must be an Uncertainty: {uncertainty!r}"[:300])
    _check_confidence(confidence, battery, "the point of no return is the battery's")
    nominal_graph = _nominal_graph(terrain, query) if graph is None else graph
    draws = draw(uncertainty, query, terrain, nominal_graph.surfaces)
    nominal = route_on(nominal_graph, start, goal, battery=battery, max_settled=max_settled)
    graphs = SampleGraphs(terrain, query, nominal_graph)

    def one(i: int) -> tuple[float, tuple[np.ndarray, ...]]:
        g = graphs.graph(draws.surfaces[i], draws.electrical[i])
        try:
            out = route_on(g, start, goal, max_settled=max_settled)
            e = out.battery_j
            paths: tuple[np.ndarray, ...] = (out.cells,)
            if round_trip:
                back = route_on(g, goal, start, max_settled=max_settled)
                e, paths = e + back.battery_j, (out.cells, back.cells)
        except NoRouteError:
            return math.inf, ()
        return float(e), paths if robust else ()

    results = list(_run(one, int(uncertainty.samples), uncertainty.workers))
    energies = np.array([e for e, _ in results], dtype=float)
    energies.setflags(write=False)
    budgets = None if battery is None else battery.budget_j * draws.capacity
    choice = None
    if robust:
        choice = _robust(nominal_graph, graphs, draws, nominal, [p for _, p in results], budgets, battery, round_trip,
                         uncertainty, max_settled, goal, start)  # fmt: skip
    no_return = None
    if confidence is not None and budgets is not None:
        followed = nominal if choice is None else choice.route
        no_return = _no_return(followed, graphs, draws, budgets, uncertainty, float(confidence), max_settled)
    return UncertainRoute(
        uncertainty, energies, budgets, nominal=nominal, round_trip=round_trip, robust=choice, no_return=no_return
    )


def _no_return(route: Route, graphs, draws, budgets, uncertainty, confidence: float, max_settled: int) -> NoReturn:
    """:class:`NoReturn` of ``route``: on each sample's graph, the battery energy walked to each vertex plus the
    least-cost way back from it (a reverse search from the start within the sample's budget) against the budget."""
    cells = route.cells

    def one(i: int) -> np.ndarray:
        g = graphs.graph(draws.surfaces[i], draws.electrical[i])
        walked = np.concatenate([[0.0], np.cumsum(g.segment_battery(cells))]) if len(cells) > 1 else np.zeros(1)
        src = int(cells[0, 0]) * g.shape[1] + int(cells[0, 1])
        back = g.for_objective(g.budget_objective).search(
            src, reverse=True, max_cost=float(budgets[i]), max_settled=max_settled
        )
        with np.errstate(invalid="ignore"):
            return (walked + back.cost[cells[:, 0], cells[:, 1]]) <= budgets[i]

    ok = np.vstack(list(_run(one, int(uncertainty.samples), uncertainty.workers)))
    probability = ok.mean(axis=0)
    probability.setflags(write=False)
    good = np.flatnonzero(probability >= confidence)
    return NoReturn(confidence, probability, int(good[-1]) if good.size else None)


def _robust(nominal_graph, graphs, draws, nominal, sample_paths, budgets, battery, round_trip, uncertainty,
            max_settled, goal, start) -> RobustRoute:  # fmt: skip
    """:class:`RobustRoute` from the candidates: the nominal route (and its least-cost way back) first, then each
    sample's paths in sample order, duplicates dropped."""
    first: tuple[np.ndarray, ...] = (nominal.cells,)
    if round_trip:
        first += (route_on(nominal_graph, goal, start, max_settled=max_settled).cells,)
    candidates: list[tuple[np.ndarray, ...]] = []
    sources: list[str] = []
    seen: set[tuple[bytes, ...]] = set()
    for name, paths in [("nominal", first)] + [(f"sample {i}", p) for i, p in enumerate(sample_paths)]:
        key = tuple(np.ascontiguousarray(c).tobytes() for c in paths)
        if paths and key not in seen:
            seen.add(key)
            candidates.append(paths)
            sources.append(name)

    def price(i: int) -> np.ndarray:
        g = graphs.graph(draws.surfaces[i], draws.electrical[i])
        out = np.empty(len(candidates))
        for c, paths in enumerate(candidates):
            total = sum(float(np.sum(g.segment_battery(cells))) for cells in paths if len(cells) > 1)
            out[c] = total if math.isfinite(total) else math.inf
        return out

    table = np.column_stack(list(_run(price, int(uncertainty.samples), uncertainty.workers)))  # candidates x N
    p95 = np.array([_q(row, 0.95) for row in table])
    if budgets is None:
        best = int(np.argmin(p95))  # argmin: the first of equals, the nominal route before the samples'
    else:
        success = np.mean(table <= budgets[None, :], axis=1)
        order = np.lexsort((np.arange(len(candidates)), p95, -success))
        best = int(order[0])
    paths = candidates[best]
    route = nominal
    if best != 0:
        src = int(paths[0][0, 0]) * nominal_graph.shape[1] + int(paths[0][0, 1])
        back_cost = None if battery is None else way_back_cost(nominal_graph, src, battery, max_settled)
        route = build_route(nominal_graph, paths[0], battery=battery, back_cost=back_cost)
    back = build_route(nominal_graph, paths[1]) if round_trip else None
    energies, nominal_energies = table[best].copy(), table[0].copy()
    for a in (energies, nominal_energies):
        a.setflags(write=False)
    return RobustRoute(route, back, energies, budgets, sources[best], len(candidates), nominal_energies)


@dataclass(frozen=True)
class UncertainMission(_SampledEnergies):
    """A mission under uncertainty: the nominal :class:`~hexcot.planner.mission.Mission` (planned as without
    uncertainty: its order and dropped waypoints), the battery energy [J] its planned legs (the same cells) cost
    under each sample's inputs (``energies``; inf where a sample cannot walk one of them), each sample's budget,
    and from them the quantiles and the probability that the planned tour completes."""

    nominal: Mission
    confidence: float | None = None

    def to_dict(self, *, profile: bool = False) -> dict:
        """The nominal mission's JSON with ``uncertainty`` (and the ``confidence`` its waypoints were dropped for),
        ``energy_quantiles_j``, ``success_probability`` and ``standard_error``."""
        unc = self.uncertainty.to_dict()
        if self.confidence is not None:
            unc["confidence"] = self.confidence
        return self._with_fields(self.nominal.to_dict(profile=profile), unc)


def uncertain_mission(
    terrain: Terrain,
    start: Point,
    waypoints: Sequence[Point],
    uncertainty: Uncertainty,
    *,
    query: Query,
    battery: Battery | None = None,
    graph: GridGraph | None = None,
    confidence: float | None = None,
    **mission: Any,
) -> UncertainMission:
    """The mission of :func:`~hexcot.planner.mission.plan_mission` (``mission``: its keywords, e.g.
    ``return_to_start``, ``end``, ``order``, ``priorities``) planned on the nominal inputs, and over N samples the
    battery energy of that planned tour, each leg's cells priced exactly on the sample's edge costs: the
    probability that the tour completes is the share of samples whose battery (capacity sampled too) covers it.
    ``confidence`` (in (0, 1], with a battery): while the planned tour completes on fewer than that share of the
    samples, drop the waypoint whose leaving out raises the share most (ties: the lowest priority, then the first),
    each candidate tour priced on every sample along the nominal graph's least-cost paths between its points;
    the dropped ones are reported with the share that dropped them. ``graph``: as for :func:`uncertain_range`."""
    if not isinstance(uncertainty, Uncertainty):
        raise UncertaintyError(f"'uncertainty' must be an Uncertainty: {uncertainty!r}"[:300])
    _check_confidence(confidence, battery, "the tour must fit it on that share of the samples")
    nominal_graph = _nominal_graph(terrain, query) if graph is None else graph
    draws = draw(uncertainty, query, terrain, nominal_graph.surfaces)
    nominal = plan_mission(nominal_graph, start, waypoints, battery=battery, **mission)
    graphs = SampleGraphs(terrain, query, nominal_graph)
    budgets = None if battery is None else battery.budget_j * draws.capacity
    if confidence is not None and budgets is not None:
        left_out = _confident_drops(nominal, nominal_graph, graphs, draws, budgets, uncertainty, float(confidence),
                                    mission.get("priorities"))  # fmt: skip
        if left_out:
            nominal = plan_mission(nominal_graph, start, waypoints, battery=battery, left_out=left_out, **mission)
    paths = [leg.cells for leg in nominal.legs if len(leg.cells) > 1]

    def one(i: int) -> float:
        g = graphs.graph(draws.surfaces[i], draws.electrical[i])
        total = float(sum(float(np.sum(g.segment_battery(cells))) for cells in paths))
        return total if math.isfinite(total) else math.inf

    energies = np.fromiter(_run(one, int(uncertainty.samples), uncertainty.workers), dtype=float)
    energies.setflags(write=False)
    return UncertainMission(uncertainty, energies, budgets, nominal=nominal, confidence=confidence)


def _confident_drops(nominal: Mission, graph: GridGraph, graphs, draws, budgets, uncertainty, confidence: float,
                     priorities) -> dict[int, str]:  # fmt: skip
    """The waypoints to leave out (the nominal plan's drops and the new ones) so that the planned tour completes on
    at least ``confidence`` of the samples (greedy, see :func:`uncertain_mission`), each with why; {} if the
    nominal plan already does."""
    from .mission import _order_without

    n = len(nominal.waypoints)
    pts = [nominal.start, *nominal.waypoints] + ([nominal.end] if nominal.end is not None else [])
    nodes = [graph.node_of(c, "point")[1] for c in pts]
    m = len(nodes)
    paths: dict[tuple[int, int], np.ndarray] = {}
    for a in range(m - 1 if nominal.end is not None else m):  # nothing starts at the end
        res = graph.search(nodes[a], stops=[q for q in nodes if q != nodes[a]])
        for b in range(m):
            if b != a and math.isfinite(res.cost.flat[nodes[b]]):
                paths[(a, b)] = graph.path(res, nodes[b])

    def one(i: int) -> np.ndarray:  # every pair's path priced on sample i
        g = graphs.graph(draws.surfaces[i], draws.electrical[i])
        e = np.full((m, m), math.inf)
        np.fill_diagonal(e, 0.0)
        for (a, b), cells in paths.items():
            total = float(np.sum(g.segment_battery(cells))) if len(cells) > 1 else 0.0
            e[a, b] = total if math.isfinite(total) else math.inf
        return e

    priced = np.stack(list(_run(one, int(uncertainty.samples), uncertainty.workers)))  # N x m x m
    close = "start" if nominal.return_to_start else ("end" if nominal.end is not None else "open")
    order = "given" if nominal.order_method == "given" else "best"
    prio = np.ones(n) if priorities is None else np.asarray(priorities, dtype=float)
    battery = nominal.battery

    def share(out: dict[int, str]) -> float:
        seq, _ = _order_without(nominal.cost_matrix, nominal.energy_matrix, out, n, close, order, battery,
                                nominal.end is not None)  # fmt: skip
        stops = [0, *(i + 1 for i in seq)] + ([m - 1] if nominal.end is not None else ([0] if close == "start" else []))
        tour = np.zeros(priced.shape[0])
        for a, b in zip(stops[:-1], stops[1:], strict=True):
            tour = tour + priced[:, a, b]
        return float(np.mean(tour <= budgets))

    out = {d.index: d.reason for d in nominal.dropped}
    p = share(out)
    left: dict[int, str] = {}
    while p < confidence and len(out) < n:
        best = None
        for w in range(n):
            if w in out:
                continue
            q = share({**out, w: ""})
            key = (q, -prio[w], -w)
            if best is None or key > best[0]:
                best = (key, w, q)
        assert best is not None
        _, w, q = best
        why = (f"at confidence {confidence:g} the battery covers the tour with it on {p:.3g} of the samples; "
               f"without it on {q:.3g}")  # fmt: skip
        out[w] = why
        left[w] = why
        p = q
    return out if left else {}  # the nominal plan's own drops kept, with their reasons


__all__ += [
    "Draws",
    "NoReturn",
    "RobustRoute",
    "SampleGraphs",
    "UncertainMission",
    "draw",
    "energy_quantiles",
    "standard_error",
    "uncertain_mission",
]
