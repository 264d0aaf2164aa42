// The profile along a route: height [m] (left axis) and energy used so far [J] (right axis) against the
// distance walked [m], with the battery's budget as a dashed line when it is in view; in a strip along the
// bottom, the ground under each segment: its incline and its cross-slope (the roll) [rad].

import { fmtNumber, siScale } from "./format.js";

const HEIGHT_COLOUR = "#8c5a2b";
const ENERGY_COLOUR = "#0050c8";
const BUDGET_COLOUR = "#a4161a";
const INCLINE_COLOUR = "#5b6670";
const CROSS_COLOUR = "#e07b00";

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

function padded([lo, hi]) {
  if (hi - lo < 1e-12 * Math.max(1, Math.abs(hi))) return [lo - 0.5 * Math.max(1e-9, Math.abs(lo) || 1), hi + 0.5 * Math.max(1e-9, Math.abs(hi) || 1)];
  return [lo, hi];
}

// Draw on `canvas` (sized by CSS; drawn at the device's pixel ratio). `route` is a POST /route answer or null.
export function drawProfile(canvas, route) {
  const dpr = window.devicePixelRatio || 1;
  const w = canvas.clientWidth, h = canvas.clientHeight;
  canvas.width = Math.max(1, Math.round(w * dpr));
  canvas.height = Math.max(1, Math.round(h * dpr));
  const ctx = canvas.getContext("2d");
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.clearRect(0, 0, w, h);
  ctx.font = "11px system-ui, sans-serif";
  const profile = route && route.profile;
  if (!profile || profile.distance_m.length < 2) {
    ctx.fillStyle = "#5b6670";
    ctx.textAlign = "center";
    ctx.fillText(route ? "the route has a single cell" : "no route", w / 2, h / 2);
    return;
  }
  const d = profile.distance_m, z = profile.z_m, e = profile.energy_j;
  const budget = route.battery ? route.battery.budget_j : null;
  const [dLo, dHi] = padded(extent(d));
  const [zLo, zHi] = padded(extent(z));
  let [eLo, eHi] = padded(extent(e));
  eLo = Math.min(0, eLo);
  if (budget !== null && budget <= eHi * 1.6) eHi = Math.max(eHi, budget * 1.12);  // the budget line, labelled
  const eScale = siScale(Math.max(Math.abs(eLo), Math.abs(eHi)));
  const left = 44, right = 48, top = 18, bottom = 28;
  const pw = w - left - right, ph = h - top - bottom;
  if (pw < 20 || ph < 20) return;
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
  for (const t of niceTicks(dLo, dHi, Math.max(2, Math.floor(pw / 70)))) {
    ctx.fillText(fmtNumber(t), X(t), top + ph + 4);
  }
  ctx.fillText("distance along the ground [m]", left + pw / 2, top + ph + 15);
  ctx.textBaseline = "middle";
  ctx.textAlign = "right";
  ctx.fillStyle = HEIGHT_COLOUR;
  for (const t of niceTicks(zLo, zHi, 3)) ctx.fillText(fmtNumber(t), left - 4, Yz(t));
  ctx.textAlign = "left";
  ctx.fillStyle = ENERGY_COLOUR;
  for (const t of niceTicks(eLo, eHi, 3)) ctx.fillText(fmtNumber(t / eScale.factor), left + pw + 4, Ye(t));
  ctx.textBaseline = "alphabetic";
  ctx.fillStyle = HEIGHT_COLOUR;
  ctx.fillText("height [m]", left, 12);
  ctx.textAlign = "right";
  ctx.fillStyle = ENERGY_COLOUR;
  ctx.fillText(`energy used [${eScale.prefix}J]`, left + pw, 12);

  ctx.save();
  ctx.beginPath();
  ctx.rect(left, top, pw, ph);
  ctx.clip();
  if (budget !== null && budget <= eHi) {
    ctx.strokeStyle = BUDGET_COLOUR;
    ctx.setLineDash([5, 4]);
    ctx.beginPath();
    ctx.moveTo(left, Ye(budget));
    ctx.lineTo(left + pw, Ye(budget));
    ctx.stroke();
    ctx.setLineDash([]);
    ctx.fillStyle = BUDGET_COLOUR;
    ctx.textAlign = "left";
    ctx.fillText("battery", left + 4, Ye(budget) - 3);
  }
  // The ground strip: incline and |cross-slope| per segment, drawn as steps over the bottom quarter.
  const inc = profile.segment_incline_rad || [], roll = profile.segment_cross_slope_rad || [];
  const strip = 0.25 * ph, sTop = top + ph - strip;
  const gMax = Math.max(0.5, ...finite(inc), ...finite(roll).map(Math.abs));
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
  ctx.fillStyle = INCLINE_COLOUR;
  ctx.textAlign = "left";
  ctx.fillText(`incline`, left + 4, sTop + 10);
  ctx.fillStyle = CROSS_COLOUR;
  ctx.fillText(`cross-slope (0..${fmtNumber(gMax)} rad)`, left + 48, sTop + 10);
  for (const [values, Y, colour] of [[z, Yz, HEIGHT_COLOUR], [e, Ye, ENERGY_COLOUR]]) {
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
  ctx.restore();
}
