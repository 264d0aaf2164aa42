// The map: the terrain's hillshade fitted into the canvas (north up, one scale for x and y), the reachable areas,
// the route coloured by each segment's COT, the points, a scale bar in metres and a legend. Everything is drawn
// into the one canvas, so that "view PNG" (canvas.toDataURL) carries the legend and the scale too.
//
// The view: the fitted transform, then the user's zoom k (1 = the whole terrain) about a point and a pan (tx, ty)
// [css px]: canvas = k * fitted + t. Every layer is drawn through toCanvas, so all of them follow; a click goes
// back through the same transform. The title has a strip of its own along the canvas's top, outside the map
// (the terrain is fitted below it and nothing of the map is drawn under it), so it covers no marker at any zoom;
// the legend is placed in the first corner of the map where it covers no marker nor the scale bar (the boxes
// drawn are kept in `boxes`, for tests).

import { fmtArea, fmtHeight, fmtLength, fmtNumber } from "./format.js";

// A mission's legs, in turn (the map's lines, the battery bar's segments and the legs table's swatches).
const LEG_COLOURS = ["#0050c8", "#d9480f", "#7b2cbf", "#00897b", "#c2185b", "#6d4c41", "#3949ab", "#9e7700"];
export const DROPPED_COLOUR = "#9aa0a6";

export function legColour(i) {
  return LEG_COLOURS[i % LEG_COLOURS.length];
}

// matplotlib's "plasma" colour map (CC0), sampled at 9 points: the COT colours of `hexcot plan --plot`.
const PLASMA = ["#0d0887", "#4c02a1", "#7e03a8", "#aa2395", "#cc4778", "#e66c5c", "#f89540", "#fdc527", "#f0f921"];
// What a battery reaches is filled, what it does not is darkened: the one-way area tinted blue and outlined,
// everything beyond it under a dark veil ("out of reach" in the legend); the out-and-back area, inside it, tinted
// orange and outlined. (A white veil over the unreachable cells looked like the part on offer.)
export const RANGE_STYLE = {
  oneWay: { colour: "#0050c8", rgb: [0, 80, 200], alpha: 0.3, label: "one way",
            beyond: { rgb: [30, 34, 40], alpha: 0.5, label: "out of reach" } },
  roundTrip: { colour: "#d9480f", rgb: [217, 72, 15], alpha: 0.4, label: "out and back" },
};

// The CSS colour of a range style's fill (of its veil with `beyond`), as drawn over the map.
export function rangeFill(style, beyond = false) {
  const { rgb, alpha } = beyond ? style.beyond : style;
  return `rgba(${rgb.join(",")},${alpha})`;
}
const MARGIN = 10;
// The title's strip: one line of 16 px (two on a canvas narrower than TWO_LINES_BELOW, whose lines wrap at the
// title's commas) and 8 px of padding. style.css leaves room for the two lines on a phone (.map-wrap's padding).
const TITLE_LINE = 16, TITLE_PAD = 8, TWO_LINES_BELOW = 560;
export function titleStrip(width) {
  return (width < TWO_LINES_BELOW ? 2 : 1) * TITLE_LINE + TITLE_PAD;
}
const MIN_CELLS_IN_VIEW = 4;
const KEEP_PX = 60;  // panning keeps this much of the terrain in view [css px]  // the deepest zoom shows this many cells across the shorter side

function intersects(a, b) {
  return a.x < b.x + b.w && b.x < a.x + a.w && a.y < b.y + b.h && b.y < a.y + a.h;
}

function hexRgb(hex) {
  const n = parseInt(hex.slice(1), 16);
  return [(n >> 16) & 255, (n >> 8) & 255, n & 255];
}

// The colour at t in [0, 1] along a list of '#rrggbb' stops.
export function rampColour(stops, t) {
  const u = Math.min(1, Math.max(0, Number.isFinite(t) ? t : 0)) * (stops.length - 1);
  const i = Math.min(stops.length - 2, Math.floor(u));
  const a = hexRgb(stops[i]), b = hexRgb(stops[i + 1]), f = u - i;
  return `rgb(${a.map((v, k) => Math.round(v + (b[k] - v) * f)).join(",")})`;
}

function gradient(ctx, x, y, w, stops) {
  const g = ctx.createLinearGradient(x, y, x + w, y);
  stops.forEach((s, i) => g.addColorStop(i / (stops.length - 1), s));
  return g;
}

// The cell edges between reachable and unreachable cells, as runs [r0, c0, r1, c1] in cell-corner units.
function outline(levels, rows, cols) {
  const at = (r, c) => (r >= 0 && r < rows && c >= 0 && c < cols && levels[r * cols + c] > 0 ? 1 : 0);
  const runs = [];
  for (let r = 0; r <= rows; r++) {  // horizontal edges, above row r
    let start = -1;
    for (let c = 0; c <= cols; c++) {
      const edge = c < cols && at(r - 1, c) !== at(r, c);
      if (edge && start < 0) start = c;
      if (!edge && start >= 0) { runs.push([r, start, r, c]); start = -1; }
    }
  }
  for (let c = 0; c <= cols; c++) {  // vertical edges, left of column c
    let start = -1;
    for (let r = 0; r <= rows; r++) {
      const edge = r < rows && at(r, c - 1) !== at(r, c);
      if (edge && start < 0) start = r;
      if (!edge && start >= 0) { runs.push([start, c, r, c]); start = -1; }
    }
  }
  return runs;
}

// A reachable area to draw: a tinted cell image and its outline, from a decoded /range PNG raster.
export function rangeLayer(raster, decoded, style) {
  const [rows, cols] = raster.shape;
  const image = document.createElement("canvas");
  image.width = cols;
  image.height = rows;
  const ctx = image.getContext("2d");
  const pixels = ctx.createImageData(cols, rows);
  let cells = 0;
  const fill = [...style.rgb, Math.round(style.alpha * 255)];
  const veil = style.beyond ? [...style.beyond.rgb, Math.round(style.beyond.alpha * 255)] : null;
  for (let i = 0; i < decoded.levels.length; i++) {
    const inside = decoded.levels[i] > 0;
    cells += inside;
    if (inside) pixels.data.set(fill, 4 * i);
    else if (veil) pixels.data.set(veil, 4 * i);
  }
  ctx.putImageData(pixels, 0, 0);
  return { rows, cols, image, cells, runs: outline(decoded.levels, rows, cols), levels: decoded.levels, raster,
           style };
}

export class MapView {
  constructor(canvas) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.terrain = null;   // GET /terrains/{id}
    this.shade = null;     // GET /terrains/{id}/hillshade.json
    this.image = null;     // the hillshade, an HTMLImageElement
    this.start = null;     // {x, y} [m]
    this.goal = null;
    this.route = null;     // POST /route answer
    this.ranges = [];      // rangeLayer()s with their answers: [{layer, answer}]
    this.contours = [];    // probability contours: [{rings: [[[x, y], ...], ...], colour, text}] [m]
    this.mission = null;   // POST /mission answer (with the legs' profiles)
    this.waypoints = [];   // [{x, y, label, visit, dropped, error}] [m]
    this.end = null;       // a mission's end point {x, y} [m]
    this.title = "";
    this.strip = 0;        // the title's strip along the top [css px]: the map lies below it
    this.view = null;      // {s, ox, oy}: css px = o + s * metres
    this.zoom = { k: 1, tx: 0, ty: 0 };
    this.boxes = null;     // what draw() placed: {legend, title, scale, markers: [...]} in css px
  }

  setTerrain(terrain, shade, image) {
    Object.assign(this, { terrain, shade, image, start: null, goal: null, route: null, ranges: [], mission: null,
                          waypoints: [], end: null });
    this.zoom = { k: 1, tx: 0, ty: 0 };
    this.draw();
  }

  // The terrain's bounds fitted into the canvas below the title's strip (css px), margins kept: {s0, ox0, oy0}.
  fitted() {
    const w = this.canvas.clientWidth, h = this.canvas.clientHeight, top = this.strip;
    const [xmin, ymin, xmax, ymax] = this.terrain.bounds_m;
    const s0 = Math.min((w - 2 * MARGIN) / (xmax - xmin), (h - top - 2 * MARGIN) / (ymax - ymin));
    return { s0, ox0: (w - s0 * (xmax - xmin)) / 2, oy0: top + (h - top - s0 * (ymax - ymin)) / 2, w, h };
  }

  // The fitted transform with the zoom and pan applied.
  layout() {
    if (!this.terrain) return null;
    const { s0, ox0, oy0, w, h } = this.fitted();
    const { k, tx, ty } = this.zoom;
    const [xmin, , , ymax] = this.terrain.bounds_m;
    return { s: k * s0, ox: k * ox0 + tx, oy: k * oy0 + ty, xmin, ymax, w, h, k, top: this.strip };
  }

  maxZoom() {
    if (!this.terrain) return 1;
    return Math.max(1, Math.min(...this.terrain.shape) / MIN_CELLS_IN_VIEW);
  }

  // Keep KEEP_PX of the terrain (or all of it, when smaller) in view, so that it cannot be panned out of sight.
  clampPan() {
    const { s0, ox0, oy0, w, h } = this.fitted();
    const z = this.zoom;
    const [xmin, ymin, xmax, ymax] = this.terrain.bounds_m;
    const W = z.k * s0 * (xmax - xmin), H = z.k * s0 * (ymax - ymin);
    const kx = Math.min(KEEP_PX, W), ky = Math.min(KEEP_PX, H);
    z.tx = Math.min(w - kx - z.k * ox0, Math.max(kx - W - z.k * ox0, z.tx));
    z.ty = Math.min(h - ky - z.k * oy0, Math.max(ky - H - z.k * oy0, z.ty));
  }

  // Zoom by `factor` about the canvas point (cx, cy) [css px] (default: the centre), which stays put.
  zoomAt(factor, cx = this.canvas.clientWidth / 2, cy = this.canvas.clientHeight / 2) {
    if (!this.terrain || !(factor > 0)) return;
    const z = this.zoom;
    const k = Math.min(this.maxZoom(), Math.max(1, z.k * factor));
    const f = k / z.k;
    z.tx = cx - f * (cx - z.tx);
    z.ty = cy - f * (cy - z.ty);
    z.k = k;
    if (k === 1) Object.assign(z, { tx: 0, ty: 0 });
    this.clampPan();
    this.draw();
  }

  panBy(dx, dy) {
    if (!this.terrain) return;
    this.zoom.tx += dx;
    this.zoom.ty += dy;
    this.clampPan();
    this.draw();
  }

  resetView() {
    this.zoom = { k: 1, tx: 0, ty: 0 };
    this.draw();
  }

  toCanvas(x, y) {
    const v = this.view;
    return [v.ox + (x - v.xmin) * v.s, v.oy + (v.ymax - y) * v.s];
  }

  // Map coordinates [m] of a point of the page (clientX, clientY), or null off the terrain.
  toMap(clientX, clientY) {
    if (!this.view) return null;
    const box = this.canvas.getBoundingClientRect();
    const v = this.view;
    if (clientY - box.top < v.top) return null;  // the title's strip: no map there
    const x = v.xmin + (clientX - box.left - v.ox) / v.s;
    const y = v.ymax - (clientY - box.top - v.oy) / v.s;
    const [xmin, ymin, xmax, ymax] = this.terrain.bounds_m;
    if (!(x >= xmin && x <= xmax && y >= ymin && y <= ymax)) return null;
    return { x, y };
  }

  // The page point (clientX, clientY) of map coordinates [m].
  toClient(x, y) {
    const box = this.canvas.getBoundingClientRect();
    const [cx, cy] = this.toCanvas(x, y);
    return { x: box.left + cx, y: box.top + cy };
  }

  // The waypoint (its index), the start ("start") or a mission's end ("end") drawn under the page point (clientX, clientY), the nearest
  // within `radius` css px; null when none is.
  pointAt(clientX, clientY, radius = 11) {
    if (!this.view) return null;
    const box = this.canvas.getBoundingClientRect();
    const px = clientX - box.left, py = clientY - box.top;
    if (py < this.view.top) return null;
    let best = null, bestD = radius;
    const consider = (which, p) => {
      const [cx, cy] = this.toCanvas(p.x, p.y);
      const d = Math.hypot(cx - px, cy - py);
      if (d <= bestD) { best = which; bestD = d; }
    };
    if (this.start) consider("start", this.start);
    if (this.end) consider("end", this.end);
    this.waypoints.forEach((w, i) => consider(i, w));
    return best;
  }

  // The cell (row, col) under map coordinates, or null.
  cellAt(x, y) {
    if (!this.terrain) return null;
    const [xmin, ymin, xmax, ymax] = this.terrain.bounds_m;
    const [rows, cols] = this.terrain.shape;
    const col = Math.min(cols - 1, Math.floor(((x - xmin) / (xmax - xmin)) * cols));
    const row = Math.min(rows - 1, Math.floor(((ymax - y) / (ymax - ymin)) * rows));
    return row >= 0 && col >= 0 ? { row, col } : null;
  }

  draw() {
    const dpr = window.devicePixelRatio || 1;
    const c = this.canvas, ctx = this.ctx;
    const w = c.clientWidth, h = c.clientHeight;
    if (c.width !== Math.round(w * dpr) || c.height !== Math.round(h * dpr)) {
      c.width = Math.max(1, Math.round(w * dpr));
      c.height = Math.max(1, Math.round(h * dpr));
    }
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.fillStyle = "#e9ecee";
    ctx.fillRect(0, 0, w, h);
    this.strip = this.title ? titleStrip(w) : 0;
    this.view = this.layout();
    if (!this.view || !(this.view.s > 0)) return;
    ctx.save();
    ctx.beginPath();
    ctx.rect(0, this.strip, w, h - this.strip);
    ctx.clip();  // the map, below the title's strip
    this.drawTerrain(ctx);
    for (const { layer } of this.ranges) this.drawRange(ctx, layer);
    for (const contour of this.contours) this.drawContour(ctx, contour);
    if (this.route) this.drawRoute(ctx, this.route);
    const legs = this.mission ? this.drawMission(ctx, this.mission) : [];
    const markers = this.drawPoints(ctx);
    ctx.restore();
    const scale = this.drawScaleBar(ctx);
    const legend = this.drawLegend(ctx, [scale, ...markers]);
    const title = this.drawTitle(ctx);
    this.boxes = { legend, title, scale, markers, legs };
    c.dataset.zoom = String(this.zoom.k);
  }

  // Where a box of w x h [css px] goes: the first of `spots` ({x, y}) that is inside the canvas and meets none of
  // `avoid` (then none of `mustAvoid` only, when each spot meets one of `avoid`); null when none is free.
  place(w, h, spots, mustAvoid, avoid = []) {
    const { w: cw, h: ch } = this.view;
    const boxes = spots.map(({ x, y }) => ({ x, y, w, h }))
      .filter((b) => b.x >= 0 && b.y >= 0 && b.x + b.w <= cw && b.y + b.h <= ch)
      .filter((b) => !mustAvoid.some((o) => o && intersects(b, o)));
    return boxes.find((b) => !avoid.some((o) => intersects(b, o))) || boxes[0] || null;
  }

  drawTerrain(ctx) {
    const [bx0, by0, bx1, by1] = this.terrain.bounds_m;
    const [x0, y0] = this.toCanvas(bx0, by1), [x1, y1] = this.toCanvas(bx1, by0);
    ctx.save();
    ctx.fillStyle = "#fff";
    ctx.fillRect(x0, y0, x1 - x0, y1 - y0);
    if (this.image && this.shade) {
      const [ix0, iy0, ix1, iy1] = this.shade.image_bounds_m;
      const [px0, py0] = this.toCanvas(ix0, iy1), [px1, py1] = this.toCanvas(ix1, iy0);
      ctx.beginPath();
      ctx.rect(x0, y0, x1 - x0, y1 - y0);
      ctx.clip();
      ctx.imageSmoothingEnabled = false;  // one block per cell, as the planner sees it
      ctx.drawImage(this.image, px0, py0, px1 - px0, py1 - py0);
    }
    ctx.restore();
    ctx.strokeStyle = "rgba(0,0,0,0.35)";
    ctx.lineWidth = 1;
    ctx.strokeRect(x0 - 0.5, y0 - 0.5, x1 - x0 + 1, y1 - y0 + 1);
  }

  drawRange(ctx, layer) {
    const [bx0, by0, bx1, by1] = this.terrain.bounds_m;
    const [x0, y0] = this.toCanvas(bx0, by1), [x1, y1] = this.toCanvas(bx1, by0);
    ctx.save();
    ctx.imageSmoothingEnabled = false;
    ctx.drawImage(layer.image, x0, y0, x1 - x0, y1 - y0);
    const sx = (x1 - x0) / layer.cols, sy = (y1 - y0) / layer.rows;
    ctx.strokeStyle = layer.style.colour;
    ctx.lineWidth = 2;
    ctx.lineCap = "square";
    ctx.beginPath();
    for (const [r0, c0, r1, c1] of layer.runs) {
      ctx.moveTo(x0 + c0 * sx, y0 + r0 * sy);
      ctx.lineTo(x0 + c1 * sx, y0 + r1 * sy);
    }
    ctx.stroke();
    ctx.restore();
  }

  // A probability contour (a Monte Carlo range's line at one level): its rings stroked, dashed, over the range.
  drawContour(ctx, contour) {
    ctx.save();
    ctx.beginPath();
    for (const ring of contour.rings) {
      ring.forEach(([x, y], i) => {
        const [cx, cy] = this.toCanvas(x, y);
        if (i === 0) ctx.moveTo(cx, cy);
        else ctx.lineTo(cx, cy);
      });
      ctx.closePath();
    }
    ctx.setLineDash([6, 3]);
    ctx.lineWidth = 2.5;
    ctx.strokeStyle = contour.colour;
    ctx.stroke();
    ctx.restore();
  }

  cotRange(route) {
    const cot = (route.profile ? route.profile.segment_cot : []).filter((v) => v !== null && Number.isFinite(v));
    if (!cot.length) return [0, 1];
    let lo = Math.min(...cot), hi = Math.max(...cot);
    if (hi - lo < 1e-9 * Math.max(1, Math.abs(hi))) { lo -= 0.05; hi += 0.05; }
    return [lo, hi];
  }

  drawRoute(ctx, route) {
    const p = route.profile;
    if (!p || p.x_m.length < 1) return;
    const pts = p.x_m.map((x, i) => this.toCanvas(x, p.y_m[i]));
    const [lo, hi] = this.cotRange(route);
    ctx.save();
    ctx.lineCap = "round";
    ctx.lineJoin = "round";
    ctx.strokeStyle = "#000";
    ctx.lineWidth = 5.5;
    ctx.beginPath();
    pts.forEach(([x, y], i) => (i ? ctx.lineTo(x, y) : ctx.moveTo(x, y)));
    ctx.stroke();
    ctx.lineWidth = 3.2;
    for (let i = 0; i + 1 < pts.length; i++) {
      const cot = p.segment_cot[i];
      ctx.strokeStyle = cot === null ? "#9aa0a6" : rampColour(PLASMA, (cot - lo) / (hi - lo));
      ctx.beginPath();
      ctx.moveTo(...pts[i]);
      ctx.lineTo(...pts[i + 1]);
      ctx.stroke();
    }
    ctx.restore();
  }

  // A mission's legs: each a line (white casing, the leg's colour), then its number in a small box at the vertex
  // half way along it. The number boxes [css px], named "leg N".
  drawMission(ctx, mission) {
    const lines = mission.legs.map((leg) => {
      const p = leg.profile;
      return p && p.x_m.length ? p.x_m.map((x, k) => this.toCanvas(x, p.y_m[k])) : [];
    });
    ctx.save();
    ctx.lineCap = "round";
    ctx.lineJoin = "round";
    lines.forEach((pts, i) => {
      if (!pts.length) return;
      for (const [colour, width] of [["#fff", 6], [legColour(i), 3]]) {
        ctx.strokeStyle = colour;
        ctx.lineWidth = width;
        ctx.beginPath();
        pts.forEach(([x, y], k) => (k ? ctx.lineTo(x, y) : ctx.moveTo(x, y)));
        ctx.stroke();
      }
    });
    ctx.restore();
    const boxes = [];
    ctx.font = "bold 11px system-ui, sans-serif";
    mission.legs.forEach((leg, i) => {
      const pts = lines[i];
      if (!pts.length) return;
      const d = leg.profile.distance_m;
      const half = (d[d.length - 1] || 0) / 2;
      let k = d.findIndex((v) => v !== null && v >= half);
      if (k < 0) k = Math.floor(pts.length / 2);
      const [x, y] = pts[k];
      const text = String(leg.leg);
      const w = Math.ceil(ctx.measureText(text).width) + 8, h = 15;
      const box = { x: x - w / 2, y: y - h / 2, w, h, name: `leg ${leg.leg}` };
      ctx.fillStyle = "#fff";
      ctx.strokeStyle = legColour(i);
      ctx.lineWidth = 2;
      ctx.beginPath();
      ctx.rect(box.x, box.y, w, h);
      ctx.fill();
      ctx.stroke();
      ctx.fillStyle = legColour(i);
      ctx.textAlign = "center";
      ctx.textBaseline = "middle";
      ctx.fillText(text, x, y + 0.5);
      boxes.push(box);
    });
    return boxes;
  }

  // A waypoint: a white disc with its visit number (its letter before a plan; grey with its letter when
  // dropped; a red ring when the service named it in an error), its letter beside it once numbered. Its box.
  waypointMarker(ctx, [x, y], w) {
    const r = 9;
    ctx.save();
    ctx.fillStyle = w.dropped ? DROPPED_COLOUR : "#fff";
    ctx.strokeStyle = w.error ? "#d62728" : w.dropped ? "#5b6670" : "#111";
    ctx.lineWidth = w.error ? 3 : 1.6;
    ctx.setLineDash(w.dropped ? [3, 2] : []);
    ctx.beginPath();
    ctx.arc(x, y, r, 0, 2 * Math.PI);
    ctx.fill();
    ctx.stroke();
    ctx.setLineDash([]);
    ctx.font = "bold 11px system-ui, sans-serif";
    ctx.textAlign = "center";
    ctx.textBaseline = "middle";
    ctx.fillStyle = w.dropped ? "#fff" : "#111";
    const numbered = w.visit !== null && w.visit !== undefined;
    ctx.fillText(numbered ? String(w.visit) : w.label, x, y + 0.5);
    let box = { x: x - r - 2, y: y - r - 2, w: 2 * r + 4, h: 2 * r + 4 };
    if (numbered) {  // the letter, as in the list
      ctx.font = "10px system-ui, sans-serif";
      ctx.textAlign = "left";
      ctx.lineWidth = 3;
      ctx.strokeStyle = "#fff";
      ctx.strokeText(w.label, x + r + 1, y - r + 1);
      ctx.fillStyle = "#111";
      ctx.fillText(w.label, x + r + 1, y - r + 1);
      box = { ...box, w: box.w + ctx.measureText(w.label).width + 2 };
    }
    ctx.restore();
    return box;
  }

  // Draw a marker; its box [css px] (what the legend and the title keep clear of).
  marker(ctx, [x, y], shape, fill, stroke, size = 7) {
    const r = (shape === "star" ? 1.25 * size : size) + 2;
    const box = { x: x - r, y: y - r, w: 2 * r, h: 2 * r, shape };
    ctx.save();
    ctx.fillStyle = fill;
    ctx.strokeStyle = stroke;
    ctx.lineWidth = 1.6;
    ctx.beginPath();
    if (shape === "circle") {
      ctx.arc(x, y, size, 0, 2 * Math.PI);
    } else if (shape === "star") {
      for (let k = 0; k < 10; k++) {
        const r = k % 2 ? size * 0.45 : size * 1.25, a = -Math.PI / 2 + (k * Math.PI) / 5;
        k ? ctx.lineTo(x + r * Math.cos(a), y + r * Math.sin(a)) : ctx.moveTo(x + r * Math.cos(a), y + r * Math.sin(a));
      }
      ctx.closePath();
    } else if (shape === "diamond") {
      ctx.moveTo(x, y - size); ctx.lineTo(x + size, y); ctx.lineTo(x, y + size); ctx.lineTo(x - size, y);
      ctx.closePath();
    } else if (shape === "square") {
      ctx.rect(x - size * 0.8, y - size * 0.8, size * 1.6, size * 1.6);
    } else if (shape === "cross") {
      const s = size * 0.8;
      ctx.lineWidth = 4;
      ctx.strokeStyle = "#fff";
      ctx.moveTo(x - s, y - s); ctx.lineTo(x + s, y + s); ctx.moveTo(x + s, y - s); ctx.lineTo(x - s, y + s);
      ctx.stroke();
      ctx.lineWidth = 2.2;
      ctx.strokeStyle = fill;
      ctx.beginPath();
      ctx.moveTo(x - s, y - s); ctx.lineTo(x + s, y + s); ctx.moveTo(x + s, y - s); ctx.lineTo(x - s, y + s);
      ctx.stroke();
      ctx.restore();
      return box;
    }
    ctx.fill();
    ctx.stroke();
    ctx.restore();
    return box;
  }

  // The markers (farthest points, battery points, start, goal, a mission's end and waypoints); their boxes, named, in css px.
  drawPoints(ctx) {
    const boxes = [];
    const add = (name, box) => boxes.push({ ...box, name });
    for (const { answer, layer } of this.ranges) {
      if (answer.farthest) {
        add(`farthest ${layer.style.label}`, this.marker(ctx, this.toCanvas(answer.farthest.x, answer.farthest.y),
                                                        "cross", layer.style.colour, "#fff"));
      }
    }
    const battery = (use, suffix, last) => {
      if (!use) return;
      for (const [name, where, shape] of [["no return", use.point_of_no_return, "diamond"],
        ["runs out", use.runs_out_at, "square"]]) {
        if (where && where.index !== last) {
          add(`${name}${suffix}`, this.marker(ctx, this.toCanvas(where.x, where.y), shape, "#ffdd00", "#000"));
        }
      }
    };
    if (this.route) battery(this.route.battery, "", null);
    // a mission's legs: a point of no return inside a leg (not at its end, where the next leg takes over)
    if (this.mission) for (const leg of this.mission.legs) battery(leg.battery, ` leg ${leg.leg}`, leg.vertices - 1);
    if (this.start) {
      const ranging = this.ranges.length > 0 && !this.route;
      add("start", this.marker(ctx, this.toCanvas(this.start.x, this.start.y), "circle", ranging ? "#fff" : "#2ca02c",
                               ranging ? RANGE_STYLE.oneWay.colour : "#000"));
    }
    if (this.goal) add("goal", this.marker(ctx, this.toCanvas(this.goal.x, this.goal.y), "star", "#d62728", "#000"));
    if (this.end) add("end", this.marker(ctx, this.toCanvas(this.end.x, this.end.y), "star", "#d62728", "#000"));
    for (const w of this.waypoints) {
      boxes.push({ ...this.waypointMarker(ctx, this.toCanvas(w.x, w.y), w), name: `waypoint ${w.label}`,
                   visit: w.visit === undefined ? null : w.visit, dropped: Boolean(w.dropped), error: Boolean(w.error) });
    }
    return this.inView(boxes);
  }

  // The boxes (or their parts) that are in view: on the canvas, below the title's strip.
  inView(boxes) {
    const { w, h, top } = this.view;
    return boxes.filter((b) => b.x + b.w > 0 && b.y + b.h > top && b.x < w && b.y < h)
      .map((b) => (b.y >= top ? b : { ...b, y: top, h: b.h - (top - b.y) }));
  }

  box(ctx, x, y, w, h) {
    ctx.fillStyle = "rgba(255,255,255,0.86)";
    ctx.strokeStyle = "rgba(0,0,0,0.25)";
    ctx.lineWidth = 1;
    ctx.beginPath();
    ctx.rect(x + 0.5, y + 0.5, w, h);
    ctx.fill();
    ctx.stroke();
  }

  drawScaleBar(ctx) {
    const v = this.view;
    const [xmin, , xmax] = this.terrain.bounds_m;
    const visible = Math.min(xmax - xmin, (v.w - 2 * MARGIN) / v.s);
    const target = visible / 5;
    const k = 10 ** Math.floor(Math.log10(target));
    const length = [5, 2, 1].map((m) => m * k).find((len) => len <= target) || k;
    const px = length * v.s;
    const x = MARGIN + 6, y = v.h - MARGIN - 10;
    ctx.font = "11px system-ui, sans-serif";
    const label = fmtLength(length).replace(/\.?0+ /, " ");
    this.box(ctx, x - 6, y - 20, Math.max(px, ctx.measureText(label).width) + 12, 26);
    ctx.fillStyle = "#111";
    ctx.fillRect(x, y, px, 4);
    ctx.fillStyle = "#fff";
    ctx.fillRect(x + px / 2, y + 1, px / 2 - 1, 2);
    ctx.fillStyle = "#111";
    ctx.textAlign = "left";
    ctx.textBaseline = "alphabetic";
    ctx.fillText(label, x, y - 5);
    return { x: x - 6, y: y - 20, w: Math.max(px, ctx.measureText(label).width) + 13, h: 27 };
  }

  legendRows() {
    const rows = [];
    const shade = this.shade;
    if (shade) {
      const [lo, hi] = shade.height_range_m;
      rows.push({ kind: "ramp", stops: shade.ramp, text: `height ${fmtHeight(lo)} – ${fmtHeight(hi)}` });
    }
    if (this.route && this.route.profile && this.route.profile.segment_cot.length) {
      const [lo, hi] = this.cotRange(this.route);
      rows.push({ kind: "ramp", stops: PLASMA, text: `COT ${fmtNumber(lo, 3)} – ${fmtNumber(hi, 3)}` });
    }
    for (const { answer, layer } of this.ranges) {
      rows.push({ kind: "swatch", style: { colour: layer.style.colour, fill: rangeFill(layer.style) },
                  text: `${layer.style.label}: ${fmtArea(answer.area_m2)}` });
    }
    for (const contour of this.contours) {
      rows.push({ kind: "swatch", style: { colour: contour.colour, fill: "rgba(255, 255, 255, 0)" }, text: contour.text });
    }
    const veiled = this.ranges.find(({ layer }) => layer.style.beyond);
    if (veiled) {
      const st = veiled.layer.style;
      rows.push({ kind: "swatch", style: { colour: "#333", fill: rangeFill(st, true) }, text: st.beyond.label });
    }
    if (this.waypoints.some((w) => w.dropped)) {
      rows.push({ kind: "swatch", style: { colour: "#5b6670", fill: DROPPED_COLOUR }, text: "dropped waypoint" });
    }
    if (this.terrain && this.terrain.passable_fraction < 1 && shade) {
      rows.push({ kind: "swatch", style: { colour: "#333", fill: shade.impassable_colour }, text: "impassable" });
    }
    return rows;
  }

  // The legend in the first corner (top right, top left, bottom right, bottom left above the scale bar) where it
  // hides no marker; its box.
  drawLegend(ctx, avoid) {
    const rows = this.legendRows();
    if (!rows.length) return null;
    ctx.font = "11px system-ui, sans-serif";
    const rampW = 56, pad = 6, lineH = 17;
    const width = Math.ceil(pad * 2 + rampW + 6 + Math.max(...rows.map((r) => ctx.measureText(r.text).width)));
    const height = pad * 2 + rows.length * lineH - 4;
    const { w, h, top } = this.view;
    const [scale, ...markers] = avoid;
    const spot = this.place(width + 1, height + 1, [
      { x: w - MARGIN - width, y: top + MARGIN }, { x: MARGIN, y: top + MARGIN },
      { x: w - MARGIN - width, y: h - MARGIN - height }, { x: MARGIN, y: scale.y - 6 - height },
    ], [scale], markers) || { x: w - MARGIN - width, y: top + MARGIN };
    const { x, y } = spot;
    this.box(ctx, x, y, width, height);
    rows.forEach((row, i) => {
      const ry = y + pad + i * lineH;
      if (row.kind === "ramp") {
        ctx.fillStyle = gradient(ctx, x + pad, ry, rampW, row.stops);
        ctx.fillRect(x + pad, ry + 2, rampW, 9);
      } else {
        const st = row.style;
        ctx.fillStyle = "#fff";  // the fill as over a white map: a veil or a tint reads as on the map
        ctx.fillRect(x + pad, ry + 1, rampW, 11);
        ctx.fillStyle = st.fill;
        ctx.fillRect(x + pad, ry + 1, rampW, 11);
        ctx.strokeStyle = st.colour;
        ctx.lineWidth = 2;
        ctx.strokeRect(x + pad + 1, ry + 2, rampW - 2, 9);
      }
      ctx.fillStyle = "#111";
      ctx.textAlign = "left";
      ctx.textBaseline = "middle";
      ctx.fillText(row.text, x + pad + rampW + 6, ry + 7);
    });
    return { x, y, w: width + 1, h: height + 1, rows: rows.map((r) => r.text) };
  }

  // The title, in its strip along the canvas's top (outside the map): wrapped at its commas into the strip's
  // lines, the last shortened with an ellipsis if it must be. Its box, the strip's.
  drawTitle(ctx) {
    if (!this.title) return null;
    const { w: cw } = this.view;
    const h = this.strip, room = cw - 2 * MARGIN, n = Math.round((h - TITLE_PAD) / TITLE_LINE);
    ctx.font = "12px system-ui, sans-serif";
    const fits = (line) => ctx.measureText(line).width <= room;
    const lines = [];
    for (const part of this.title.split("\n").join(", ").split(/(?<=,) /)) {
      const last = lines.length - 1;
      if (last >= 0 && fits(`${lines[last]} ${part}`)) lines[last] = `${lines[last]} ${part}`;
      else lines.push(part);
    }
    if (lines.length > n) lines.splice(n - 1, lines.length, lines.slice(n - 1).join(" "));
    const shown = lines.map((line) => {
      if (fits(line)) return line;
      let cut = line;
      while (cut.length > 1 && !fits(`${cut}…`)) cut = cut.slice(0, -1);
      return `${cut}…`;
    });
    ctx.fillStyle = "#f6f7f8";
    ctx.fillRect(0, 0, cw, h);
    ctx.fillStyle = "#d5dade";
    ctx.fillRect(0, h - 1, cw, 1);
    ctx.fillStyle = "#111";
    ctx.textAlign = "left";
    ctx.textBaseline = "top";
    shown.forEach((l, i) => ctx.fillText(l, MARGIN, TITLE_PAD / 2 + 1 + i * TITLE_LINE));
    return { x: 0, y: 0, w: cw, h, text: shown.join("\n") };
  }
}

