// Small SVG charts: lines (with optional point markers) and filled bands over shared axes.

const NS = "http://www.w3.org/2000/svg";
const PAD = { left: 48, right: 8, top: 8, bottom: 22 };

function el(name, attrs, text) {
  const node = document.createElementNS(NS, name);
  for (const [key, value] of Object.entries(attrs)) node.setAttribute(key, value);
  if (text !== undefined) node.textContent = text;
  return node;
}

function range(values) {
  let lo = Infinity;
  let hi = -Infinity;
  for (const v of values) {
    if (Number.isFinite(v)) {
      lo = Math.min(lo, v);
      hi = Math.max(hi, v);
    }
  }
  if (!Number.isFinite(lo)) return [0, 1];
  if (hi === lo) return [lo - 1, hi + 1];
  return [lo, hi];
}

// Ticks with as many decimals as the span needs (a cost of 19767.03 to 19772.24 is not "19.8k").
function labeller(lo, hi) {
  const digits = Math.max(0, Math.min(3, Math.ceil(-Math.log10((hi - lo) / 4))));
  return (v) => (Math.abs(v) >= 1e7 ? v.toExponential(2) : v.toFixed(digits));
}

// series: [{points: [[x, y]], colour, width, dash, markers, name}]
// bands: [{points: [[x, lo, hi]], colour}]
export function drawChart(svg, { series = [], bands = [], xLabel = "", yLabel = "" }) {
  svg.replaceChildren();
  const box = svg.viewBox.baseVal;
  const width = box.width;
  const height = box.height;
  const xs = [];
  const ys = [];
  for (const s of series) for (const [x, y] of s.points) xs.push(x), ys.push(y);
  for (const b of bands) for (const [x, lo, hi] of b.points) xs.push(x), ys.push(lo, hi);
  const [x0, x1] = range(xs);
  const [y0, y1] = range(ys);
  const sx = (x) => PAD.left + ((x - x0) / (x1 - x0)) * (width - PAD.left - PAD.right);
  const sy = (y) => height - PAD.bottom - ((y - y0) / (y1 - y0)) * (height - PAD.top - PAD.bottom);
  svg.append(el("line", { class: "axis", x1: PAD.left, y1: sy(y0), x2: width - PAD.right, y2: sy(y0) }));
  svg.append(el("line", { class: "axis", x1: PAD.left, y1: PAD.top, x2: PAD.left, y2: sy(y0) }));
  const yTick = labeller(y0, y1);
  const xTick = labeller(x0, x1);
  for (const y of [y0, (y0 + y1) / 2, y1]) {
    svg.append(el("text", { x: PAD.left - 3, y: sy(y) + 3, "text-anchor": "end" }, yTick(y)));
  }
  for (const [x, anchor] of [[x0, "start"], [x1, "end"]]) {
    svg.append(el("text", { x: sx(x), y: height - PAD.bottom + 10, "text-anchor": anchor }, xTick(x)));
  }
  svg.append(el("text", { x: width / 2, y: height - 2, "text-anchor": "middle" }, xLabel));
  svg.append(el("text", { x: PAD.left + 4, y: PAD.top + 2, "dominant-baseline": "hanging" }, yLabel));
  for (const b of bands) {
    if (!b.points.length) continue;
    const upper = b.points.map(([x, , hi]) => `${sx(x)},${sy(hi)}`);
    const lower = b.points.map(([x, lo]) => `${sx(x)},${sy(lo)}`).reverse();
    svg.append(el("polygon", { points: [...upper, ...lower].join(" "), fill: b.colour, stroke: "none" }));
  }
  for (const s of series) {
    if (!s.points.length) continue;
    const points = s.points.map(([x, y]) => `${sx(x)},${sy(y)}`).join(" ");
    if (s.markers) {
      for (const [x, y] of s.points) {
        svg.append(el("circle", { cx: sx(x), cy: sy(y), r: 2.5, fill: s.colour, class: s.name || "" }));
      }
    } else {
      const attrs = { points, fill: "none", stroke: s.colour, "stroke-width": s.width || 1.2 };
      if (s.dash) attrs["stroke-dasharray"] = s.dash;
      if (s.name) attrs.class = s.name;
      svg.append(el("polyline", attrs));
    }
  }
}
