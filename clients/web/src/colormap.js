// Colour maps for per-vertex fields: viridis (sequential) for fields of one sign, and a
// blue-white-red diverging map (ColorBrewer RdBu, reversed) centred on zero for signed
// fields such as mean curvature. Colours go into a Float32Array (3 per vertex, linear
// RGB, as three.js expects vertex colours) that becomes the GPU colour buffer as it is.

const VIRIDIS = [
  [68, 1, 84], [72, 40, 120], [62, 73, 137], [49, 104, 142], [38, 130, 142],
  [31, 158, 137], [53, 183, 121], [109, 205, 89], [180, 222, 44], [253, 231, 37],
];
const DIVERGING = [
  [5, 48, 97], [33, 102, 172], [67, 147, 195], [146, 197, 222], [209, 229, 240],
  [247, 247, 247], [253, 219, 199], [244, 165, 130], [214, 96, 77], [178, 24, 43],
  [103, 0, 31],
];

export const MAPS = { viridis: VIRIDIS, diverging: DIVERGING };

// 256-entry lookup tables of a map: sRGB bytes (for the legend) and linear RGB floats
// (for the vertex colours)
function lut(stops) {
  const t = new Uint8Array(256 * 3);
  for (let i = 0; i < 256; i++) {
    const x = (i / 255) * (stops.length - 1);
    const k = Math.min(Math.floor(x), stops.length - 2), f = x - k;
    for (let c = 0; c < 3; c++) t[3 * i + c] = Math.round(stops[k][c] * (1 - f) + stops[k + 1][c] * f);
  }
  return t;
}
function linear(srgb) {
  const t = new Float32Array(srgb.length);
  for (let i = 0; i < srgb.length; i++) {
    const c = srgb[i] / 255;
    t[i] = c <= 0.04045 ? c / 12.92 : ((c + 0.055) / 1.055) ** 2.4;
  }
  return t;
}
const LUTS = { viridis: lut(VIRIDIS), diverging: lut(DIVERGING) };
const LINEAR = { viridis: linear(LUTS.viridis), diverging: linear(LUTS.diverging) };

// Scalar value of vertex i (the length for a vector field).
export function scalarAt(data, dims, i) {
  if (dims === 1) return data[i];
  let s = 0;
  for (let c = 0; c < dims; c++) s += data[dims * i + c] ** 2;
  return Math.sqrt(s);
}

// The p-quantile (0..1) of the field's scalar values, from at most 200k samples.
export function quantiles(data, dims, ps, abs = false) {
  const n = data.length / dims;
  const step = Math.max(1, Math.floor(n / 200000));
  const s = new Float32Array(Math.ceil(n / step));
  let k = 0;
  for (let i = 0; i < n; i += step) {
    const v = scalarAt(data, dims, i);
    s[k++] = abs ? Math.abs(v) : v;
  }
  const sorted = s.subarray(0, k).sort();
  return ps.map((p) => sorted[Math.min(k - 1, Math.max(0, Math.round(p * (k - 1))))]);
}

// The colour scale of a field: {map, lo, hi, diverging}. Signed fields get the diverging
// map, symmetric about zero; `robust` clamps at the 5th/95th percentile (of |v| for signed fields) so that a few
// extreme vertices (curvature at a spike) do not wash the rest out.
export function scaleFor(field, robust) {
  const { min, max, data, dims } = field;
  const diverging = dims === 1 && min < 0 && max > 0;
  if (diverging) {
    const m = robust ? quantiles(data, dims, [0.95], true)[0] : Math.max(-min, max);
    return { map: 'diverging', lo: -(m || 1), hi: m || 1, diverging };
  }
  let [lo, hi] = robust ? quantiles(data, dims, [0.05, 0.95]) : [min, max];
  if (!(hi > lo)) { lo = min; hi = max > min ? max : min + 1; }
  return { map: 'viridis', lo, hi, diverging };
}

// Fill out (Float32Array, 3 per vertex) with the colours of the field under scale.
export function colorize(field, scale, out) {
  const { data, dims } = field;
  const table = LINEAR[scale.map];
  const n = data.length / dims;
  const inv = 255 / (scale.hi - scale.lo);
  for (let i = 0; i < n; i++) {
    let t = (scalarAt(data, dims, i) - scale.lo) * inv;
    t = t < 0 ? 0 : t > 255 ? 255 : t;
    const j = 3 * (t | 0);
    out[3 * i] = table[j];
    out[3 * i + 1] = table[j + 1];
    out[3 * i + 2] = table[j + 2];
  }
  return out;
}

// Draw the map as a horizontal bar on a canvas.
export function drawBar(canvas, map) {
  const g = canvas.getContext('2d');
  const table = LUTS[map];
  const w = canvas.width, h = canvas.height;
  for (let x = 0; x < w; x++) {
    const j = 3 * Math.round((x / (w - 1)) * 255);
    g.fillStyle = `rgb(${table[j]},${table[j + 1]},${table[j + 2]})`;
    g.fillRect(x, 0, 1, h);
  }
}

// A short, readable number for labels.
export function fmt(x) {
  if (!Number.isFinite(x)) return String(x);
  if (x === 0) return '0';
  const a = Math.abs(x);
  if (a >= 1e5 || a < 1e-3) return x.toExponential(2);
  return Number(x.toPrecision(4)).toString();
}
