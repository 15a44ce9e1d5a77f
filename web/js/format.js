// Number and metric formatting for tables and status lines.

import { COORDINATES } from './channels.js';

// Four significant digits, exponent form for very large or small magnitudes; missing or
// non-finite values (the server sends NaN as null) show as an em dash.
export function formatNumber(value, digits = 4) {
  if (typeof value !== 'number' || !Number.isFinite(value)) return '—';
  if (value === 0) return '0';
  const magnitude = Math.abs(value);
  if (magnitude >= 1e5 || magnitude < 1e-3) return value.toExponential(digits - 1).replace(/\.?0+e/, 'e');
  const text = value.toPrecision(digits);
  return text.includes('.') ? text.replace(/\.?0+$/, '') : text;
}

export function formatSimTime(t) {
  return typeof t === 'number' && Number.isFinite(t) ? `${t.toFixed(3)} s` : '—';
}

// Lateness arrives in seconds; people read it in milliseconds.
export function formatLateness(seconds) {
  return typeof seconds === 'number' && Number.isFinite(seconds) ? `${(seconds * 1000).toFixed(2)} ms` : '—';
}

// A per-coordinate metric ({x: .., y: .., ...} or an array of 8) as 8 values in
// coordinate order (undefined where absent).
export function perCoordinate(metric) {
  if (Array.isArray(metric)) return COORDINATES.map((_, i) => metric[i]);
  if (metric && typeof metric === 'object') return COORDINATES.map((name) => metric[name]);
  return COORDINATES.map(() => undefined);
}

export const METRIC_ROWS = [
  ['rms', 'RMS error'],
  ['max_abs', 'max |e|'],
  ['final', 'final e'],
  ['settling_time', 'settling time (s)'],
  ['chattering', 'chattering (TV of u)'],
  ['peak_u', 'peak |u|'],
  ['integral_u_sq', '∫u² dt'],
];

// Rows of formatted cells for a metrics object, in METRIC_ROWS order; rows the server did
// not send are left out.
export function metricsTable(metrics) {
  if (!metrics || typeof metrics !== 'object') return [];
  return METRIC_ROWS.filter(([key]) => metrics[key] !== undefined).map(([key, label]) => ({
    key,
    label,
    cells: perCoordinate(metrics[key]).map((v) => formatNumber(v)),
  }));
}
