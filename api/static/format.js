// Numbers for people: 4 significant digits with an SI prefix (57.20 mJ, 15.89 µWh), lengths in mm / m / km,
// durations in s / min / h. The page keeps the exact value beside each (a data-value attribute).

const PREFIXES = { "-12": "p", "-9": "n", "-6": "µ", "-3": "m", "0": "", "3": "k", "6": "M", "9": "G" };

// {factor, prefix} bringing |v| into [1, 1000) (clamped to the prefixes from `lo` to `hi` powers of ten).
export function siScale(v, lo = -12, hi = 9) {
  if (!Number.isFinite(v) || v === 0) return { factor: 1, prefix: "" };
  let p = 3 * Math.floor(Math.log10(Math.abs(v)) / 3);
  if (Math.abs(v) / 10 ** p >= 999.95) p += 3;  // 999.97 rounds to "1000": say 1.000 k instead
  p = Math.min(hi, Math.max(lo, p));
  return { factor: 10 ** p, prefix: PREFIXES[String(p)] };
}

export function missing(v) {
  return v === null || v === undefined || !Number.isFinite(v);
}

export function si(v, unit, { digits = 4, lo = -12, hi = 9 } = {}) {
  if (missing(v)) return "—";
  if (v === 0) return `0 ${unit}`;
  const { factor, prefix } = siScale(v, lo, hi);
  return `${(v / factor).toPrecision(digits)} ${prefix}${unit}`;
}

export function fmtLength(m) {
  return si(m, "m", { lo: -3, hi: 3 });
}

// Heights: metres (or mm), never km: a 1072 m summit is not "1.072 km".
export function fmtHeight(m) {
  return si(m, "m", { lo: -3, hi: 0 });
}

export function fmtArea(m2) {
  if (missing(m2)) return "—";
  if (Math.abs(m2) >= 1e6) return `${(m2 / 1e6).toPrecision(4)} km²`;
  return `${m2 === 0 ? "0" : m2.toPrecision(4)} m²`;
}

export function fmtDuration(s) {
  if (missing(s)) return "—";
  if (Math.abs(s) >= 7200) return `${(s / 3600).toPrecision(4)} h`;
  if (Math.abs(s) >= 120) return `${(s / 60).toPrecision(4)} min`;
  return `${s === 0 ? "0" : s.toPrecision(4)} s`;
}

// 3 significant digits, never an exponent: a route over its budget uses "2525 %" (the CLI's "2524.6%"), not
// "2.52e+3 %".
export function fmtPercent(fraction) {
  if (missing(fraction)) return "—";
  const pct = fraction * 100;
  return `${Math.abs(pct) >= 999.5 ? pct.toFixed(0) : pct.toPrecision(3)} %`;
}

// A short plain number (tick labels, coordinates): up to `digits` significant digits, no trailing zeros.
export function fmtNumber(v, digits = 4) {
  if (missing(v)) return "—";
  return String(Number(v.toPrecision(digits)));
}
