"""What the commands print: the readable summaries, and JSON (strict: non-finite numbers become null)."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from hexcot.costmodel.util import jsonable

if TYPE_CHECKING:
    from hexcot.costmodel.energy import SteadyState
    from hexcot.costmodel.params import RobotParams, Surface
    from hexcot.planner import Range, Route, Terrain


def print_json(obj: Any) -> None:
    """Print ``obj`` as one strict JSON object (:func:`~hexcot.costmodel.util.jsonable`: NaN and infinity as null)."""
    print(json.dumps(jsonable(obj), indent=2, allow_nan=False))


def fmt(value: float, spec: str, missing: str = "inf") -> str:
    """``format(value, spec)``, or ``missing`` for a NaN or an infinity."""
    return format(value, spec) if math.isfinite(value) else missing


def quantity(value: float, unit: str) -> str:
    """A readable quantity, 4 significant figures, in a larger unit when large: J -> kJ/MJ, m -> km,
    m^2 -> km^2, s -> min/h."""
    if not math.isfinite(value):
        return f"{value} {unit}"
    larger = {
        "J": ((1e6, 1e6, "MJ"), (1e3, 1e3, "kJ")),
        "m": ((1e3, 1e3, "km"),),
        "m^2": ((1e6, 1e6, "km^2"),),
        "s": ((3600.0, 3600.0, "h"), (120.0, 60.0, "min")),
    }[unit]
    for above, per, name in larger:
        if abs(value) >= above:
            return f"{value / per:.4g} {name}"
    return f"{value:.4g} {unit}"


def xy(x: float, y: float) -> str:
    """Map coordinates [m]."""
    return f"({x:.8g}, {y:.8g}) m"


def print_written(written: Mapping[str, str]) -> None:
    """One 'wrote PATH' line per output file."""
    for path in written.values():
        print(f"wrote {path}")


# ---- model commands ----------------------------------------------------------------------------------------------


SHARE_FLOOR = 1e-3
"""The input work is the base of the energy shares while it is more than this fraction of the cycle's energy
terms (their absolute sum); below, on a descent, the energy gravity releases is (the input work then ~0 or < 0)."""


def energy_shares(r: SteadyState) -> tuple[dict[str, float], str | None]:
    """The shares of a steady cycle's energy terms, and their base: ``"input"`` (the input work, as
    :attr:`SteadyState.fractions`: sliding, gravity, elastic and kinetic add up to 1), ``"gravity"`` (downhill,
    when the input work is ~0 or negative: the energy gravity releases, which the sliding, elastic and kinetic
    terms and the legs' braking, -input_j, share out) or None (neither is positive: every share NaN)."""
    terms = (r.sliding_j, r.gravity_j, r.elastic_j, r.kinetic_j)
    if r.input_j > SHARE_FLOOR * sum(abs(t) for t in terms):
        return r.fractions, "input"
    released = -r.gravity_j
    if released > 0:
        base = {"sliding": r.sliding_j, "elastic": r.elastic_j, "kinetic": r.kinetic_j, "braking": -r.input_j}
        return {"gravity": -1.0, **{k: v / released for k, v in base.items()}}, "gravity"
    return {k: math.nan for k in ("sliding", "gravity", "elastic", "kinetic", "braking")}, None


def print_sim(r: SteadyState, robot: RobotParams, surface: Surface) -> None:
    """``hexcot sim``: the steady state and the energy breakdown of its cycle (:func:`energy_shares`)."""
    on_fall_line = r.course in (0.0, math.pi) or r.incline == 0.0
    where = (
        f"slope {r.slope:g} rad"
        if on_fall_line
        else f"incline {r.incline:g} rad, course {r.course:g} rad (along-path slope {r.slope:.4g}, cross-slope "
        f"{math.atan(math.tan(r.incline) * math.sin(r.course)):.4g} rad)"
    )
    print(f"hexcot sim: {r.model} legs, {where}, mu {surface.mu:g}, k_s {surface.k_s:g} N/m, f_c {robot.freq:g} Hz")
    if not r.feasible:
        print(
            f"  infeasible ({r.reason}): {r.status} after {r.cycles} cycles (mean speed {r.speed_mps:.4g} m/s); "
            "COT = inf"
        )
        return
    print(f"  steady after {r.cycles} cycles ({r.status})")
    print(f"  speed_mps        {r.speed_mps:.4f}" + ("" if on_fall_line else " (along the course)"))
    if not on_fall_line:
        print(f"  crab_rad         {r.crab:+.4f} (heading offset that holds the course)")
    print(f"  cot              {fmt(r.cot, '.4f')}   (no regeneration: {fmt(r.cot_no_regen, '.4f')})")
    print(f"  coc              {fmt(r.coc, '.4f')}")
    print(f"  per steady cycle: input_j {r.input_j:.4e}, distance_m {r.distance_m:.4e}")
    fr, basis = energy_shares(r)
    if basis == "gravity":
        print(f"    downhill, the legs brake: shares of the {-r.gravity_j:.4e} J gravity releases a cycle")
    elif basis is None:
        print("    no work goes in or is released: no shares")

    def share(key: str, spec: str) -> str:
        if key == "gravity" and basis == "gravity":
            return "the source"
        return fmt(fr[key], spec, "n/a")

    print(
        f"    sliding_j {r.sliding_j:.4e} ({share('sliding', '.1%')})  gravity_j {r.gravity_j:.4e} "
        f"({share('gravity', '.1%')})"
    )
    print(f"      sliding along the course {r.sliding_along_j:.4e}, across it {r.sliding_lateral_j:.4e}")
    print(
        f"    elastic_j {r.elastic_j:.4e} ({share('elastic', '.1%')})  kinetic_j {r.kinetic_j:.4e} "
        f"({share('kinetic', '.2%')})"
    )
    if basis == "gravity":
        print(f"    braking_j {-r.input_j:.4e} ({share('braking', '.1%')}), taken up by the legs (-input_j)")
    print(f"  balance_error    {r.balance_error:.2e} (max over all steps {r.balance_error_max:.2e})")


def print_cot_point(out: Mapping[str, Any]) -> None:
    """``hexcot cot --slope``: one point of the table (the dict ``cot --json`` prints)."""
    state = "feasible" if out["feasible"] else "impassable"
    if "course_rad" in out:
        if out.get("reason"):
            state += f" ({out['reason']})"
        where = f"incline {out['incline_rad']:g} rad, course {out['course_rad']:g} rad"
    else:
        where = f"slope {out['slope_rad']:g} rad"
    print(f"{where}, mu {out['mu']:g}, k_s {out['k_s_n_per_m']:g} N/m: {state}")
    print(f"  cot        {fmt(out['cot'], '.4f')} (no regeneration; with: {fmt(out['cot_regen'], '.4f')})")
    print(f"  coc        {fmt(out['coc'], '.4f')}")
    print(f"  speed_mps  {out['speed_mps']:.4f}")
    if "crab_rad" in out:
        print(f"  crab_rad   {fmt(out['crab_rad'], '+.4f', 'n/a')}")


def print_cot_curve(curve: Mapping[str, Any], mu: float, ks: float) -> None:
    """``hexcot cot --curve``: the table's COT, COC and speed against slope for one surface."""

    def cell(value: float | None) -> str:
        return fmt(value if value is not None else math.inf, "8.4f")

    print(
        f"COT curve for mu {mu:g}, k_s {ks:g} N/m: critical slope "
        f"{curve['critical_slope_rad']:.4f} rad, optimal climbing slope "
        f"{fmt(curve['optimal_climb_slope_rad'] or math.nan, '.4f')} rad"
    )
    print(f"  {'slope_rad':>9} {'cot':>8} {'coc':>8} {'speed_mps':>9}")
    for s, c, k, v in zip(curve["slope_rad"], curve["cot"], curve["coc"], curve["speed_mps"], strict=True):
        print(f"  {s:9.3f} {cell(c):>8} {cell(k):>8} {v:9.4f}")


# ---- planner commands --------------------------------------------------------------------------------------------


def print_split(label: str, battery_j: float, split: Any) -> None:
    """The battery's energy and its split: legs, motor losses, electronics (``split`` an EnergySplit)."""
    parts = (("legs", split.legs_j), ("motor losses", split.motor_losses_j), ("electronics", split.electronics_j))
    shares = ", ".join(
        f"{name} {quantity(v, 'J')} ({v / battery_j:.0%})" if battery_j > 0 else f"{name} {quantity(v, 'J')}"
        for name, v in parts
    )
    print(f"  {label}{quantity(battery_j, 'J')} ({battery_j / 3600:.4g} Wh) from the battery: {shares}")


def _battery_line(b: Any, electrical: Any) -> str:
    """The battery's budget line: capacity x usable (x efficiency without an electrical model) = J."""
    if electrical is not None:
        return f"{b.capacity_wh:g} Wh x usable {b.usable_fraction:g} = {quantity(b.budget_j, 'J')} of battery energy"
    return (
        f"{b.capacity_wh:g} Wh x usable {b.usable_fraction:g} x efficiency {b.efficiency:g} "
        f"= {quantity(b.budget_j, 'J')}"
    )


def print_route(route: Route, terrain: Terrain, surface: str, robot: str = "paper-30g") -> None:
    """``hexcot plan``: the route's totals and, with a battery, its use, where it runs out, the point of no return."""
    t = route.totals()
    (r0, c0), (r1, c1) = route.cells[0], route.cells[-1]
    straight = math.dist(route.xy[0], route.xy[-1])
    speed = t.distance_m / t.duration_s if t.duration_s > 0 else math.nan
    print(
        f"hexcot plan: {terrain.name or 'terrain'}, least {route.objective}, {route.connectivity} neighbours; "
        f"robot {robot}; surface: {surface}"
    )
    print(f"  from         {xy(*route.xy[0])}, cell ({r0}, {c0}), z {route.z[0]:.4g} m")
    print(f"  to           {xy(*route.xy[-1])}, cell ({r1}, {c1}), z {route.z[-1]:.4g} m")
    if route.electrical is None:
        print(f"  energy       {quantity(t.energy_j, 'J')} ({t.energy_wh:.4g} Wh)")
    else:
        print_split("battery      ", t.battery_j, t.energy_split)
    print(
        f"  distance     {quantity(t.distance_m, 'm')} along the ground ({quantity(straight, 'm')} straight), "
        f"{len(route.cells)} vertices"
    )
    if len(route.cells) == 1:  # the start is the goal: nothing walked, so no mean speed nor COT
        print(f"  time         {quantity(t.duration_s, 's')} (the start is the goal: a route of no moves)")
        print("  mean COT     n/a (no distance walked)")
    else:
        print(f"  time         {quantity(t.duration_s, 's')} (mean speed {fmt(speed, '.3g', 'n/a')} m/s)")
        print(f"  mean COT     {fmt(t.mean_cot, '.4g', 'n/a')}")
    print(f"  climb        {t.climb_m:.4g} m up, {t.descent_m:.4g} m down")
    print(
        f"  max slope    {t.max_slope_rad:.4f} rad ({math.degrees(t.max_slope_rad):.1f} deg); steepest "
        f"climb {t.max_climb_slope_rad:.4f} rad"
    )
    print(
        f"  ground       steepest incline {t.max_incline_rad:.4f} rad stood on; cross-slope up to "
        f"{t.max_cross_slope_rad:.4f} rad"
    )
    use = route.battery
    if use is not None:
        b = use.battery
        print(f"  battery      {_battery_line(b, route.electrical)}: the route uses {use.used_fraction:.1%}")

        def at(i: int) -> str:
            return (
                f"vertex {i}, {xy(*route.xy[i])}, cell ({route.cells[i, 0]}, {route.cells[i, 1]}), "
                f"{quantity(float(route.cum_distance_m[i]), 'm')} along"
            )

        if use.runs_out_at is not None:  # it runs out (runs_out), at that vertex
            print(f"  RUNS OUT     at {at(use.runs_out_at)} ({quantity(-use.remaining_j, 'J')} short of the goal)")
        else:
            report = use.report(route)
            print(f"  remaining    {quantity(report.remaining_j, 'J')} ({report.remaining_wh:.4g} Wh) at the goal")
        last = len(route.cells) - 1
        if use.point_of_no_return is None:
            print("  no return    the start cannot be reached again from any vertex")
        elif use.point_of_no_return == last:
            print("  no return    none: the robot can still get back to the start from the goal")
        else:
            print(f"  no return    after {at(use.point_of_no_return)}")
    print(f"  note: {route.summary(profile=False).note}")


def print_range(rng: Range, terrain: Terrain, surface: str, robot: str = "paper-30g") -> None:
    """``hexcot range``: the reachable area, the farthest cell, and the same budget's range on level ground."""
    b = rng.battery
    kind = "out and back" if rng.round_trip else "one way"
    time = rng.objective == "time"
    print(
        f"hexcot range: {terrain.name or 'terrain'}, {kind} from {xy(*rng.start_xy)}, cell {rng.start}"
        f"{', by least time' if time else ''}; robot {robot}; surface: {surface}"
    )
    if b is not None:
        print(f"  battery      {_battery_line(b, rng.electrical)}")
    else:
        print(f"  time         {quantity(rng.budget, 's')}{' out and back' if rng.round_trip else ''}")
    cells = int(rng.reachable.sum())
    passable = int(terrain.passable.sum())
    print(
        f"  reachable    {quantity(rng.area_m2, 'm^2')} ({cells} of {passable} passable cells, {cells / passable:.1%})"
    )
    far = rng.farthest
    if far is not None:
        cost = quantity(far.energy_j, "J")
        if rng.electrical is not None:
            cost = f"{quantity(far.battery_j, 'J')} of battery ({quantity(far.energy_j, 'J')} leg work)"
        if time:
            cost = f"{quantity(far.duration_s, 's')} ({cost} on the fastest path)"
        print(
            f"  farthest     {xy(far.x, far.y)}, cell ({far.row}, {far.col}): "
            f"{quantity(far.distance_m, 'm')} in a straight line, {cost} to get there"
        )
    flat = rng.flat_range_m
    half = f"; {quantity(flat / 2, 'm')} out and back" if rng.round_trip else ""
    print(f"  flat ground  {quantity(flat, 'm')} of level walking on the same budget (start cell's surface{half})")
    print(f"  note: {rng.summary().note}")


def print_terrain_info(info: Mapping[str, Any], source: str) -> None:
    """``hexcot terrain info``: a terrain's :meth:`~hexcot.planner.Terrain.info`, read from the file ``source``."""
    xmin, ymin, xmax, ymax = info["bounds_m"]
    lo, hi = info["height_range_m"]
    dx, dy = info["cell_size_m"]
    crs = info["crs"] or "none (map metres, origin at the centre of the lower-left cell)"
    layers = "yes (per-cell mu and k_s)" if info["has_surface_layers"] else "no (one surface for every cell)"
    if info.get("surface_classes"):
        layers = "yes, classes " + ", ".join(
            f"{c['class_id']} {c['name'] or ''} (mu {c['mu']:g}, k_s {c['k_s_n_per_m']:g} N/m)".replace("  ", " ")
            for c in info["surface_classes"]
        )
    rep = info.get("reprojection")
    if rep:
        zones = rep["zones_spanned"]
        spans = f"; the file spans zones {', '.join(map(str, zones))}" if len(zones) > 1 else ""
        zone = rep["utm_zone"] if rep["utm_zone"].startswith("UPS") else f"UTM zone {rep['utm_zone']}"
        reprojected = (
            f"from {rep['from_crs']} (degrees) to {rep['to_crs']}, {zone} (its centre's{spans}), "
            f"{rep['resampling']} resampling"
        )
    else:
        reprojected = "none (the file's own grid)"
    print(f"{info['name'] or 'terrain'}: {source}")
    print(f"  shape           {info['shape'][0]} rows x {info['shape'][1]} cols")
    print(f"  cell size       {dx:.6g} m (x, east) x {dy:.6g} m (y, north)")
    print(f"  bounds          x {xmin:.10g} .. {xmax:.10g} m, y {ymin:.10g} .. {ymax:.10g} m")
    if info.get("bounds_lonlat_deg"):
        w, s, e, n = info["bounds_lonlat_deg"]
        print(f"  lon/lat         lon {w:.6f} .. {e:.6f}, lat {s:.6f} .. {n:.6f} deg (WGS 84, the box around it)")
    print(f"  crs             {crs}")
    print(f"  reprojected     {reprojected}")
    print(f"  heights         {lo:.6g} .. {hi:.6g} m")
    print(f"  passable        {info['passable_fraction']:.2%} of the cells")
    print(f"  surface layers  {layers}")
    if "incline_max_rad" in info:
        print(
            f"  inclines        median {fmt(info['incline_median_rad'], '.3g')} rad, max "
            f"{fmt(info['incline_max_rad'], '.3g')} rad; too steep to stand on (> atan(mu)): "
            f"{info['too_steep_to_stand_fraction']:.2%} of the cells"
        )
