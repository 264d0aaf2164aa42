// WGS 84 / UTM (EPSG:326zz north, EPSG:327zz south) <-> longitude and latitude [degrees], for the hover readout
// and typed lon/lat points. Krüger's series in the third flattening n to n^3 (Karney 2011, eq. 35-36 truncated;
// the formulas of the "Universal Transverse Mercator coordinate system" article): about a millimetre within a
// zone, far below the 1e-6 degree (0.1 m) the page shows. Other CRSs (UPS, national grids, WKT) get no lon/lat.

const A_WGS84 = 6378137.0;
const F_WGS84 = 1 / 298.257223563;
const K0 = 0.9996;
const E0 = 500000.0;
const N0_SOUTH = 10000000.0;

const n = F_WGS84 / (2 - F_WGS84);
const n2 = n * n, n3 = n2 * n;
const A = (A_WGS84 / (1 + n)) * (1 + n2 / 4 + (n2 * n2) / 64);
const ALPHA = [n / 2 - (2 * n2) / 3 + (5 * n3) / 16, (13 * n2) / 48 - (3 * n3) / 5, (61 * n3) / 240];
const BETA = [n / 2 - (2 * n2) / 3 + (37 * n3) / 96, n2 / 48 + n3 / 15, (17 * n3) / 480];
const DELTA = [2 * n - (2 * n2) / 3 - 2 * n3, (7 * n2) / 3 - (8 * n3) / 5, (56 * n3) / 15];
const C = (2 * Math.sqrt(n)) / (1 + n);
const RAD = Math.PI / 180;

// {zone, south} of a CRS string 'EPSG:326zz' / 'EPSG:327zz' (zz in 01..60), else null.
export function utmZone(crs) {
  const m = /^EPSG:32([67])(\d\d)$/i.exec(String(crs || "").trim());
  if (!m) return null;
  const zone = Number(m[2]);
  if (zone < 1 || zone > 60) return null;
  return { zone, south: m[1] === "7" };
}

function centralMeridian(zone) {
  return (zone - 1) * 6 - 180 + 3;
}

// [lon, lat] [degrees] of a UTM point (x easting, y northing [m]).
export function utmToLonLat(x, y, { zone, south }) {
  const xi = (y - (south ? N0_SOUTH : 0)) / (K0 * A);
  const eta = (x - E0) / (K0 * A);
  let xi1 = xi, eta1 = eta;
  for (let j = 1; j <= 3; j++) {
    xi1 -= BETA[j - 1] * Math.sin(2 * j * xi) * Math.cosh(2 * j * eta);
    eta1 -= BETA[j - 1] * Math.cos(2 * j * xi) * Math.sinh(2 * j * eta);
  }
  const chi = Math.asin(Math.sin(xi1) / Math.cosh(eta1));
  let phi = chi;
  for (let j = 1; j <= 3; j++) phi += DELTA[j - 1] * Math.sin(2 * j * chi);
  const lon = centralMeridian(zone) + Math.atan2(Math.sinh(eta1), Math.cos(xi1)) / RAD;
  return [lon, phi / RAD];
}

// [x, y] [m] in the UTM zone of a lon/lat point [degrees].
export function lonLatToUtm(lon, lat, { zone, south }) {
  const phi = lat * RAD;
  let dl = lon - centralMeridian(zone);
  dl = (((dl + 180) % 360) + 360) % 360 - 180;  // the same meridian however the longitude is written
  const lam = dl * RAD;
  const s = Math.sin(phi);
  const t = Math.sinh(Math.atanh(s) - C * Math.atanh(C * s));
  const xi1 = Math.atan2(t, Math.cos(lam));
  const eta1 = Math.atanh(Math.sin(lam) / Math.sqrt(1 + t * t));
  let x = eta1, y = xi1;
  for (let j = 1; j <= 3; j++) {
    x += ALPHA[j - 1] * Math.cos(2 * j * xi1) * Math.sinh(2 * j * eta1);
    y += ALPHA[j - 1] * Math.sin(2 * j * xi1) * Math.cosh(2 * j * eta1);
  }
  return [E0 + K0 * A * x, (south ? N0_SOUTH : 0) + K0 * A * y];
}
