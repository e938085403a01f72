// Local metres (x east, y north from the scenario's origin) <-> WGS84, flat-earth at the
// origin's latitude (the metres per degree of gcs_planner.terrain_io.metres_per_degree), and
// the terrain height under a point from the coarse grid of hillshade.json.

export function metresPerDegree(latDeg) {
  const phi = (latDeg * Math.PI) / 180;
  const north = 111132.954 - 559.822 * Math.cos(2 * phi) + 1.175 * Math.cos(4 * phi);
  const east = 111412.84 * Math.cos(phi) - 93.5 * Math.cos(3 * phi) + 0.118 * Math.cos(5 * phi);
  return { east, north };
}

export function toLatLon(origin, xM, yM) {
  const m = metresPerDegree(origin.lat_deg);
  return { lat: origin.lat_deg + yM / m.north, lon: origin.lon_deg + xM / m.east };
}

export function toLocal(origin, latDeg, lonDeg) {
  const m = metresPerDegree(origin.lat_deg);
  return { x: (lonDeg - origin.lon_deg) * m.east, y: (latDeg - origin.lat_deg) * m.north };
}

// Bilinear height (m AMSL) at local (x, y) from meta.heights; clamped to the grid.
export function heightAt(meta, xM, yM) {
  const h = meta.heights;
  const grid = h.rows_north_to_south;
  const rows = grid.length;
  const cols = grid[0].length;
  const clamp = (v, hi) => Math.min(Math.max(v, 0), hi);
  const c = clamp(xM / h.dx_m, cols - 1);
  const r = clamp((h.top_y_m - yM) / h.dy_m, rows - 1);
  const c0 = Math.min(Math.floor(c), cols - 2 < 0 ? 0 : cols - 2);
  const r0 = Math.min(Math.floor(r), rows - 2 < 0 ? 0 : rows - 2);
  const c1 = Math.min(c0 + 1, cols - 1);
  const r1 = Math.min(r0 + 1, rows - 1);
  const fc = c - c0;
  const fr = r - r0;
  const top = grid[r0][c0] * (1 - fc) + grid[r0][c1] * fc;
  const bottom = grid[r1][c0] * (1 - fc) + grid[r1][c1] * fc;
  return top * (1 - fr) + bottom * fr;
}

// QGC WPL 110 text -> [{seq, frame, command, lat, lon, alt}] (navigation items with a position).
export function parseWaypoints(text) {
  const items = [];
  for (const line of text.split(/\r?\n/).slice(1)) {
    const f = line.trim().split(/\t/);
    if (f.length < 12) continue;
    const item = {
      seq: Number(f[0]),
      frame: Number(f[2]),
      command: Number(f[3]),
      lat: Number(f[8]),
      lon: Number(f[9]),
      alt: Number(f[10]),
    };
    if (item.lat !== 0 || item.lon !== 0) items.push(item);
  }
  return items;
}
