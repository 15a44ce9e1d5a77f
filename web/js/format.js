// Number and metric formatting for tables and status lines.

import { COORDINATES } from './channels.js';
import { coordinateNamesOf } from './vehicle.js';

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

// A per-coordinate metric ({x: .., y: .., ...} or an array) as one value per coordinate
// named in `names` (the vehicle's; the paper's 8 by default), in that order (undefined
// where absent).
export function perCoordinate(metric, names = COORDINATES) {
  if (Array.isArray(metric)) return names.map((_, i) => metric[i]);
  if (metric && typeof metric === 'object') return names.map((name) => metric[name]);
  return names.map(() => undefined);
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

// The metrics the convergence check covers (server/engine/convergence.hpp); the others
// (settling time, chattering) are not checked.
export const CONVERGENCE_METRICS = ['rms', 'max_abs', 'final', 'peak_u', 'integral_u_sq'];

export const CONVERGENCE_CHECK = 'the convergence check (the run repeated at dt/2 and dt/4, amsim run --convergence)';

// One metric value with the convergence check's entry for it ({converged, error_estimate,
// relative_change, order}, or undefined when not checked): {text, unconverged, title}.
// A value that is not converged reads "0.699 ± 0.023" with Richardson's error estimate, or
// "0.699 ± ≥0.014" with the change at dt/2 when the runs are not yet in the asymptotic
// range (no estimate); the title names the check.
export function markedValue(value, entry) {
  const text = formatNumber(value);
  if (!entry || typeof entry !== 'object' || entry.converged !== false || !Number.isFinite(value)) {
    return { text, unconverged: false, title: entry && entry.converged ? `converged: ${CONVERGENCE_CHECK} estimates an error within 1%` : '' };
  }
  const change = Number.isFinite(entry.relative_change) ? entry.relative_change * Math.abs(value) : undefined;
  let margin = '?';
  let why;
  if (Number.isFinite(entry.error_estimate)) {
    margin = formatNumber(entry.error_estimate, 2);
    why = `its estimated discretization error is ${formatNumber(entry.error_estimate, 2)} (Richardson, observed order ${formatNumber(entry.order, 3)})`;
  } else {
    if (change !== undefined) margin = `≥${formatNumber(change, 2)}`;
    why = `the runs are not in the asymptotic range (observed order ${formatNumber(entry.order, 3)}); the value moves by ${formatNumber(100 * entry.relative_change, 2)}% at dt/2`;
  }
  return {
    text: `${text} ± ${margin}`,
    unconverged: true,
    title: `not converged to 1%: by ${CONVERGENCE_CHECK}, ${why}`,
  };
}

// Rows of formatted cells for a metrics object, in METRIC_ROWS order; rows the server did
// not send are left out. With the session's convergence report ({rms: {x: entry, ...}, ...})
// each row also has `marks`: per cell {unconverged, title} (markedValue), and the cells of
// values that are not converged carry their ± margin. One cell per coordinate in `names`.
export function metricsTable(metrics, convergence, names = COORDINATES) {
  if (!metrics || typeof metrics !== 'object') return [];
  const report = convergence && typeof convergence === 'object' && !convergence.error ? convergence : null;
  return METRIC_ROWS.filter(([key]) => metrics[key] !== undefined).map(([key, label]) => {
    const entries = report && CONVERGENCE_METRICS.includes(key) ? perCoordinate(report[key], names) : null;
    const marked = perCoordinate(metrics[key], names).map((v, k) => markedValue(v, entries ? entries[k] : undefined));
    return {
      key,
      label,
      cells: marked.map((m) => m.text),
      marks: marked.map((m) => ({ unconverged: m.unconverged, title: m.title })),
    };
  });
}

// What a session's page says about its metrics' convergence: {state, text} with state
// 'checked' (text counts what is not converged), 'pending', 'failed', or 'unchecked' (a
// real-time session, an external law, or a fast session started without the check).
// Counts over the session's vehicle's coordinates.
export function convergenceStatus(session) {
  if (!session || typeof session !== 'object') return { state: 'unchecked', text: '' };
  const steps = 'dt/2 and dt/4 beside it: 6× this run\'s steps';
  if (session.convergence === undefined) {
    if (session.mode === 'realtime') {
      return { state: 'unchecked', text: 'Real-time session: its metrics were not checked for convergence (a fast session of a built-in law is checked at dt, dt/2, dt/4).' };
    }
    return { state: 'unchecked', text: 'Not checked for convergence (start the session with the convergence check to see which digits to trust).' };
  }
  if (session.convergence === null) return { state: 'pending', text: `Checking convergence (${steps})…` };
  if (session.convergence.error) return { state: 'failed', text: `The convergence check failed: ${session.convergence.error}` };
  let total = 0;
  let bad = 0;
  for (const key of CONVERGENCE_METRICS) {
    for (const entry of perCoordinate(session.convergence[key], coordinateNamesOf(session))) {
      if (!entry) continue;
      total += 1;
      if (entry.converged === false) bad += 1;
    }
  }
  const dt = typeof session.dt === 'number' ? ` (dt = ${formatNumber(session.dt)} s)` : '';
  return {
    state: 'checked',
    bad,
    total,
    text: bad === 0
      ? `Convergence checked${dt}, ${steps}: every checked metric is converged to 1%.`
      : `Convergence checked${dt}, ${steps}: ${bad} of ${total} metric values are not converged to 1% (greyed, with ± their estimated error; settling time and chattering are not checked).`,
  };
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
