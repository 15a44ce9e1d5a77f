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

// Axis tick labels with just enough decimals to tell neighbouring ticks apart (a nearly
// constant z = 6 m must not read "6, 6, 6").
export function formatTicks(splits) {
  const step = splits.length > 1 ? Math.abs(splits[1] - splits[0]) : 0;
  const magnitude = Math.max(...splits.map((v) => Math.abs(v)));
  if (magnitude >= 1e5 || (magnitude > 0 && magnitude < 1e-4 && step < 1e-4)) return splits.map((v) => (v === 0 ? '0' : v.toExponential(2)));
  const decimals = step > 0 ? Math.min(9, Math.max(0, Math.ceil(-Math.log10(step) - 1e-9))) : 0;
  return splits.map((v) => v.toFixed(decimals));
}

// An external-controller session's link, for the live view: "connected · round trip
// 0.18 ms (p99 4.90 ms) · late 0 · timeouts 0", or "waiting for a controller" before one
// connects; '' for a built-in law (no link).
// Where an external-controller session that has no controller yet takes one: the
// controller socket on this server (WebSocket) or the DDS topics; '' otherwise.
export function controllerHint(session, loc) {
  const link = session?.controller_link;
  if (!link || link.transport === 'replay' || link.connected) return '';
  if (session.state !== 'running' && session.state !== 'paused') return '';
  if (link.transport === 'dds') {
    return 'Waiting for a controller on DDS: it reads amsim/control_request and writes amsim/control_command ' +
      `(amsim controller --transport dds --session ${session.id} --law smc).`;
  }
  const scheme = loc?.protocol === 'https:' ? 'wss' : 'ws';
  const url = `${scheme}://${loc?.host ?? '127.0.0.1:8080'}/api/sessions/${session.id}/control`;
  return `Waiting for a controller: connect it to ${url} ` +
    `(amsim controller --transport websocket --session ${session.id} --law smc --server ${loc?.origin ?? `http://${loc?.host}`}).`;
}

export function controllerLinkText(link) {
  if (!link || typeof link !== 'object') return '';
  if (link.transport === 'replay') return `replayed from its log (${link.replayed_controls ?? 0} controls)`;
  const rt = link.round_trip ?? {};
  const state = link.connected ? (link.waiting ? 'connected, waiting for its command' : 'connected') : 'waiting for a controller';
  return `${link.transport} ${link.sync}: ${state} · round trip ${formatLateness(rt.p50)} (p99 ${formatLateness(rt.p99)})` +
    ` · late ${link.late ?? 0} · timeouts ${link.timeouts ?? 0}`;
}
