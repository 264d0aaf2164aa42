// The profile along a route: height [m] (left axis) and energy used so far [J] (right axis) against the
// distance walked (ticks in mm, m or km with the unit on each: "350 m", "1.2 km"), with the battery's budget as a
// dashed line when it is in view; with an electrical model (the route's note does not say "no electrical
// model"), the energy drawn from the battery so far (profile.battery_j) beside the legs' work, both named in the
// legend (data-battery-line="true"); in a strip along the bottom, the ground under each segment: its incline and its
// cross-slope (the roll) [rad]. A cursor (the vertex under the pointer) is drawn when one is given. Every line is
// drawn clipped to the plot, and every word outside it: the axes' titles above it and below it, and a legend
// (incline, cross-slope, battery) under the distance axis, so that no line strikes a word through. The tick
// labels drawn are kept in data-x-ticks / data-z-ticks / data-e-ticks (JSON), the energy unit in data-e-unit,
// the plot's box in data-plot and the words' boxes (with the legend's swatches) in data-labels [css px], for
// tests.

import { fmtNumber, siScale } from "./format.js";

const HEIGHT_COLOUR = "#8c5a2b";
const ENERGY_COLOUR = "#0050c8";
const BUDGET_COLOUR = "#a4161a";
const INCLINE_COLOUR = "#5b6670";
const CROSS_COLOUR = "#e07b00";
const BATTERY_COLOUR = "#7b5ea7";  // app.js SPLIT_PARTS' electronics: what the battery pays beyond the legs

// About n round ticks spanning [lo, hi].
export function niceTicks(lo, hi, n = 4) {
  if (!(hi > lo)) hi = lo + 1;
  const raw = (hi - lo) / n;
  const mag = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 2.5, 5, 10].map((m) => m * mag).find((s) => s >= raw);
  const first = Math.ceil(lo / step - 1e-9) * step;
  const ticks = [];
  for (let t = first; t <= hi + step * 1e-9; t += step) ticks.push(Math.abs(t) < step * 1e-9 ? 0 : t);
  return ticks;
}

function finite(values) {
  return values.filter((v) => v !== null && Number.isFinite(v));
}

function extent(values) {
  const v = finite(values);
  return v.length ? [Math.min(...v), Math.max(...v)] : [0, 1];
}

// The unit of the distance axis: {factor, unit} for a span of `span` metres.
export function lengthUnit(span) {
  if (span >= 2000) return { factor: 1000, unit: "km" };
  if (span < 0.5) return { factor: 0.001, unit: "mm" };
  return { factor: 1, unit: "m" };
}

// The vertex of `route`'s profile nearest (in distance) to the pointer at clientX over `canvas`, or null off the
// plot.
export function profileIndexAt(canvas, route, clientX) {
  const plot = canvas._plot;
  const p = route && route.profile;
  if (!plot || !p || p.distance_m.length < 2) return null;
  const box = canvas.getBoundingClientRect();
  const px = clientX - box.left;
  if (px < plot.left - 4 || px > plot.left + plot.pw + 4) return null;
  const d = plot.dLo + ((px - plot.left) / plot.pw) * (plot.dHi - plot.dLo);
  let best = null;
  p.distance_m.forEach((v, i) => {
    if (v !== null && (best === null || Math.abs(v - d) < Math.abs(p.distance_m[best] - d))) best = i;
  });
  return best;
}

// The client x of a profile vertex's distance (for tests: where to hover).
export function profileClientX(canvas, distance) {
  const plot = canvas._plot;
  if (!plot) return null;
  const box = canvas.getBoundingClientRect();
  return box.left + plot.left + ((distance - plot.dLo) / (plot.dHi - plot.dLo)) * plot.pw;
}

// The legend's items laid out in rows across the chart's width from x0: [{...item, x, row}] and the rows' count.
// Each item is a 14 px swatch, 4 px, its text, then 12 px to the next.
function legendLayout(ctx, items, x0, width) {
  let x = x0, row = 0;
  const placed = items.map((item) => {
    const w = 18 + Math.ceil(ctx.measureText(item.text).width);
    if (x > x0 && x + w > x0 + width) { x = x0; row += 1; }
    const at = { ...item, x, row, w };
    x += w + 12;
    return at;
  });
  return { placed, rows: items.length ? row + 1 : 0 };
}

function padded([lo, hi]) {
  if (hi - lo < 1e-12 * Math.max(1, Math.abs(hi))) return [lo - 0.5 * Math.max(1e-9, Math.abs(lo) || 1), hi + 0.5 * Math.max(1e-9, Math.abs(hi) || 1)];
  return [lo, hi];
}

// Draw on `canvas` (sized by CSS; drawn at the device's pixel ratio). `route` is a POST /route answer or null;
// `cursor` a vertex index to mark, or null.
export function drawProfile(canvas, route, cursor = null) {
  const dpr = window.devicePixelRatio || 1;
  const w = canvas.clientWidth, h = canvas.clientHeight;
  canvas.width = Math.max(1, Math.round(w * dpr));
  canvas.height = Math.max(1, Math.round(h * dpr));
  const ctx = canvas.getContext("2d");
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.clearRect(0, 0, w, h);
  ctx.font = "11px system-ui, sans-serif";
  const profile = route && route.profile;
  canvas._plot = null;
  if (!profile || profile.distance_m.length < 2) {
    ctx.fillStyle = "#5b6670";
    ctx.textAlign = "center";
    ctx.fillText(route ? "the route has a single cell" : "no route", w / 2, h / 2);
    return;
  }
  const d = profile.distance_m, z = profile.z_m, e = profile.energy_j;
  const model = route.electrical !== null && route.electrical !== undefined && Array.isArray(profile.battery_j);
  const b = model ? profile.battery_j : null;
  canvas.dataset.batteryLine = String(model);
  const budget = route.battery ? route.battery.budget_j : null;
  const [dLo, dHi] = padded(extent(d));
  const [zLo, zHi] = padded(extent(z));
  let [eLo, eHi] = padded(extent(b ? [...e, ...b] : e));
  eLo = Math.min(0, eLo);
  if (budget !== null && budget <= eHi * 1.6) eHi = Math.max(eHi, budget * 1.12);  // the budget line, labelled
  const eScale = siScale(Math.max(Math.abs(eLo), Math.abs(eHi)));
  const inc = profile.segment_incline_rad || [], roll = profile.segment_cross_slope_rad || [];
  const gMax = Math.max(0.5, ...finite(inc), ...finite(roll).map(Math.abs));
  const budgetShown = budget !== null && budget <= eHi;
  const legend = legendLayout(ctx, [
    ...(b ? [{ text: "legs' work", colour: ENERGY_COLOUR }, { text: "from the battery", colour: BATTERY_COLOUR }] : []),
    { text: "incline", colour: INCLINE_COLOUR },
    { text: `cross-slope (0..${fmtNumber(gMax)} rad)`, colour: CROSS_COLOUR },
    ...(budgetShown ? [{ text: "battery", colour: BUDGET_COLOUR, dash: [5, 4] }] : []),
  ], 4, w - 8);
  const LEGEND_ROW = 14;
  const left = 44, right = 48, top = 18, bottom = 30 + legend.rows * LEGEND_ROW;
  const pw = w - left - right, ph = h - top - bottom;
  if (pw < 20 || ph < 20) return;
  canvas._plot = { left, pw, dLo, dHi };
  canvas.dataset.plot = JSON.stringify({ x: left, y: top, w: pw, h: ph });
  const labels = [];  // the words drawn outside the plot, with their boxes [css px]
  const word = (text, x, baseline, align, colour) => {
    const tw = ctx.measureText(text).width;
    const x0 = align === "right" ? x - tw : align === "center" ? x - tw / 2 : x;
    labels.push({ text, x: x0, y: baseline - 10, w: tw, h: 13, colour });
  };
  const X = (v) => left + ((v - dLo) / (dHi - dLo)) * pw;
  const Yz = (v) => top + ph - ((v - zLo) / (zHi - zLo)) * ph;
  const Ye = (v) => top + ph - ((v - eLo) / (eHi - eLo)) * ph;

  // frame and ticks
  ctx.strokeStyle = "#c3c9ce";
  ctx.lineWidth = 1;
  ctx.strokeRect(left + 0.5, top + 0.5, pw, ph);
  ctx.fillStyle = "#3b444c";
  ctx.textAlign = "center";
  ctx.textBaseline = "top";
  const du = lengthUnit(dHi - dLo);
  const xTicks = [];
  for (const t of niceTicks(dLo / du.factor, dHi / du.factor, Math.max(2, Math.floor(pw / 55)))) {
    const label = t === 0 ? "0" : `${fmtNumber(t)} ${du.unit}`;
    xTicks.push(label);
    ctx.fillText(label, X(t * du.factor), top + ph + 4);
  }
  ctx.fillText("distance along the ground", left + pw / 2, top + ph + 15);
  word("distance along the ground", left + pw / 2, top + ph + 15 + 10, "center", "#3b444c");
  ctx.textBaseline = "middle";
  ctx.textAlign = "right";
  ctx.fillStyle = HEIGHT_COLOUR;
  const zTicks = niceTicks(zLo, zHi, 3).map((t) => [t, fmtNumber(t)]);
  for (const [t, label] of zTicks) ctx.fillText(label, left - 4, Yz(t));
  ctx.textAlign = "left";
  ctx.fillStyle = ENERGY_COLOUR;
  const eTicks = niceTicks(eLo, eHi, 3).map((t) => [t, fmtNumber(t / eScale.factor)]);
  for (const [t, label] of eTicks) ctx.fillText(label, left + pw + 4, Ye(t));
  canvas.dataset.xTicks = JSON.stringify(xTicks);
  canvas.dataset.zTicks = JSON.stringify(zTicks.map(([, l]) => l));
  canvas.dataset.eTicks = JSON.stringify(eTicks.map(([, l]) => l));
  canvas.dataset.eUnit = `${eScale.prefix}J`;
  ctx.textBaseline = "alphabetic";
  ctx.fillStyle = HEIGHT_COLOUR;
  ctx.fillText("height [m]", left, 12);
  word("height [m]", left, 12, "left", HEIGHT_COLOUR);
  ctx.textAlign = "right";
  ctx.fillStyle = ENERGY_COLOUR;
  ctx.fillText(`energy used [${eScale.prefix}J]`, left + pw, 12);
  word(`energy used [${eScale.prefix}J]`, left + pw, 12, "right", ENERGY_COLOUR);
  // The legend, under the distance axis's title: a swatch of each line beside its words.
  ctx.textAlign = "left";
  ctx.textBaseline = "middle";
  for (const item of legend.placed) {
    const cy = Math.round(top + ph + 36 + item.row * LEGEND_ROW);
    ctx.strokeStyle = item.colour;
    ctx.lineWidth = 2;
    ctx.setLineDash(item.dash || []);
    ctx.beginPath();
    ctx.moveTo(item.x, cy + 0.5);
    ctx.lineTo(item.x + 14, cy + 0.5);
    ctx.stroke();
    ctx.setLineDash([]);
    ctx.fillStyle = item.colour;
    ctx.fillText(item.text, item.x + 18, cy);
    labels.push({ text: item.text, x: item.x + 18, y: cy - 7, w: ctx.measureText(item.text).width, h: 14,
                  colour: item.colour, swatch: { x: item.x, y: cy - 0.5, w: 14, h: 2 } });
  }
  ctx.textBaseline = "alphabetic";
  canvas.dataset.labels = JSON.stringify(labels);

  ctx.save();
  ctx.beginPath();
  ctx.rect(left, top, pw, ph);
  ctx.clip();
  if (budgetShown) {  // named in the legend
    ctx.strokeStyle = BUDGET_COLOUR;
    ctx.setLineDash([5, 4]);
    ctx.beginPath();
    ctx.moveTo(left, Ye(budget));
    ctx.lineTo(left + pw, Ye(budget));
    ctx.stroke();
    ctx.setLineDash([]);
  }
  // The ground strip: incline and |cross-slope| per segment, drawn as steps over the bottom quarter.
  const strip = 0.25 * ph, sTop = top + ph - strip;
  const Yg = (v) => sTop + strip - (v / gMax) * strip;
  canvas.dataset.maxIncline = String(Math.max(0, ...finite(inc)));
  canvas.dataset.maxCrossSlope = String(Math.max(0, ...finite(roll).map(Math.abs)));
  for (const [values, colour] of [[inc, INCLINE_COLOUR], [roll.map((v) => (v === null ? null : Math.abs(v))), CROSS_COLOUR]]) {
    ctx.strokeStyle = colour;
    ctx.lineWidth = 1.2;
    ctx.beginPath();
    for (let i = 0; i < values.length && i + 1 < d.length; i++) {
      if (values[i] === null || d[i] === null || d[i + 1] === null) continue;
      ctx.moveTo(X(d[i]), Yg(values[i]));
      ctx.lineTo(X(d[i + 1]), Yg(values[i]));
    }
    ctx.stroke();
  }
  const lines = [[z, Yz, HEIGHT_COLOUR], [e, Ye, ENERGY_COLOUR], ...(b ? [[b, Ye, BATTERY_COLOUR]] : [])];
  for (const [values, Y, colour] of lines) {
    ctx.strokeStyle = colour;
    ctx.lineWidth = 2;
    ctx.beginPath();
    let pen = false;
    for (let i = 0; i < d.length; i++) {
      if (values[i] === null || d[i] === null) { pen = false; continue; }
      if (pen) ctx.lineTo(X(d[i]), Y(values[i]));
      else ctx.moveTo(X(d[i]), Y(values[i]));
      pen = true;
    }
    ctx.stroke();
  }
  if (cursor !== null && d[cursor] !== null && d[cursor] !== undefined) {
    ctx.strokeStyle = "rgba(0,0,0,0.55)";
    ctx.lineWidth = 1;
    ctx.beginPath();
    ctx.moveTo(X(d[cursor]) + 0.5, top);
    ctx.lineTo(X(d[cursor]) + 0.5, top + ph);
    ctx.stroke();
    for (const [values, Y, colour] of lines) {
      if (values[cursor] === null) continue;
      ctx.fillStyle = colour;
      ctx.beginPath();
      ctx.arc(X(d[cursor]), Y(values[cursor]), 3.5, 0, 2 * Math.PI);
      ctx.fill();
    }
  }
  ctx.restore();
}
