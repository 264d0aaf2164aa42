// hexcot's web page: pick a terrain and a robot, click a start and a goal (or a start in range mode, or a start and
// waypoints in mission mode), and see what the service answers (POST /route, POST /range, POST /mission) drawn
// over the terrain's hillshade; add a robot (POST /robots)
// and follow its table's build (GET /robots/{id}). Only this service's own endpoints are called, each with the
// access token pasted under "Access token" (Authorization: Bearer; kept in sessionStorage for this tab) when one
// is set. Nothing here is inline in the HTML: the service's Content-Security-Policy allows scripts and styles from
// its own files only. For tests and for the curious, the last request bodies are kept in data-request
// attributes and every total shown carries its exact value in data-value; <body data-state data-seq> tells
// when the page is busy and counts finished actions.

import { drawProfile, profileClientX, profileIndexAt } from "./chart.js";
import { fmtArea, fmtDuration, fmtHeight, fmtLength, fmtNumber, fmtPercent, si } from "./format.js";
import { MapView, RANGE_STYLE, legColour, rangeFill, rangeLayer } from "./map.js";
import { decodeGreyPng } from "./png.js";
import { lonLatToUtm, utmToLonLat, utmZone } from "./utm.js";

const $ = (id) => document.getElementById(id);
const DEFAULT_TERRAIN = "switchback_hill";

// ---- the API ------------------------------------------------------------------------------------------------

class ApiProblem extends Error {
  constructor(code, message, { reason = null, field = null, status = 0 } = {}) {
    super(message);
    Object.assign(this, { code, reason, field, status });
  }
}

const TITLES = {
  no_route: "No route",
  invalid_input: "Invalid input",
  out_of_terrain: "Outside the terrain",
  not_found: "Not found",
  bad_terrain: "Unreadable terrain",
  too_large: "Too large",
  over_limit: "Over the limit",
  robot_not_ready: "Robot not ready",
  unauthorized: "Access token needed",
  forbidden: "Not allowed",
  rate_limited: "Too many requests",
  storage_full: "Storage full",
  terrain_corrupt: "Terrain damaged",
  name_taken: "Name taken",
  queue_full: "Build queue full",
  internal: "Server error",
  network: "No answer",
};

const REASONS = {
  blocked: "the goal cannot be reached from the start",
  too_steep: "every way there is too steep for the robot",
  too_steep_to_stand: "every way there crosses ground too steep to stand on (the robot slides there)",
  start_impassable: "the start is on an impassable cell",
  goal_impassable: "the goal is on an impassable cell",
  waypoint_impassable: "a waypoint is on an impassable cell",
  waypoint_unreachable: "a waypoint cannot be reached from the start, or the start from it",
};

// A no_route reason as REASONS knows it: POST /mission says "waypoints[i]_impassable" for a waypoint on a hole.
function reasonOf(reason) {
  return /^waypoints\[\d+\]_impassable$/.test(reason || "") ? "waypoint_impassable" : reason;
}

// ---- the access token: sessionStorage "hexcot.token" (this tab only; /static/docs.js reads it too) ----------

const TOKEN_KEY = "hexcot.token";

function storedToken() {
  try {
    return window.sessionStorage.getItem(TOKEN_KEY) || "";
  } catch (err) {
    return "";  // storage disabled: no token
  }
}

function storeToken(token) {
  try {
    if (token) window.sessionStorage.setItem(TOKEN_KEY, token);
    else window.sessionStorage.removeItem(TOKEN_KEY);
  } catch (err) {
    // storage disabled: the token is not kept
  }
}

// The headers of every request: the token's Authorization when one is set, and `extra`.
function headersWith(extra = {}) {
  const token = storedToken();
  return token ? { ...extra, authorization: `Bearer ${token}` } : { ...extra };
}

// ---- the API ------------------------------------------------------------------------------------------------

async function send(path, init = {}) {
  try {
    return await fetch(path, { ...init, headers: headersWith(init.headers) });
  } catch (err) {
    throw new ApiProblem("network", "the service did not answer (is `hexcot serve` still running?)");
  }
}

function problemOf(response, data) {
  const e = data && data.error ? data.error : { code: `http_${response.status}`, message: `HTTP ${response.status}` };
  return new ApiProblem(e.code, e.message, { reason: e.reason, field: e.field, status: response.status });
}

async function api(path, { method = "GET", json = undefined, form = undefined } = {}) {
  const response = await send(path, {
    method,
    headers: json === undefined ? {} : { "content-type": "application/json" },
    body: form !== undefined ? form : json === undefined ? undefined : JSON.stringify(json),
  });
  let data = null;
  try {
    data = await response.json();
  } catch (err) {
    data = null;
  }
  if (!response.ok) throw problemOf(response, data);
  if (data === null) throw new ApiProblem("internal", `${path}: the answer is not JSON`);
  return data;
}

// An image of the service, fetched like any request (so with the token) and decoded from its bytes.
async function apiImage(path) {
  const response = await send(path);
  if (!response.ok) {
    let data = null;
    try {
      data = await response.json();
    } catch (err) {
      data = null;
    }
    throw problemOf(response, data);
  }
  const url = URL.createObjectURL(await response.blob());
  const image = new Image();
  image.src = url;
  try {
    await image.decode();
  } finally {
    URL.revokeObjectURL(url);  // decoded: the image keeps its pixels
  }
  return image;
}

// ---- state ------------------------------------------------------------------------------------------------

const state = {
  terrains: [],
  surfaces: [],
  robots: [],        // GET /robots
  robot: null,       // the picked robot's id
  terrain: null,     // GET /terrains/{id}
  shade: null,       // GET /terrains/{id}/hillshade.json
  heights: null,     // GET /terrains/{id}/heights, decoded: {terrain, levels, offset_m, level_m, cols}
  utm: null,         // {zone, south} when the terrain's CRS is WGS 84 / UTM (lon/lat shown and accepted)
  mode: "route",
  start: null,       // {x, y} [m] or {row, col}, as sent
  goal: null,
  route: null,       // the last POST /route answer for the current points and settings
  routeKey: null,
  ranges: null,      // [{answer, layer}] one way, out and back
  rangeKey: null,
  waypoints: [],     // a mission's waypoints, {x, y} [m] or {row, col}, as sent (A, B, ... in this order)
  priorities: [],    // each waypoint's priority as typed (a string; "1" when added), beside `waypoints`
  end: null,         // a mission's end point ({x, y} or {row, col}), sent with "end here"
  mission: null,     // the last POST /mission answer; shown only while missionKey is the page's current body
  missionKey: null,
  missionError: null, // {waypoints, index}: the waypoint the service's error named, and the waypoints then
  seq: 0,            // the latest action started; answers to older ones are dropped
  done: 0,
  pending: 0,
  lastOk: true,
};

const map = new MapView($("map"));

function begin() {
  state.pending++;
  $("busy").hidden = false;
  document.body.dataset.state = "busy";
  return ++state.seq;
}

function end(seq, ok) {
  state.pending--;
  if (seq === state.seq) state.lastOk = ok;
  if (!state.pending) {
    $("busy").hidden = true;
    document.body.dataset.state = state.lastOk ? "ready" : "error";
  }
  document.body.dataset.seq = String(++state.done);
}

// ---- messages ---------------------------------------------------------------------------------------------

function showMessage(kind, title, text, code = "") {
  const box = $("message");
  box.className = `message ${kind}`;
  box.dataset.code = code;
  delete box.dataset.waypoints;  // set by a mission's error naming a waypoint
  delete box.dataset.field;  // set by a setting the page refuses itself
  const strong = document.createElement("strong");
  strong.textContent = title;
  box.replaceChildren(strong, document.createTextNode(` ${text}`));
  box.hidden = false;
}

function clearMessage() {
  const box = $("message");
  box.hidden = true;
  box.dataset.code = "";
  box.replaceChildren();
}

function showProblem(err, what = "") {
  if (!(err instanceof ApiProblem)) {
    console.error(err);
    showMessage("error", "Error", `${what}${err && err.message ? err.message : String(err)}`, "page");
    return;
  }
  let title = TITLES[err.code] || `Error (${err.code})`;
  if (err.code === "no_route" && REASONS[reasonOf(err.reason)]) title += `: ${REASONS[reasonOf(err.reason)]}.`;
  let text = `${what}${err.message}`;
  if (err.status === 401 || err.status === 403) {
    $("access").open = true;  // where a token is pasted
    if (err.status === 401) text += storedToken() ? " (check the access token above)" : " (paste one under Access token)";
  }
  showMessage("error", title, text, err.code);
}

// ---- the query from the form --------------------------------------------------------------------------------

function numberOf(input) {
  const text = input.value.trim();
  return text === "" ? null : Number(text);
}

function surfaceSpec() {
  const choice = $("surface").value;
  if (choice === "") return undefined;  // the terrain's layers if it has them, else the 'paper' surface
  if (choice === "layers") return { layers: true };
  if (choice === "custom") return { mu: numberOf($("mu")), k_s: numberOf($("k_s")) };
  return { preset: choice };
}

// A number input's value: null when empty, NaN when the browser cannot read it (sent as null, which the service
// refuses naming the field).
function typedNumber(input) {
  if (input.validity && input.validity.badInput) return NaN;
  return numberOf(input);
}

// The battery: its capacity, and the usable fraction and efficiency when they are not the service's defaults
// (each input's initial value, which the browser test checks against the service's schema). A bad fraction is
// sent as typed: the service's refusal names the field.
function batterySpec() {
  const wh = numberOf($("battery"));
  if (wh === null) return undefined;
  const spec = { capacity_wh: wh };
  for (const key of ["usable_fraction", "efficiency"]) {
    const input = $(key);
    const v = typedNumber(input);
    if (v === null || v === Number(input.defaultValue)) continue;
    spec[key] = Number.isNaN(v) ? null : v;
  }
  return spec;
}

// The electronics' power [W] as typed (the request's idle_power_w, overriding the robot's): undefined when empty
// (the robot's own), NaN when the browser cannot read it.
function idlePowerTyped() {
  const v = typedNumber($("idle_power_w"));
  return v === null ? undefined : v;
}

const IDLE_POWER_MAX_W = 1e4;  // the service's bound (RouteRequest.idle_power_w)

// What is wrong with a request's idle_power_w (null: nothing), in the service's words: the page refuses it
// before asking, naming the field, and sends nothing.
function idlePowerProblem(body) {
  if (!("idle_power_w" in body)) return null;
  const v = body.idle_power_w;
  const name = "'idle_power_w' (electronics [W])";
  if (v === null || !Number.isFinite(v)) return `${name} must be a number of watts (empty: the robot's own)`;
  if (v < 0) return `${name} must be >= 0: ${v}`;
  if (v > IDLE_POWER_MAX_W) return `${name} must be <= ${IDLE_POWER_MAX_W}: ${v}`;
  return null;
}

function common() {
  const body = { terrain: state.terrain.id };
  if (state.robot) body.robot = state.robot;
  const surface = surfaceSpec();
  if (surface) body.surface = surface;
  body.connectivity = Number($("connectivity").value);
  const idle = idlePowerTyped();
  if (idle !== undefined) body.idle_power_w = Number.isNaN(idle) ? null : idle;  // null: refused by the page
  return body;
}

function routeBody() {
  const body = { ...common(), start: state.start, goal: state.goal, objective: $("objective").value };
  if (body.objective === "mix") body.time_cost_w = numberOf($("time_cost_w"));
  const battery = batterySpec();
  if (battery) body.battery = battery;
  return body;
}

function rangeBody(roundTrip) {
  const body = { ...common(), start: state.start, round_trip: roundTrip, raster: "png" };
  const battery = batterySpec();
  if (battery) body.battery = battery;  // without one the service says it is required
  const mc = uncertaintySpec();
  if (mc) body.uncertainty = mc;
  return body;
}

// ---- uncertain friction (Monte Carlo ranges) ------------------------------------------------------------------

// The probability levels a range's contours come at (the service's defaults) and the confidence slider's stops.
const LEVELS = [0.5, 0.9, 0.95];
const CONTOUR_COLOURS = { one_way: "#0b5394", round_trip: "#7a1fa2" };

// The "uncertainty" of a range request: N samples of mu (a normal of the typed sd), or none with 0 samples.
function uncertaintySpec() {
  const samples = numberOf($("mc-samples"));
  if (!(samples > 0)) return undefined;
  const sd = typedNumber($("mc-mu-sd"));
  return { samples, seed: 0, mu_sd: Number.isNaN(sd) ? null : sd };
}

function confidenceLevel() {
  return LEVELS[Number($("mc-confidence").value)] ?? LEVELS[1];
}

// A contour's rings in map metres: as sent for a terrain without a CRS, projected from lon/lat on WGS 84 / UTM;
// null for another CRS (the page cannot project it).
function contourRings(geometry) {
  const t = state.terrain;
  if (t.crs && !state.utm) return null;
  const rings = [];
  for (const polygon of geometry.coordinates) {
    for (const ring of polygon) rings.push(state.utm ? ring.map(([lon, lat]) => lonLatToUtm(lon, lat, state.utm)) : ring);
  }
  return rings;
}

// The map's contours at the chosen confidence: the one-way range's (reached) and the round trip's (reached and
// returned from), from the answers on show.
function rangeContours() {
  if (state.mode !== "range" || !state.ranges) return [];
  const level = confidenceLevel();
  const out = [];
  for (const [i, prefix, what] of [[0, "one_way", "reached"], [1, "round_trip", "back"]]) {
    const c = state.ranges[i].answer.probability_contours?.[String(level)];
    const rings = c ? contourRings(c.geometry) : null;
    if (rings) out.push({ rings, colour: CONTOUR_COLOURS[prefix], text: `${what} with p ≥ ${level}`, prefix, c });
  }
  return out;
}

// A clicked point, rounded to a hundredth of a cell (the request stays readable; the cell is the same).
function roundPoint({ x, y }) {
  const [dx, dy] = state.terrain.cell_size_m;
  const [xmin, ymin, xmax, ymax] = state.terrain.bounds_m;
  const round = (v, cell, lo, hi) => {
    const digits = Math.max(0, Math.min(12, Math.ceil(-Math.log10(cell / 100))));
    return Math.min(hi, Math.max(lo, Number(v.toFixed(digits))));
  };
  return { x: round(x, dx, xmin, xmax), y: round(y, dy, ymin, ymax) };
}

// ---- actions ----------------------------------------------------------------------------------------------

// One request's life: a fresh sequence number, the answer kept only if no newer request started meanwhile, a
// problem shown over the map, and the page drawn again. `fetchAnswer` does the asking; `keep(answer)` stores it;
// `forget()` clears the request's key so that asking again asks the service again.
async function request(fetchAnswer, keep, forget, describe = () => "") {
  const seq = begin();
  let ok = false;
  try {
    const answer = await fetchAnswer();
    if (seq !== state.seq) return;
    keep(answer);
    clearMessage();
    ok = true;
  } catch (err) {
    if (seq !== state.seq) return;
    forget();
    showProblem(err, describe(err));
  } finally {
    if (seq === state.seq) render();
    end(seq, ok);
  }
}

// A setting the page refuses before asking (idlePowerProblem): said in the message area with the field's name,
// nothing sent, and the route and ranges on show (for other settings) taken off. One finished action, ending in
// the error state.
function refuse(text, field) {
  const seq = begin();
  Object.assign(state, { route: null, routeKey: null, ranges: null, rangeKey: null });
  showMessage("error", "Invalid input", text, "invalid_input");
  $("message").dataset.field = field;
  render();
  end(seq, false);
}

async function planRoute() {
  const body = routeBody();
  const bad = idlePowerProblem(body);
  if (bad) return refuse(bad, "idle_power_w");
  const key = JSON.stringify(body);
  if (key === state.routeKey) return render();
  state.routeKey = key;
  state.route = null;
  $("route-totals").dataset.request = key;
  await request(
    () => api("/route", { method: "POST", json: body }),
    (answer) => { state.route = answer; },
    () => { state.routeKey = null; },
  );
}

async function planRange() {
  const bodies = [rangeBody(false), rangeBody(true)];
  const bad = idlePowerProblem(bodies[0]);
  if (bad) return refuse(bad, "idle_power_w");
  const key = JSON.stringify(bodies);
  if (key === state.rangeKey) return render();
  state.rangeKey = key;
  state.ranges = null;
  $("range-totals").dataset.requestOneWay = JSON.stringify(bodies[0]);
  $("range-totals").dataset.requestRoundTrip = JSON.stringify(bodies[1]);
  const styles = [RANGE_STYLE.oneWay, RANGE_STYLE.roundTrip];
  await request(
    async () => {
      const answers = await Promise.all(bodies.map((b) => api("/range", { method: "POST", json: b })));
      const layers = [];
      for (let i = 0; i < answers.length; i++) {
        const decoded = await decodeGreyPng(answers[i].raster.png_base64);
        layers.push({ answer: answers[i], layer: rangeLayer(answers[i].raster, decoded, styles[i]) });
      }
      return layers;
    },
    (layers) => { state.ranges = layers; },
    () => { state.rangeKey = null; },
  );
}

// ---- missions -------------------------------------------------------------------------------------------------

// A waypoint's name on the page: A, B, ... Z, AA, ... by its place in the list (waypoints[i] for the service).
function letter(i) {
  let name = "";
  for (let n = i + 1; n > 0; n = Math.floor((n - 1) / 26)) name = String.fromCharCode(65 + ((n - 1) % 26)) + name;
  return name;
}

// "start", "end", "waypoint I" (the service's names of a leg's ends) as the page names them.
function stopName(name) {
  const m = /^waypoint (\d+)$/.exec(name);
  return m ? letter(Number(m[1])) : name;
}

// How the mission finishes: "start" (return to start), "end" (end here: at the end point) or "open" (at the
// last waypoint visited).
function finish() {
  return document.querySelector('input[name="finish"]:checked').value;
}

// A typed priority as sent: a number, or null (empty or unreadable), which the service refuses naming the field.
function priorityOf(text) {
  const v = text === "" ? NaN : Number(text);
  return Number.isFinite(v) ? v : null;
}

function missionBody() {
  if (!state.terrain || !state.start || !state.waypoints.length) return null;
  if (finish() === "end" && !state.end) return null;
  const body = { ...common(), start: state.start, waypoints: state.waypoints,
                 return_to_start: finish() === "start", order: $("mission-best").checked ? "best" : "given",
                 objective: $("objective").value, profile: true };
  if (finish() === "end") body.end = state.end;
  const priorities = state.priorities.map(priorityOf);
  if (priorities.some((v) => v !== 1)) body.priorities = priorities;  // all 1: the service's default, not sent
  const battery = batterySpec();
  if (battery) body.battery = battery;
  return body;
}

// The mission on show: the last answer, while it answers what the page holds now (waypoints, toggles, settings).
function currentMission() {
  const body = state.mission && missionBody();
  return body && JSON.stringify(body) === state.missionKey ? state.mission : null;
}

// The waypoint an error named, while the waypoints are those it was about (letters move when one is removed).
function missionErrorIndex() {
  const e = state.missionError;
  return e && e.waypoints === JSON.stringify(state.waypoints) ? e.index : null;
}

async function planMission() {
  const body = missionBody();
  if (!body) return;
  const bad = idlePowerProblem(body);
  if (bad) return refuse(bad, "idle_power_w");
  const key = JSON.stringify(body);
  if (key === state.missionKey && state.mission) return render();
  Object.assign(state, { missionKey: key, mission: null, missionError: null });
  $("mission-totals").dataset.request = key;
  await request(
    () => api("/mission", { method: "POST", json: body }),
    (answer) => { state.mission = answer; },
    () => { state.missionKey = null; },
    (err) => {  // an error naming waypoints[i] (or priorities[i]) says which waypoint that is on the page
      const field = (err instanceof ApiProblem && err.field) || "";
      const m = /^(?:waypoints|priorities)\[(\d+)\]$/.exec(field);
      if (!m) return "";
      const i = Number(m[1]);
      state.missionError = { waypoints: JSON.stringify(body.waypoints), index: i };
      // the field once: the service's message may name it already
      return err.message.includes(field) ? `waypoint ${letter(i)}: ` : `waypoint ${letter(i)} (${field}): `;
    },
  );
  if (state.missionError && !$("message").hidden) $("message").dataset.waypoints = state.missionError.waypoints;
}

function addWaypoint(point) {
  state.waypoints = [...state.waypoints, point];
  state.priorities = [...state.priorities, "1"];  // equal priorities unless changed in the list
  render();
}

// Remove a waypoint (its index) or the end point ("end"; "end here" then waits for a new one).
function removePoint(which) {
  if (which === "end") {
    state.end = null;
    showPointInputs();
  } else {
    state.waypoints = state.waypoints.filter((_, k) => k !== which);
    state.priorities = state.priorities.filter((_, k) => k !== which);
  }
  render();
}

// "End here": the mission ends at `point`; the next click adds a waypoint again.
function setEnd(point) {
  state.end = point;
  $("mission-end").checked = true;
  setPick("waypoint");
  showPointInputs();
  render();
}

// Ask the service for what the current mode, points and settings need (nothing when it is already shown). A
// mission is asked for by its button only; a change in between takes the plan off the page until then.
function refresh() {
  if (!state.terrain) return;
  if (state.mode === "route" && state.start && state.goal) return planRoute();
  if (state.mode === "range" && state.start) return planRange();
  render();
}

async function loadTerrain(id) {
  const seq = begin();
  let ok = false;
  try {
    const [terrain, shade] = await Promise.all([api(`/terrains/${encodeURIComponent(id)}`),
      api(`/terrains/${encodeURIComponent(id)}/hillshade.json`)]);
    const image = await apiImage(shade.png_url);
    if (seq !== state.seq) return;
    Object.assign(state, { terrain, shade, start: null, goal: null, route: null, routeKey: null, ranges: null,
                           rangeKey: null, waypoints: [], priorities: [], end: null, mission: null,
                           missionKey: null, missionError: null, heights: null, utm: utmZone(terrain.crs) });
    $("terrain").value = id;
    $("readout").dataset.heights = "";
    loadHeights(terrain.id);
    fillPointKinds();
    const [xmin, ymin, xmax, ymax] = terrain.bounds_m;
    $("map-wrap").style.setProperty("--map-aspect", `${xmax - xmin} / ${ymax - ymin}`);
    fillSurfaces();
    setPick("start");
    map.setTerrain(terrain, shade, image);
    clearMessage();
    ok = true;
  } catch (err) {
    if (seq !== state.seq) return;
    showProblem(err, `terrain ${id}: `);
  } finally {
    if (seq === state.seq) render();
    end(seq, ok);
  }
}

// The heights under the pointer: GET /terrains/{id}/heights, decoded like a range raster (exact 16-bit levels);
// fetched beside the terrain, not waited for (the readout shows the height once it is here).
async function loadHeights(id) {
  try {
    const answer = await api(`/terrains/${encodeURIComponent(id)}/heights`);
    const decoded = await decodeGreyPng(answer.png_base64);
    if (!state.terrain || state.terrain.id !== id) return;
    state.heights = { terrain: id, levels: decoded.levels, offset_m: answer.offset_m, level_m: answer.level_m,
                      cols: answer.shape[1] };
    $("readout").dataset.heights = id;  // whose heights the readout has (for tests)
  } catch (err) {
    console.warn(`heights of ${id}: ${err.message}`);  // the readout goes without them
  }
}

async function upload(event) {
  event.preventDefault();
  const form = $("upload-form");
  const data = new FormData();
  const file = $("upload-file").files[0];
  if (!file) return showMessage("error", "Upload", "choose a terrain file first", "page");
  data.append("file", file, file.name);
  for (const name of ["cell_size", "z_scale", "name"]) {
    const value = form.elements[name].value.trim();
    if (value !== "") data.append(name, value);
  }
  const seq = begin();  // one action, the terrain's loading included
  let ok = false;
  try {
    const record = await api("/terrains", { method: "POST", form: data });
    await loadTerrains(record.id);
    if (state.terrain && state.terrain.id === record.id) {
      showMessage("info", "Uploaded", `${file.name} is terrain ${record.id} (${record.shape[0]} × ${record.shape[1]} ` +
                  "cells).", "uploaded");
      ok = true;
    }
  } catch (err) {
    // the service's message names the file already (as the server cleaned it); say it once
    const named = err instanceof ApiProblem && err.message && err.message.includes(file.name);
    showProblem(err, named ? "" : `${file.name}: `);
  } finally {
    end(seq, ok);
  }
}

async function loadTerrains(select) {
  const list = await api("/terrains");
  state.terrains = list.data;
  const menu = $("terrain");
  menu.replaceChildren(...list.data.map((t) => {
    const option = document.createElement("option");
    option.value = t.id;
    option.textContent = t.kind === "uploaded" ? `${t.name || t.id} (uploaded, ${t.id})` : t.id;
    return option;
  }));
  const known = select && list.data.some((t) => t.id === select);
  const fallback = list.data.some((t) => t.id === DEFAULT_TERRAIN) ? DEFAULT_TERRAIN : list.data.length ? list.data[0].id : null;
  const id = known ? select : fallback;
  if (id) await loadTerrain(id);
  if (select && !known) {
    showMessage("error", "Not found", `terrain '${select}' not found; showing ${id || "nothing"} (the menu lists ` +
                "the terrains).", "terrain_not_found");
    document.body.dataset.state = "error";
  }
}

function fillSurfaces() {
  const menu = $("surface");
  const previous = menu.value;
  const layered = state.terrain && state.terrain.has_surface_layers;
  const options = [["", layered ? "the terrain's own (per-cell layers)" : "default: paper (mu 0.5, k_s 100 N/m)"]];
  for (const s of state.surfaces) options.push([s.name, `${s.name} (mu ${s.mu}, k_s ${fmtNumber(s.k_s_n_per_m)} N/m)`]);
  options.push(["custom", "custom mu and k_s"]);
  menu.replaceChildren(...options.map(([value, text]) => {
    const o = document.createElement("option");
    o.value = value;
    o.textContent = text;
    return o;
  }));
  menu.value = options.some(([v]) => v === previous) ? previous : "";
  $("custom-surface").hidden = menu.value !== "custom";
}


// ---- robots ---------------------------------------------------------------------------------------------------

const sleep = (ms) => new Promise((done) => setTimeout(done, ms));
const BUILDING = new Set(["queued", "building"]);

function tableText(table) {
  switch (table.state) {
    case "ready": return "ready";
    case "building": return `building: ${table.progress.done} of ${table.progress.total} grid points`;
    case "queued": return `queued for building (${table.queue_position || "?"} in the queue)`;
    case "failed": return `its build failed: ${table.reason}`;
    case "corrupt": return `corrupt: ${table.reason}; add it again below to rebuild it`;
    default: return "not built yet: add it again below to build it";
  }
}

function pickedRobot() {
  return state.robots.find((r) => r.id === state.robot) || null;
}

function fillRobots() {
  const menu = $("robot");
  menu.replaceChildren(...state.robots.map((r) => {
    const option = document.createElement("option");
    option.value = r.id;
    option.textContent = r.table.state === "ready" ? r.id : `${r.id} (${r.table.state})`;
    return option;
  }));
  if (!pickedRobot()) state.robot = (state.robots.find((r) => r.default) || state.robots[0] || {}).id || null;
  menu.value = state.robot || "";
  renderRobotInfo();
}

function renderRobotInfo() {
  const dl = $("robot-info");
  dl.replaceChildren();
  const r = pickedRobot();
  if (!r) return;
  const k = r.key_parameters;
  row(dl, "mass", value("robot.mass_kg", k.mass_kg, si(k.mass_kg * 1000, "g", { digits: 3, lo: -3, hi: 3 })));
  row(dl, "legs", value("robot.leg_length_m", k.leg_length_m, fmtLength(k.leg_length_m)), " ",
      sub(`at ${fmtNumber(k.freq_hz)} Hz`));
  row(dl, "nominal", value("robot.nominal_speed_mps", k.nominal_speed_mps, `${fmtNumber(k.nominal_speed_mps, 3)} m/s`));
  const table = sub(tableText(r.table), r.table.state === "ready" ? "" : "warn");
  table.id = "robot-table";
  table.dataset.state = r.table.state;
  row(dl, "COT table", table);
  if (r.description) row(dl, "about", sub(r.description));
  renderElectrical(dl, r.electrical || null);
  renderBatteryHint();
}

const SHARED_BY = { leg: "one motor per leg", tripod: "one motor per tripod", robot: "one motor for all six legs" };

// The robot's electrical model under its mechanics: the electronics' power, the drivetrain (one efficiency, or
// the DC motor's constants and which legs share it), and where each value comes from (on hover, and listed in
// small text under "where the values come from"); "none" when it has no model.
function renderElectrical(dl, e) {
  if (!e) {
    const none = sub("none: energies are the legs' mechanical work (the paper's)");
    none.id = "robot-electrical";
    none.dataset.model = "none";
    row(dl, "electrical", none);
    return;
  }
  const provenance = e.provenance || {};
  const item = (field, v, text) => {
    const span = value(`robot.electrical.${field}`, v, text);
    if (provenance[field]) span.title = provenance[field];
    return span;
  };
  const idle = item("idle_power_w", e.idle_power_w, si(e.idle_power_w, "W"));
  idle.id = "robot-electrical";
  idle.dataset.model = e.motor ? "motor" : "efficiency";
  row(dl, "electronics", idle, " ", sub("drawn whenever on"));
  const m = e.motor;
  if (m) {
    row(dl, "motor", item("motor.resistance_ohm", m.resistance_ohm, `${fmtNumber(m.resistance_ohm)} Ω`), ", ",
        item("motor.torque_constant_nm_per_a", m.torque_constant_nm_per_a, si(m.torque_constant_nm_per_a, "N m/A")));
    row(dl, "gearing", item("motor.gear_ratio", m.gear_ratio, `${fmtNumber(m.gear_ratio)}:1`), ", gearbox ",
        item("motor.gearbox_efficiency", m.gearbox_efficiency, fmtNumber(m.gearbox_efficiency, 3)));
    const shared = item("motor.shared_by", null, SHARED_BY[m.shared_by] || m.shared_by);
    shared.dataset.sharedBy = m.shared_by;  // data-value stays for numbers
    row(dl, "shared by", shared);
  } else {
    const eta = e.efficiency === undefined || e.efficiency === null ? 1 : e.efficiency;
    row(dl, "drivetrain", "efficiency ", item("efficiency", eta, fmtNumber(eta, 4)), " ",
        sub("battery to legs"));
  }
  if (e.regen_efficiency !== undefined && e.regen_efficiency !== null) {
    row(dl, "regeneration", item("regen_efficiency", e.regen_efficiency, fmtNumber(e.regen_efficiency, 3)), " ",
        sub("of braking work returned"));
  }
  const fields = Object.keys(provenance);
  if (!fields.length) return;
  const details = document.createElement("details");
  details.className = "provenance";
  details.id = "robot-provenance";
  const summary = document.createElement("summary");
  summary.textContent = `where the values come from (${fields.length})`;
  const list = document.createElement("ul");
  list.replaceChildren(...fields.map((field) => {
    const li = document.createElement("li");
    li.dataset.field = field;
    const code = document.createElement("code");
    code.textContent = field;
    li.append(code, `: ${provenance[field]}`);
    return li;
  }));
  details.append(summary, list);
  dl.append(details);
}

const BATTERY_HINT_MECHANICAL = document.getElementById("battery-hint").textContent.replace(/\s+/g, " ").trim();

// The battery's hint says which energy the budget is: the legs' mechanical work, or (the picked robot has an
// electrical model, or an electronics power is given) what the battery pays, whose drivetrain is in the model.
function renderBatteryHint() {
  const r = pickedRobot();
  const model = Boolean((r && r.electrical) || idlePowerTyped() !== undefined);
  const hint = $("battery-hint");
  hint.dataset.model = model ? "electrical" : "none";
  hint.textContent = model
    ? "Energies are what the battery pays (the electrical model: legs' work through the drivetrain, plus the " +
      "electronics whenever on): the budget is capacity × usable fraction (0.001 – 1, default 1). The drivetrain " +
      "is in the model, so efficiency stays 1. Empty battery: none."
    : BATTERY_HINT_MECHANICAL;
}

async function loadRobots(select) {
  const list = await api("/robots");
  state.robots = list.data;
  if (select && list.data.some((r) => r.id === select)) state.robot = select;
  fillRobots();
}

// The parameters from the form: the JSON text is RobotParams fields, or {"name", "params", "description"}.
function robotBody() {
  let data;
  try {
    data = JSON.parse($("robot-params").value);
  } catch (err) {
    throw new ApiProblem("invalid_input", `the parameters are not valid JSON (${err.message})`, { field: "params" });
  }
  if (data === null || typeof data !== "object" || Array.isArray(data)) {
    throw new ApiProblem("invalid_input", "the parameters must be a JSON object of RobotParams fields", { field: "params" });
  }
  const wrapped = Object.prototype.hasOwnProperty.call(data, "params");
  const { electrical, ...fields } = data;  // "electrical" beside the RobotParams fields, or beside "params"
  const body = { name: $("robot-name").value.trim() || (wrapped && data.name) || "", params: wrapped ? data.params : fields };
  if (electrical !== undefined && electrical !== null) body.electrical = electrical;
  const description = $("robot-description").value.trim() || (wrapped && data.description) || "";
  if (description) body.description = description;
  return body;
}

function showBuild(table) {
  const box = $("robot-build");
  box.hidden = false;
  const progress = $("robot-progress");
  if (table.state === "building" && table.progress.total > 0) {
    progress.max = table.progress.total;
    progress.value = table.progress.done;
  } else if (table.state === "ready") {
    progress.max = 1;
    progress.value = 1;
  } else {
    progress.removeAttribute("value");  // indeterminate while queued
  }
  const status = $("robot-status");
  status.dataset.state = table.state;
  status.textContent = tableText(table);
}

// Follow a build until the table is ready (or failed), keeping the robot's menu entry up to date.
async function followBuild(id) {
  for (;;) {
    const robot = await api(`/robots/${encodeURIComponent(id)}`);
    showBuild(robot.table);
    const i = state.robots.findIndex((r) => r.id === id);
    if (i >= 0) state.robots[i] = robot;
    else state.robots.push(robot);
    if (state.robot === id) renderRobotInfo();
    if (!BUILDING.has(robot.table.state)) return robot;
    await sleep(400);
  }
}

async function addRobot(event) {
  event.preventDefault();
  const seq = begin();  // one action, the build included
  let ok = false;
  $("robot-button").disabled = true;
  try {
    const body = robotBody();
    const answer = await api("/robots", { method: "POST", json: body });
    const id = answer.id;
    if (answer.status_url) {
      showMessage("info", "Building", `the COT table of robot ${id}; it can be picked once it is ready.`, "building");
      await loadRobots(state.robot);
    }
    const robot = answer.status_url ? await followBuild(id) : answer;
    showBuild(robot.table);
    if (robot.table.state !== "ready") {
      throw new ApiProblem("robot_not_ready", `robot ${id}: ${tableText(robot.table)}`, { reason: robot.table.state });
    }
    await loadRobots(id);
    showMessage("info", "Robot ready", `${id}: ${robot.description || "its COT table is built"}; routes and ranges ` +
                "now use it.", "robot_ready");
    ok = true;
    refresh();
  } catch (err) {
    showProblem(err, "add a robot: ");
  } finally {
    $("robot-button").disabled = false;
    end(seq, ok);
  }
}

async function readRobotFile() {
  const file = $("robot-file").files[0];
  if (!file) return;
  try {
    const text = await file.text();
    const data = JSON.parse(text);
    if (data && typeof data === "object" && !Array.isArray(data) && "params" in data) {
      const kept = data.electrical ? { params: data.params, electrical: data.electrical } : data.params;
      $("robot-params").value = JSON.stringify(kept, null, 1);
      if (data.name && !$("robot-name").value.trim()) $("robot-name").value = data.name;
      if (data.description && !$("robot-description").value.trim()) $("robot-description").value = data.description;
    } else {
      $("robot-params").value = text.trim();
    }
    clearMessage();
  } catch (err) {
    showMessage("error", "Invalid input", `${file.name}: not valid JSON (${err.message})`, "invalid_input");
  }
}

// ---- drawing the answers ---------------------------------------------------------------------------------

function value(key, v, text) {
  const span = document.createElement("span");
  span.dataset.key = key;
  span.dataset.value = v === null || v === undefined ? "" : String(v);
  span.textContent = text;
  return span;
}

function sub(text, cls = "sub") {
  const span = document.createElement("span");
  span.className = cls;
  span.textContent = text;
  return span;
}

function row(dl, label, ...items) {
  const dt = document.createElement("dt");
  dt.textContent = label;
  const dd = document.createElement("dd");
  dd.append(...items.map((i) => (typeof i === "string" ? document.createTextNode(i) : i)));
  dl.append(dt, dd);
}

function note(dl, text, cls = "empty") {
  const p = document.createElement("div");
  p.className = cls;
  p.textContent = text;
  dl.append(p);
}

// The three parts of what the battery pays (energy_split), with their colours (chart.js draws the legs' work in
// the first).
const SPLIT_PARTS = [
  ["legs_j", "legs", "#0050c8"],
  ["motor_losses_j", "motor losses", "#e07b00"],
  ["electronics_j", "electronics", "#7b5ea7"],
];

// Whether an answer (of /route, /range, /mission, a mission's leg) is in the battery's energy of an electrical
// model: its "electrical" is the model, or null without one (then battery_j = energy_j).
function inBatteryTerms(answer) {
  return Boolean(answer) && answer.electrical !== null && answer.electrical !== undefined;
}

// What the battery paid, split: a stacked bar of the three parts, then each part's J (data-key
// `${key}.legs_j`, ...) and its share of `total`.
function splitView(key, total, split) {
  const box = document.createElement("div");
  box.className = "split";
  const bar = document.createElement("div");
  bar.className = "split-bar";
  bar.setAttribute("role", "img");
  const list = document.createElement("ul");
  list.className = "split-parts";
  const words = [];
  for (const [part, name, colour] of SPLIT_PARTS) {
    const j = split[part];
    const share = total > 0 ? Math.max(0, j) / total : 0;
    const seg = document.createElement("span");
    seg.dataset.part = part;
    seg.style.width = `${100 * share}%`;
    seg.style.background = colour;
    seg.title = `${name}: ${si(j, "J")} (${fmtPercent(share)})`;
    bar.append(seg);
    const li = document.createElement("li");
    li.dataset.part = part;
    const swatch = sub("", "part-swatch");
    swatch.style.background = colour;
    const pct = sub(fmtPercent(share));
    pct.dataset.share = String(share);
    li.append(swatch, `${name} `, value(`${key}.${part}`, j, si(j, "J")), " ", pct);
    list.append(li);
    words.push(`${name} ${si(j, "J")} (${fmtPercent(share)})`);
  }
  bar.setAttribute("aria-label", `of ${si(total, "J")}: ${words.join(", ")}`);
  box.append(bar, list);
  return box;
}

// The battery's energy of an answer and its split (with an electrical model), or that it equals the legs' work.
function batteryRow(dl, key, answer, model, what = "what the battery pays") {
  if (!model) {
    row(dl, "battery energy", value(key, answer.battery_j, si(answer.battery_j, "J")), " ",
        sub("= energy: no electrical model (the legs' mechanical work, the paper's)"));
    return;
  }
  row(dl, "battery energy", value(key, answer.battery_j, si(answer.battery_j, "J")), " ", sub(what));
  // the split under the row, across both columns: the parts' words fit a phone's width and the desktop's column
  dl.append(splitView(`${key.replace(/battery_j$/, "")}energy_split`, answer.battery_j, answer.energy_split));
}

function renderRouteTotals() {
  const dl = $("route-totals");
  dl.replaceChildren();
  const r = state.route;
  if (!r) {
    note(dl, state.start && state.goal ? "no route for these points and settings" : "Click a start and a goal on the map.");
    return;
  }
  const model = inBatteryTerms(r);
  if (model) batteryRow(dl, "battery_j", r, true);
  row(dl, "energy", value("energy_j", r.energy_j, si(r.energy_j, "J")), " = ",
      value("energy_wh", r.energy_wh, si(r.energy_wh, "Wh")), " ", sub("the legs' work"));
  if (!model) batteryRow(dl, "battery_j", r, false);
  row(dl, "distance", value("distance_m", r.distance_m, fmtLength(r.distance_m)), " ",
      sub(`along the ground, ${r.vertices} cells`));
  row(dl, "time", value("duration_s", r.duration_s, fmtDuration(r.duration_s)), " ",
      sub(r.duration_s > 0 ? `mean speed ${fmtNumber(r.distance_m / r.duration_s, 3)} m/s` : ""));
  row(dl, "mean COT", value("mean_cot", r.mean_cot, fmtNumber(r.mean_cot)));
  row(dl, "climb", value("climb_m", r.climb_m, fmtHeight(r.climb_m)), " up, ",
      value("descent_m", r.descent_m, fmtHeight(r.descent_m)), " down");
  const deg = (r.max_slope_rad * 180) / Math.PI;
  row(dl, "max slope", value("max_slope_rad", r.max_slope_rad, `${fmtNumber(r.max_slope_rad, 3)} rad`), " ",
      sub(`(${deg.toFixed(1)}°)`));
  row(dl, "ground", value("max_incline_rad", r.max_incline_rad, `${fmtNumber(r.max_incline_rad, 4)} rad`),
      sub(" steepest incline stood on; cross-slope up to "),
      value("max_cross_slope_rad", r.max_cross_slope_rad, `${fmtNumber(r.max_cross_slope_rad, 4)} rad`));
  const use = r.battery;
  if (use) {
    row(dl, "battery used", value("battery.used_fraction", use.used_fraction, fmtPercent(use.used_fraction)),
        " of ", value("battery.budget_j", use.budget_j, si(use.budget_j, "J")));
    if (use.runs_out) {  // as `hexcot plan` says it: where, and how far short of the goal; no negative remainder
      const at = use.runs_out_at;
      const warn = (item) => Object.assign(item, { className: "warn" });
      row(dl, "RUNS OUT", warn(sub("at ")),
          warn(value("battery.runs_out_at.distance_m", at.distance_m, fmtLength(at.distance_m))),
          warn(sub(` along, vertex ${at.index}, cell (${at.row}, ${at.col}) (yellow square); `)),
          warn(value("battery.short_j", -use.remaining_j, si(-use.remaining_j, "J"))),
          warn(sub(" short of the goal")));
    } else {
      row(dl, "remaining", value("battery.remaining_j", use.remaining_j, si(use.remaining_j, "J")), " = ",
          value("battery.remaining_wh", use.remaining_wh, si(use.remaining_wh, "Wh")));
    }
    const last = r.vertices - 1;
    const pnr = use.point_of_no_return;
    row(dl, "no return", sub(pnr === null ? "the start cannot be reached again from any point of the route"
      : pnr.index === last ? "none: the robot can still get back to the start from the goal"
        : `after ${fmtLength(pnr.distance_m)} (yellow diamond)`, pnr !== null && pnr.index === last ? "sub" : "warn"));
  } else {
    row(dl, "battery", sub("give a capacity [Wh] to see its use"));
  }
  const s = r.surface;
  row(dl, "surface", sub(s.kind === "layers" ? "the terrain's per-cell layers"
    : `${s.preset || "custom"}: mu ${fmtNumber(s.mu)}, k_s ${fmtNumber(s.k_s_n_per_m)} N/m`));
  if (r.note) note(dl, r.note, "about");
}

function renderRangeTotals() {
  const dl = $("range-totals");
  dl.replaceChildren();
  if (!state.ranges) {
    note(dl, state.start ? "no range for this start and settings" : "Click a start on the map; give a battery.");
    return;
  }
  const first = state.ranges[0].answer;
  row(dl, "budget", value("budget_j", first.budget_j, si(first.budget_j, "J")), " = ",
      value("budget_wh", first.budget_wh, si(first.budget_wh, "Wh")));
  const model = inBatteryTerms(first);
  row(dl, "level ground", value("flat_range_m", first.flat_range_m, fmtLength(first.flat_range_m)), " ",
      sub(model ? "one way on level ground on the same budget, in the battery's energy: budget / (what the " +
        "battery pays per metre there: legs, motor losses, electronics)"
        : "one way on level ground on the same budget: budget / (COT(0) m g), the legs' mechanical work"));
  for (const [i, prefix] of [[0, "one_way"], [1, "round_trip"]]) {
    const { answer, layer } = state.ranges[i];
    const head = document.createElement("div");
    head.className = "group";
    const swatch = document.createElement("span");
    swatch.className = "swatch";
    swatch.style.borderColor = layer.style.colour;
    swatch.style.background = rangeFill(layer.style);
    head.append(swatch, document.createTextNode(layer.style.label));
    dl.append(head);
    row(dl, "area", value(`${prefix}.area_m2`, answer.area_m2, fmtArea(answer.area_m2)), " ",
        sub(`${answer.reachable_cells} cells`));
    const cells = value(`${prefix}.drawn_cells`, layer.cells, `${layer.cells} cells drawn`);
    cells.className = "sub";
    row(dl, "drawn", cells);
    const far = answer.farthest;
    row(dl, "farthest", far ? value(`${prefix}.farthest_m`, far.distance_m, fmtLength(far.distance_m))
      : sub("nowhere: the start alone"), far ? sub(` straight, ${si(far.energy_j, "J")} of legs' work to get there`)
      : "");
    if (far && far.battery_j !== undefined) {
      batteryRow(dl, `${prefix}.farthest.battery_j`, far, model, "from the battery to get there");
    }
  }
  renderContourTotals(dl);
  const beyond = RANGE_STYLE.oneWay.beyond;
  const head = document.createElement("div");
  head.className = "group beyond";
  const swatch = document.createElement("span");
  swatch.className = "swatch";
  swatch.style.borderColor = "#333";
  swatch.style.background = rangeFill(RANGE_STYLE.oneWay, true);
  head.append(swatch, document.createTextNode(beyond.label), sub("darkened on the map: the battery does not get there"));
  dl.append(head);
  if (first.note) note(dl, first.note, "about");
}

// The Monte Carlo rows of the range totals: per range, the area within its contour at the chosen confidence;
// the contours' cells as data (for the tests: exactly the answer's).
function renderContourTotals(dl) {
  const first = state.ranges[0].answer;
  delete dl.dataset.contours;
  if (!first.uncertainty) return;
  const level = confidenceLevel();
  const head = document.createElement("div");
  head.className = "group";
  head.append(document.createTextNode(`uncertain friction: ${first.uncertainty.samples} samples, mu sd ` +
    `${fmtNumber(first.uncertainty.mu.sd)}; at confidence ${level}`));
  dl.append(head);
  const cells = {};
  for (const [i, prefix, what] of [[0, "one_way", "reached"], [1, "round_trip", "reached and back"]]) {
    const c = state.ranges[i].answer.probability_contours[String(level)];
    cells[prefix] = c.cells;
    row(dl, what, value(`${prefix}.contour_area_m2`, c.area_m2, fmtArea(c.area_m2)), " ",
        sub(`${c.cells} cells with p ≥ ${level}`));
  }
  const se = state.ranges[1].answer.standard_error.probability_max;
  row(dl, "standard error", value("standard_error", se, `≤ ${fmtNumber(se, 2)}`), " ", sub("sqrt(p (1 - p) / N)"));
  if (state.terrain.crs && !state.utm) note(dl, "The contours are in lon/lat of a CRS the page cannot project: " +
    "not drawn (the range GeoJSON has them).", "about");
  dl.dataset.contours = JSON.stringify({ level, ...cells });
}

// One row of the waypoint list: its letter, where it is, its visit (or "dropped"), its priority and its remove
// button. The handlers read the row's index when they run, so a row is kept (and a priority being typed keeps
// its focus) while the page redraws.
function waypointRow() {
  const li = document.createElement("li");
  const index = () => Number(li.dataset.index);
  const priority = document.createElement("input");
  Object.assign(priority, { type: "number", className: "wp-priority", min: "0", step: "any", value: "1" });
  priority.addEventListener("input", () => {
    state.priorities = state.priorities.map((v, k) => (k === index() ? priority.value.trim() : v));
    render();  // the plan on show no longer answers the page
  });
  const remove = document.createElement("button");
  remove.type = "button";
  remove.className = "wp-remove";
  remove.textContent = "×";
  remove.addEventListener("click", () => removePoint(index()));
  li.append(sub("", "wp-tag"), sub("", "wp-where"), sub("", "wp-status"), priority, remove);
  return li;
}

// The list of waypoints (A, B, ...; with the visit or "dropped" once planned), each with its priority and its
// remove button; rows are updated in place.
function renderWaypointList(m, errorIndex) {
  const kind = $("point-kind").value;
  const visit = new Map(m ? m.order.map((w, k) => [w, k + 1]) : []);
  const dropped = new Set(m ? m.dropped.map((d) => d.index) : []);
  const list = $("waypoint-list");
  while (list.children.length > state.waypoints.length) list.lastElementChild.remove();
  while (list.children.length < state.waypoints.length) list.append(waypointRow());
  state.waypoints.forEach((point, i) => {
    const li = list.children[i];
    li.dataset.index = String(i);
    li.dataset.status = !m ? "" : visit.has(i) ? "visited" : dropped.has(i) ? "dropped" : "";
    if (visit.has(i)) li.dataset.visit = String(visit.get(i));
    else delete li.dataset.visit;
    if (errorIndex === i) li.dataset.error = "true";
    else delete li.dataset.error;
    const [tag, where, status, priority, remove] = li.children;
    tag.textContent = letter(i);
    tag.title = `waypoints[${i}]`;
    where.textContent = pointText(point, kind);
    status.textContent = visit.has(i) ? `visit ${visit.get(i)}` : dropped.has(i) ? "dropped" : errorIndex === i ? "see above" : "";
    if (document.activeElement !== priority) priority.value = state.priorities[i];
    priority.title = `priorities[${i}]: kept first when the battery cannot cover every waypoint`;
    priority.setAttribute("aria-label", `priority of waypoint ${letter(i)}`);
    remove.title = `remove waypoint ${letter(i)}`;
    remove.setAttribute("aria-label", `remove waypoint ${letter(i)}`);
  });
}

// The battery bar: one segment per leg, as wide as its energy against the budget (without a battery, against
// the mission's energy), in the leg's colour, then what is left at the finish.
function renderBatteryBar(m) {
  const bar = $("battery-bar");
  const budget = m.battery ? m.battery.budget_j : null;
  const whole = budget !== null ? budget : m.battery_j;  // the battery's energy (the legs' work without a model)
  const share = (e) => `${whole > 0 ? (100 * Math.max(0, e)) / whole : 100 / m.legs.length}%`;
  const segments = m.legs.map((leg, i) => {
    const seg = document.createElement("span");
    seg.className = "leg";
    seg.dataset.leg = String(leg.leg);
    seg.dataset.energy = String(leg.energy_j);
    seg.dataset.battery = String(leg.battery_j);
    const left = leg.battery_left_j;
    if (left !== null && left !== undefined) seg.dataset.left = String(left);
    seg.style.width = share(leg.battery_j);
    seg.style.background = legColour(i);
    seg.title = `leg ${leg.leg}, ${stopName(leg.from_point)} → ${stopName(leg.to_point)}: ${si(leg.battery_j, "J")}` +
      (left !== null && left !== undefined ? `, ${si(left, "J")} left` : "");
    seg.textContent = String(leg.leg);
    return seg;
  });
  if (budget !== null) {
    const rest = document.createElement("span");
    rest.className = "rest";
    rest.dataset.left = String(m.battery.left_j);
    rest.style.width = share(m.battery.left_j);
    rest.title = `${si(m.battery.left_j, "J")} left at the finish`;
    segments.push(rest);
  }
  bar.replaceChildren(...segments);
  bar.setAttribute("aria-label", budget !== null
    ? `battery: ${m.legs.map((l) => `after leg ${l.leg} ${si(l.battery_left_j, "J")} left`).join(", ")}`
    : `the legs' shares of ${si(m.battery_j, "J")}`);
  $("battery-caption").textContent = budget !== null
    ? `${si(budget, "J")} budget; each segment a leg, the grey rest what is left at the finish. Left after each leg: ` +
      `${m.legs.map((l) => si(l.battery_left_j, "J")).join(", ")}.`
    : "No battery given: each segment is a leg's share of the mission's (battery) energy.";
}

// Whether a mission's energies are a battery's of an electrical model.
function missionModel(m) {
  return inBatteryTerms(m);
}

function renderMission() {
  const m = currentMission();
  const errorIndex = missionErrorIndex();
  renderWaypointList(m, errorIndex);
  $("mission-plan").disabled = !missionBody();
  $("dl-mission").disabled = !m;
  const dl = $("mission-totals");
  dl.replaceChildren();
  const legs = $("mission-legs");
  const notes = $("mission-notes");
  notes.replaceChildren();
  $("mission-battery").hidden = legs.hidden = $("mission-dropped").hidden = !m;
  if (!m) {
    note(dl, !state.start ? "Click the map to set the start, then to add waypoints."
      : !state.waypoints.length ? "Click the map to add waypoints."
        : finish() === "end" && !state.end ? "End here: click the map to set the end (next click: end), or type it " +
          "under Points."
          : state.mission ? "Changed since the last plan: Plan mission again." : "Plan mission to see the legs.");
    return;
  }
  const stops = ["start", ...m.order.map(letter)];
  const last = m.legs[m.legs.length - 1];
  if (m.return_to_start) stops.push("start");
  else if (last && last.to_point === "end") stops.push("end");
  const order = sub(stops.join(" → "), "");
  order.id = "mission-order";
  order.dataset.order = JSON.stringify(m.order);  // the answer's order (indices as given)
  const method = { "held-karp": "best order (exact, Held-Karp)", "local-search": "best order found by a " +
    "heuristic (local search)", given: "as given" }[m.order_method] || m.order_method;
  row(dl, "order", order, " ", sub(method));
  row(dl, "visited", value("visited", m.visited, `${m.visited} of ${m.waypoints} waypoints`));
  const model = missionModel(m);
  if (model) batteryRow(dl, "battery_j", m, true);
  row(dl, "energy", value("energy_j", m.energy_j, si(m.energy_j, "J")), " = ",
      value("energy_wh", m.energy_wh, si(m.energy_wh, "Wh")), " ", sub("the legs' work"));
  if (!model) batteryRow(dl, "battery_j", m, false);
  row(dl, "distance", value("distance_m", m.distance_m, fmtLength(m.distance_m)), " ", sub(`${m.legs.length} legs`));
  row(dl, "time", value("duration_s", m.duration_s, fmtDuration(m.duration_s)));
  if (m.battery) {
    row(dl, "battery left", value("battery.left_j", m.battery.left_j, si(m.battery.left_j, "J")), " of ",
        value("battery.budget_j", m.battery.budget_j, si(m.battery.budget_j, "J")), " at the finish");
  } else {
    row(dl, "battery", sub("give a capacity [Wh] to see what it covers"));
  }
  renderBatteryBar(m);
  legs.querySelector("th.battery-col").hidden = !model;  // the battery's energy of each leg, beside its legs' work
  legs.tBodies[0].replaceChildren(...m.legs.map((leg, i) => {
    const tr = document.createElement("tr");
    tr.dataset.leg = String(leg.leg);
    const cells = [sub(String(leg.leg), "leg-tag"),
      sub(`${stopName(leg.from_point)} → ${stopName(leg.to_point)}`, ""),
      value(`legs.${i}.energy_j`, leg.energy_j, si(leg.energy_j, "J")),
      ...(model ? [value(`legs.${i}.battery_j`, leg.battery_j, si(leg.battery_j, "J"))] : []),
      leg.battery_left_j === null || leg.battery_left_j === undefined ? sub("—", "")
        : value(`legs.${i}.battery_left_j`, leg.battery_left_j, si(leg.battery_left_j, "J"))];
    cells[0].style.background = legColour(i);
    tr.append(...cells.map((c) => {
      const td = document.createElement("td");
      td.append(c);
      return td;
    }));
    return tr;
  }));
  for (const leg of m.legs) {  // a point of no return inside a leg (not at its end)
    const pnr = leg.battery && leg.battery.point_of_no_return;
    if (!leg.battery || (pnr && pnr.index === leg.vertices - 1)) continue;
    const li = document.createElement("li");
    li.textContent = pnr === null ? `leg ${leg.leg}: the start cannot be reached again from any point of it`
      : `leg ${leg.leg}: no return to the start after ${fmtLength(pnr.distance_m)} (yellow diamond)`;
    notes.append(li);
  }
  $("mission-dropped").hidden = !m.dropped.length;
  $("mission-dropped").querySelector("ul").replaceChildren(...m.dropped.map((d) => {
    const li = document.createElement("li");
    li.dataset.index = String(d.index);
    li.dataset.reason = d.reason;
    li.append(sub(letter(d.index), "wp-tag dropped"), ` (row ${d.row}, col ${d.col}): `, sub(d.reason, "reason"));
    return li;
  }));
}

function render() {
  const box = $("message");
  if (box.dataset.waypoints && box.dataset.waypoints !== JSON.stringify(state.waypoints)) {
    clearMessage();  // it named a waypoint by a letter that may now be another's
    delete box.dataset.waypoints;
  }
  const mode = state.mode;
  const routeMode = mode === "route", missionMode = mode === "mission";
  const m = missionMode ? currentMission() : null;
  map.start = xyOf(state.start);
  map.goal = routeMode ? xyOf(state.goal) : null;
  map.route = routeMode ? state.route : null;
  map.ranges = mode === "range" && state.ranges ? state.ranges : [];
  map.contours = rangeContours();
  map.mission = m;
  map.end = missionMode && finish() === "end" ? xyOf(state.end) : null;
  if (missionMode) {
    const visit = new Map(m ? m.order.map((w, k) => [w, k + 1]) : []);
    const dropped = new Set(m ? m.dropped.map((d) => d.index) : []);
    const errorIndex = missionErrorIndex();
    map.waypoints = state.waypoints.map((p, i) => ({ ...xyOf(p), label: letter(i), visit: visit.get(i) ?? null,
                                                     dropped: dropped.has(i), error: errorIndex === i }));
  } else {
    map.waypoints = [];
  }
  const t = state.terrain;
  const name = t ? t.name || t.id : "";
  if (routeMode && state.route) {
    const r = state.route;
    const used = inBatteryTerms(r) ? `${si(r.battery_j, "J")} from the battery` : si(r.energy_j, "J");
    map.title = `${name}: ${used}, ${fmtLength(r.distance_m)}, ${fmtDuration(r.duration_s)}` +
      (!r.battery ? "" : r.battery.runs_out ? `, battery runs out after ${fmtLength(r.battery.runs_out_at.distance_m)}`
        : `, battery ${fmtPercent(r.battery.used_fraction)}`);
  } else if (mode === "range" && state.ranges) {
    map.title = `${name}: range on ${si(state.ranges[0].answer.budget_j, "J")}`;
  } else if (m) {
    const used = missionModel(m) ? `${si(m.battery_j, "J")} from the battery` : si(m.energy_j, "J");
    map.title = `${name}: mission ${used}, ${fmtLength(m.distance_m)}, ${fmtDuration(m.duration_s)}, ` +
      `${m.visited} of ${m.waypoints} waypoints`;
  } else {
    map.title = name;
  }
  map.draw();
  $("route-results").hidden = !routeMode;
  $("range-results").hidden = mode !== "range";
  $("mission-results").hidden = !missionMode;
  $("pick").hidden = mode === "range";
  $("pick-goal").hidden = !routeMode;
  $("pick-waypoint").hidden = !missionMode;
  $("mission-plan").hidden = !missionMode;
  $("goal-field").hidden = !routeMode;
  $("waypoint-field").hidden = !missionMode;
  $("pick-end").hidden = !missionMode;
  $("end-field").hidden = !missionMode;
  $("mission-end-point").textContent = state.end ? pointText(state.end, $("point-kind").value)
    : "the end point (next click: end)";
  renderRouteTotals();
  renderRangeTotals();
  renderMission();
  profileReadout(null);
  $("dl-route").disabled = !state.route;
  $("dl-range-one-way").disabled = !state.ranges;
  $("dl-range-round-trip").disabled = !state.ranges;
  $("hint").textContent = routeMode
    ? `Click the map to set the ${currentPick()}${state.start && state.goal ? " (or pick start above to move it)" : ""}.`
    : missionMode
      ? currentPick() === "start" ? "Click the map to set the start."
        : currentPick() === "end" ? "Click the map to set where the mission ends (end here)."
        : "Click the map to add a waypoint; drag one (or the start, or the end) to move it; shift-click or " +
          "right-click one to remove it." + (finish() === "end" ? " Next click: end sets where the mission ends." : "")
      : "Click the map to set the start; the battery sets how far it reaches.";
  if (t) {
    $("terrain-info").textContent = `${t.shape[0]} × ${t.shape[1]} cells of ${fmtLength(t.cell_size_m[0])}; ` +
      `${fmtLength(t.bounds_m[2] - t.bounds_m[0])} × ${fmtLength(t.bounds_m[3] - t.bounds_m[1])}; heights ` +
      `${fmtHeight(t.height_range_m[0])} – ${fmtHeight(t.height_range_m[1])}; ` +
      `${fmtPercent(t.passable_fraction)} passable${t.crs ? `; ${t.crs}` : ""}`;
  }
}

// ---- input ------------------------------------------------------------------------------------------------

function currentPick() {
  return document.querySelector('input[name="pick"]:checked').value;
}

function setPick(which) {
  document.querySelector(`input[name="pick"][value="${which}"]`).checked = true;
}

// A point as sent ({x, y} or {row, col}) -> map coordinates [m] (a cell's centre for {row, col}).
function xyOf(point) {
  if (!point) return null;
  if ("x" in point) return { x: point.x, y: point.y };
  const [xmin, , , ymax] = state.terrain.bounds_m;
  const [dx, dy] = state.terrain.cell_size_m;
  return { x: xmin + (point.col + 0.5) * dx, y: ymax - (point.row + 0.5) * dy };
}

// A point's text in the typed form `kind` (what the start and goal inputs show after a click).
function pointText(point, kind) {
  if (!point) return "";
  if (kind === "rowcol") {
    const xy = xyOf(point);
    const cell = "row" in point ? point : map.cellAt(xy.x, xy.y);
    return cell ? `${cell.row}, ${cell.col}` : "";
  }
  const { x, y } = xyOf(point);
  if (kind === "lonlat" && state.utm) {
    const [lon, lat] = utmToLonLat(x, y, state.utm);
    return `${lon.toFixed(6)}, ${lat.toFixed(6)}`;
  }
  return `${fmtNumber(x, 12)}, ${fmtNumber(y, 12)}`;
}

function fillPointKinds() {
  const lonlat = document.querySelector('#point-kind option[value="lonlat"]');
  lonlat.disabled = !state.utm;
  lonlat.hidden = !state.utm;
  if (!state.utm && $("point-kind").value === "lonlat") $("point-kind").value = "xy";
  showPointInputs();
}

function showPointInputs() {
  const kind = $("point-kind").value;
  const placeholder = { xy: "x, y", rowcol: "row, col", lonlat: "lon, lat" }[kind];
  for (const [which, input] of [["start", $("start-input")], ["goal", $("goal-input")], ["end", $("end-input")]]) {
    input.placeholder = placeholder;
    input.value = pointText(state[which], kind);
  }
  $("waypoint-input").placeholder = placeholder;
  $("points-message").hidden = true;
}

class PointError extends Error {}

// The typed text of a point, in the form picked: a point to send, or a PointError saying what is wrong.
function parsePoint(which, text) {
  const kind = $("point-kind").value;
  const t = state.terrain;
  const names = { xy: ["x", "y"], rowcol: ["row", "col"], lonlat: ["lon", "lat"] }[kind];
  const parts = text.split(/[\s,;]+/).filter((v) => v !== "");
  const nums = parts.map(Number);
  if (parts.length !== 2 || !nums.every(Number.isFinite)) {
    throw new PointError(`${which}: give two numbers, '${names[0]}, ${names[1]}' (got '${text}')`);
  }
  const [a, b] = nums;
  const [xmin, ymin, xmax, ymax] = t.bounds_m;
  const inside = (x, y) => x >= xmin && x <= xmax && y >= ymin && y <= ymax;
  const bounds = `x ${fmtNumber(xmin, 8)} – ${fmtNumber(xmax, 8)} m, y ${fmtNumber(ymin, 8)} – ${fmtNumber(ymax, 8)} m`;
  if (kind === "rowcol") {
    const [rows, cols] = t.shape;
    if (!Number.isInteger(a) || !Number.isInteger(b)) throw new PointError(`${which}: row and col are whole cell numbers`);
    if (a < 0 || a >= rows || b < 0 || b >= cols) {
      throw new PointError(`${which}: (row ${a}, col ${b}) is outside the terrain (rows 0 – ${rows - 1}, cols 0 – ${cols - 1})`);
    }
    return { row: a, col: b };
  }
  if (kind === "lonlat") {
    if (!state.utm) throw new PointError(`${which}: this terrain has no UTM CRS, so no lon, lat`);
    if (Math.abs(a) > 360 || Math.abs(b) > 90) throw new PointError(`${which}: lon must be in -180 – 180° and lat in -90 – 90°`);
    const [x, y] = lonLatToUtm(a, b, state.utm);
    if (!inside(x, y)) {
      throw new PointError(`${which}: (lon ${a}, lat ${b}) is outside the terrain (x ${fmtNumber(x, 8)} m, y ` +
                           `${fmtNumber(y, 8)} m in ${t.crs}; the terrain spans ${bounds})`);
    }
    return roundPoint({ x, y });
  }
  if (!inside(a, b)) throw new PointError(`${which}: (x ${a}, y ${b}) m is outside the terrain (${bounds})`);
  return { x: a, y: b };
}

function onPointsSubmit(event) {
  event.preventDefault();
  if (!state.terrain) return;
  const box = $("points-message");
  const wanted = state.mode === "route" ? ["start", "goal"] : state.mode === "mission" ? ["start", "end"] : ["start"];
  try {
    const points = {};
    for (const which of wanted) {
      const text = $(`${which}-input`).value.trim();
      points[which] = text === "" ? null : parsePoint(which, text);
    }
    const typed = $("waypoint-input").value.trim();
    const waypoint = state.mode === "mission" && typed !== ""
      ? parsePoint(`waypoint ${letter(state.waypoints.length)}`, typed) : null;
    box.hidden = true;
    box.textContent = "";
    const newEnd = "end" in points && JSON.stringify(points.end) !== JSON.stringify(state.end) && points.end;
    Object.assign(state, points);
    if (newEnd) $("mission-end").checked = true;  // a typed end: end here
    if (state.mode === "route") setPick(state.start && !state.goal ? "goal" : "start");
    if (state.mode === "mission") {
      if (waypoint) {
        state.waypoints = [...state.waypoints, waypoint];
        state.priorities = [...state.priorities, "1"];
      }
      $("waypoint-input").value = "";
      if (state.start) setPick("waypoint");
    }
    refresh();
  } catch (err) {
    if (!(err instanceof PointError)) throw err;
    box.textContent = err.message;
    box.hidden = false;
  }
}

function onMapClick(event) {
  if (!state.terrain || map.dragged) return;
  if (state.mode === "mission") {
    const hit = map.pointAt(event.clientX, event.clientY);
    if (hit !== null) {  // a click on a waypoint adds none there: shift-click removes it
      if (event.shiftKey && hit !== "start") removePoint(hit);
      return;
    }
  }
  const p = map.toMap(event.clientX, event.clientY);
  if (!p) return;
  const point = roundPoint(p);
  if (state.mode === "mission" && currentPick() === "waypoint") {
    addWaypoint(point);
    return;
  }
  if (state.mode === "mission" && currentPick() === "end") {
    setEnd(point);
    return;
  }
  if (state.mode === "mission") {
    state.start = point;
    setPick("waypoint");
  } else if (state.mode === "range" || currentPick() === "start") {
    state.start = point;
    if (state.mode === "route") setPick("goal");
  } else {
    state.goal = point;
  }
  showPointInputs();
  refresh();
}

// The readout below the map: where the pointer is (x, y [m], the cell, lon/lat on a UTM terrain), the height
// there, and in range mode the energy to reach it (one way, and out and back) from the range rasters. Each value
// is also in a data- attribute of #readout.
function readoutAt(clientX, clientY) {
  const readout = $("readout");
  const p = state.terrain && map.toMap(clientX, clientY);
  for (const key of ["x", "y", "row", "col", "height", "lon", "lat", "energy", "energyRoundTrip"]) delete readout.dataset[key];
  if (!p) {
    readout.replaceChildren();
    return;
  }
  const digits = Math.max(0, Math.min(6, Math.ceil(-Math.log10(state.terrain.cell_size_m[0] / 10))));
  const parts = [`x ${p.x.toFixed(digits)} m, y ${p.y.toFixed(digits)} m`];
  Object.assign(readout.dataset, { x: String(p.x), y: String(p.y) });
  const cell = map.cellAt(p.x, p.y);
  if (cell) {
    Object.assign(readout.dataset, { row: String(cell.row), col: String(cell.col) });
    parts[0] += ` (row ${cell.row}, col ${cell.col})`;
  }
  const h = state.heights;
  if (cell && h && h.terrain === state.terrain.id) {
    const level = h.levels[cell.row * h.cols + cell.col];
    if (level) {
      const z = h.offset_m + (level - 1) * h.level_m;
      readout.dataset.height = String(z);
      parts.push(`height ${fmtHeight(z)}`);
    } else {
      parts.push("impassable");
    }
  }
  if (state.utm) {
    const [lon, lat] = utmToLonLat(p.x, p.y, state.utm);
    Object.assign(readout.dataset, { lon: String(lon), lat: String(lat) });
    parts.push(`lon ${lon.toFixed(6)}°, lat ${lat.toFixed(6)}°`);
  }
  if (cell && state.mode === "range" && state.ranges) {
    const energies = state.ranges.map(({ answer, layer }) => {
      const level = layer.levels[cell.row * layer.cols + cell.col];
      const r = answer.raster;
      return level ? r.offset_j + (level - 1) * r.level_j : null;
    });
    if (energies[0] === null) {
      parts.push("out of range");
    } else {
      readout.dataset.energy = String(energies[0]);
      let text = `${si(energies[0], "J", { digits: 3 })} to get here`;
      if (energies[1] !== null) {
        readout.dataset.energyRoundTrip = String(energies[1]);
        text += ` (${si(energies[1], "J", { digits: 3 })} there and back)`;
      }
      parts.push(text);
    }
  }
  readout.replaceChildren(...parts.flatMap((text, i) => {
    const span = document.createElement("span");
    span.textContent = text;
    if (!i) return [span];
    const sep = document.createElement("span");
    sep.className = "sep";
    sep.textContent = "·";
    return [sep, span];
  }));
}

function onMapMove(event) {
  readoutAt(event.clientX, event.clientY);
  const over = state.mode === "mission" && map.pointAt(event.clientX, event.clientY) !== null;
  $("map").classList.toggle("over-point", over);  // a grab cursor: it can be dragged
}

// Right-click on a waypoint removes it (elsewhere the browser's menu).
function onMapContextMenu(event) {
  if (state.mode !== "mission") return;
  const hit = map.pointAt(event.clientX, event.clientY);
  if (hit === null || hit === "start") return;
  event.preventDefault();
  removePoint(hit);
}

// A waypoint (or the start) dragged to the page point (clientX, clientY); off the terrain it stays where it was.
function movePoint(which, clientX, clientY) {
  const p = map.toMap(clientX, clientY);
  if (!p) return;
  const point = roundPoint(p);
  if (which === "start") state.start = point;
  else if (which === "end") state.end = point;
  else state.waypoints = state.waypoints.map((w, i) => (i === which ? point : w));
  if (which === "start" || which === "end") showPointInputs();
  render();
}

// ---- zoom and pan -------------------------------------------------------------------------------------------

const ZOOM_STEP = 1.5;

function canvasPoint(event) {
  const box = $("map").getBoundingClientRect();
  return [event.clientX - box.left, event.clientY - box.top];
}

function wireZoom() {
  const canvas = $("map");
  let drag = null;  // {id, x, y, moved, grab}: grab, in mission mode, the waypoint (or "start") being moved
  canvas.addEventListener("wheel", (event) => {
    if (!state.terrain) return;
    event.preventDefault();
    const scale = event.deltaMode === 1 ? 33 : event.deltaMode === 2 ? 400 : 1;  // lines, pages -> px
    map.zoomAt(Math.exp((-event.deltaY * scale) / 300), ...canvasPoint(event));
    readoutAt(event.clientX, event.clientY);
  }, { passive: false });
  canvas.addEventListener("pointerdown", (event) => {
    if (event.button !== 0) return;
    const grab = state.mode === "mission" && state.terrain ? map.pointAt(event.clientX, event.clientY) : null;
    drag = { id: event.pointerId, x: event.clientX, y: event.clientY, moved: false, grab };
    map.dragged = false;
  });
  canvas.addEventListener("pointermove", (event) => {
    if (!drag || event.pointerId !== drag.id) return;
    const dx = event.clientX - drag.x, dy = event.clientY - drag.y;
    if (!drag.moved && Math.hypot(dx, dy) < 4) return;  // a click's jitter is not a drag
    if (!drag.moved) {
      drag.moved = true;
      canvas.setPointerCapture(event.pointerId);
      canvas.classList.add("dragging");
    }
    if (drag.grab !== null) movePoint(drag.grab, event.clientX, event.clientY);
    else map.panBy(dx, dy);
    drag.x = event.clientX;
    drag.y = event.clientY;
  });
  const stop = (event) => {
    if (!drag || event.pointerId !== drag.id) return;
    map.dragged = drag.moved;  // the click that ends a drag sets no point
    drag = null;
    canvas.classList.remove("dragging");
  };
  canvas.addEventListener("pointerup", stop);
  canvas.addEventListener("pointercancel", stop);
  canvas.addEventListener("keydown", (event) => {
    if (!state.terrain || event.ctrlKey || event.metaKey || event.altKey) return;
    const step = 0.1 * Math.min(canvas.clientWidth, canvas.clientHeight);
    const actions = {
      "+": () => map.zoomAt(ZOOM_STEP), "=": () => map.zoomAt(ZOOM_STEP), "-": () => map.zoomAt(1 / ZOOM_STEP),
      "_": () => map.zoomAt(1 / ZOOM_STEP), "0": () => map.resetView(),
      ArrowLeft: () => map.panBy(step, 0), ArrowRight: () => map.panBy(-step, 0),
      ArrowUp: () => map.panBy(0, step), ArrowDown: () => map.panBy(0, -step),
    };
    const action = actions[event.key];
    if (!action) return;
    event.preventDefault();
    action();
  });
  $("zoom-in").addEventListener("click", () => map.zoomAt(ZOOM_STEP));
  $("zoom-out").addEventListener("click", () => map.zoomAt(1 / ZOOM_STEP));
  $("zoom-reset").addEventListener("click", () => map.resetView());
}

// ---- the profile's hover --------------------------------------------------------------------------------------

function profileReadout(event) {
  const canvas = $("profile");
  const readout = $("profile-readout");
  const r = state.route;
  const i = r && event ? profileIndexAt(canvas, r, event.clientX) : null;
  drawProfile(canvas, r, i);
  for (const key of ["index", "distance", "height", "slope", "energy", "battery"]) delete readout.dataset[key];
  if (i === null) {
    readout.textContent = "";
    return;
  }
  const p = r.profile;
  const seg = Math.min(i, p.segment_slope_rad.length - 1);  // the segment from this vertex on (the last: into it)
  const slope = seg >= 0 ? p.segment_slope_rad[seg] : null;
  Object.assign(readout.dataset, { index: String(i), distance: String(p.distance_m[i]), height: String(p.z_m[i]),
                                   slope: slope === null ? "" : String(slope), energy: String(p.energy_j[i]) });
  const deg = slope === null ? "" : ` (${((slope * 180) / Math.PI).toFixed(1)}°)`;
  const battery = inBatteryTerms(r) && p.battery_j ? p.battery_j[i] : null;
  if (battery !== null) readout.dataset.battery = String(battery);
  readout.textContent = `${fmtLength(p.distance_m[i])} along · height ${fmtHeight(p.z_m[i])} · slope ` +
    `${slope === null ? "—" : `${fmtNumber(slope, 3)} rad${deg}`} · ${si(p.energy_j[i], "J")} ` +
    (battery === null ? "used so far" : `of legs' work, ${si(battery, "J")} from the battery so far`);
}

function download(name, text, type) {
  const url = URL.createObjectURL(new Blob([text], { type }));
  const a = document.createElement("a");
  a.href = url;
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}

function showTokenState() {
  const set = storedToken() !== "";
  const badge = $("token-state");
  badge.dataset.state = set ? "set" : "none";
  badge.textContent = set ? "set" : "none";
}

// A new token (or none), given with Use (or Enter) or Forget: kept for the tab, and what failed asked again.
function useToken(token) {
  storeToken(token.trim());
  $("token").value = storedToken();
  showTokenState();
  clearMessage();
  Object.assign(state, { routeKey: null, rangeKey: null });  // a mission is asked again by its button
  if (!state.terrain) return load();
  return Promise.all([loadRobots(state.robot), refresh()]).catch((err) => showProblem(err, "GET /robots: "));
}

function wireToken() {
  $("token").value = storedToken();
  showTokenState();
  $("token-form").addEventListener("submit", (event) => {
    event.preventDefault();
    useToken($("token").value);
  });
  $("token").addEventListener("input", () => {  // kept as typed: the next request sends it
    storeToken($("token").value.trim());
    showTokenState();
  });
  $("token-forget").addEventListener("click", () => useToken(""));
}

function wire() {
  wireToken();
  $("map").addEventListener("click", onMapClick);
  $("map").addEventListener("mousemove", onMapMove);
  $("map").addEventListener("contextmenu", onMapContextMenu);
  $("map").addEventListener("mouseleave", () => readoutAt(-1e9, -1e9));
  wireZoom();
  $("points-form").addEventListener("submit", onPointsSubmit);
  $("point-kind").addEventListener("change", () => {
    showPointInputs();
    renderMission();  // the waypoints' list in the new form
  });
  $("profile").addEventListener("mousemove", profileReadout);
  $("profile").addEventListener("mouseleave", () => profileReadout(null));
  $("terrain").addEventListener("change", (e) => loadTerrain(e.target.value));
  for (const input of document.querySelectorAll('input[name="mode"]')) {
    input.addEventListener("change", () => {
      state.mode = document.querySelector('input[name="mode"]:checked').value;
      // the next click: what this mode's picker offers
      if (state.mode === "mission" && currentPick() === "goal") setPick(state.start ? "waypoint" : "start");
      if (state.mode === "mission" && currentPick() === "start" && state.start) setPick("waypoint");
      if (state.mode === "route" && (currentPick() === "waypoint" || currentPick() === "end")) {
        setPick(state.start && !state.goal ? "goal" : "start");
      }
      clearMessage();
      refresh();
    });
  }
  for (const input of document.querySelectorAll('input[name="pick"]')) input.addEventListener("change", render);
  $("surface").addEventListener("change", () => {
    $("custom-surface").hidden = $("surface").value !== "custom";
    refresh();
  });
  $("objective").addEventListener("change", () => {
    $("time-cost").hidden = $("objective").value !== "mix";
    refresh();
  });
  for (const id of ["mu", "k_s", "time_cost_w", "battery", "usable_fraction", "efficiency", "connectivity",
                    "idle_power_w"]) {
    $(id).addEventListener("change", refresh);
  }
  $("idle_power_w").addEventListener("input", renderBatteryHint);
  for (const id of ["mc-samples", "mc-mu-sd"]) $(id).addEventListener("change", refresh);
  $("mc-confidence").addEventListener("input", () => {  // every level is in the answers: drawn again, not asked
    $("mc-confidence-value").textContent = String(confidenceLevel());
    render();
  });
  $("mission-best").addEventListener("change", render);
  for (const input of document.querySelectorAll('input[name="finish"]')) {
    input.addEventListener("change", () => {
      if (finish() === "end" && !state.end && state.start) setPick("end");  // end here: where? the next click
      if (finish() !== "end" && currentPick() === "end") setPick(state.start ? "waypoint" : "start");
      render();
    });
  }
  $("mission-plan").addEventListener("click", planMission);
  $("clear").addEventListener("click", () => {
    Object.assign(state, { start: null, goal: null, route: null, routeKey: null, ranges: null, rangeKey: null,
                           waypoints: [], priorities: [], end: null, mission: null, missionKey: null,
                           missionError: null });
    state.seq++;  // answers still on their way are for the old points
    setPick("start");
    clearMessage();
    showPointInputs();
    render();
  });
  $("upload-form").addEventListener("submit", upload);
  $("robot").addEventListener("change", () => {
    state.robot = $("robot").value;
    renderRobotInfo();
    clearMessage();
    refresh();
  });
  $("robot-form").addEventListener("submit", addRobot);
  $("robot-file").addEventListener("change", readRobotFile);
  const id = () => (state.terrain ? state.terrain.id : "terrain");
  $("dl-route").addEventListener("click", () => state.route &&
    download(`${id()}-route.geojson`, JSON.stringify(state.route.geojson, null, 1), "application/geo+json"));
  $("dl-mission").addEventListener("click", () => currentMission() &&
    download(`${id()}-mission.geojson`, JSON.stringify(state.mission.geojson, null, 1), "application/geo+json"));
  $("dl-range-one-way").addEventListener("click", () => state.ranges &&
    download(`${id()}-range-one-way.geojson`, JSON.stringify(state.ranges[0].answer.geojson, null, 1), "application/geo+json"));
  $("dl-range-round-trip").addEventListener("click", () => state.ranges &&
    download(`${id()}-range-out-and-back.geojson`, JSON.stringify(state.ranges[1].answer.geojson, null, 1), "application/geo+json"));
  $("dl-png").addEventListener("click", () => {
    const a = document.createElement("a");
    a.href = $("map").toDataURL("image/png");
    a.download = `${id()}-${state.mode}.png`;
    document.body.append(a);
    a.click();
    a.remove();
  });
  new ResizeObserver(() => map.draw()).observe($("map-wrap"));
  new ResizeObserver(() => profileReadout(null)).observe($("profile").parentElement);
}

// The lists the page needs (surfaces, robots), then the first terrain.
async function load() {
  const seq = begin();
  let ok = false;
  try {
    const surfaces = await api("/surfaces");
    state.surfaces = surfaces.data;
    await loadRobots(new URLSearchParams(location.search).get("robot"));
    ok = true;
  } catch (err) {
    showProblem(err, "GET /surfaces, /robots: ");
  } finally {
    end(seq, ok);
  }
  try {
    await loadTerrains(new URLSearchParams(location.search).get("terrain") || DEFAULT_TERRAIN);
  } catch (err) {
    showProblem(err, "GET /terrains: ");
    document.body.dataset.state = "error";
  }
}

function main() {
  wire();
  render();
  return load();
}

// For tests and the console: map coordinates [m] <-> page points.
window.hexcot = {
  toClient: (x, y) => map.toClient(x, y),
  toMap: (clientX, clientY) => map.toMap(clientX, clientY),
  view: () => ({ ...map.zoom, ...map.view }),
  boxes: () => map.boxes,
  contours: () => map.contours.map(({ prefix, text, rings }) => ({ prefix, text, rings: rings.length,
                                                                  points: rings.reduce((n, r) => n + r.length, 0) })),
  profileClientX: (distance) => profileClientX($("profile"), distance),
  utmToLonLat: (x, y, crs) => utmToLonLat(x, y, utmZone(crs)),
  lonLatToUtm: (lon, lat, crs) => lonLatToUtm(lon, lat, utmZone(crs)),
  state,
};

main();
