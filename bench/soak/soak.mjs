#!/usr/bin/env node
// Soak run of `amsim serve` (issue 15, "Endurance"; a measurement, not a test, not in CI).
// Starts its own server as bench/load/load.mjs does (ephemeral 127.0.0.1 port, the archive on
// in a fresh temp data dir, DDS on on a domain of its own: the defaults a user gets) and keeps
// N real-time sessions alive for M minutes while it churns everything a long-lived server
// sees: finite runs finish and are replaced, open-ended runs are stopped or deleted and
// replaced, /stream clients at 30 Hz connect and disconnect, gains are patched live over
// HTTP and over /api/ws. Every 10 s it samples the server (RSS, CPU, steps/s against due,
// lateness, frames, archive queue); at the end it checks the archive run by run and reads
// the server's log. Prints one JSON summary line and a verdict per criterion; writes
// PREFIX.csv (the time series), PREFIX.json (the summary) and PREFIX.log (the server's log).
//
// Usage: node bench/soak/soak.mjs [--sessions 200] [--minutes 30] [--short] [options] [-- serve args]
// (--help lists the options). Exit status: 0 when every criterion passes, 1 when one fails,
// 2 for bad arguments.
import { createRequire } from 'node:module';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { startServe } from '../../tests/support/server_process.mjs';
import { maxOf, median, minOf, quantile } from '../../tests/support/stats.mjs';

const require = createRequire(new URL('../../tests/server/package.json', import.meta.url));
const WebSocket = require('ws');

// ---- parameters -------------------------------------------------------------------------

const HELP = `usage: node bench/soak/soak.mjs [options] [-- extra amsim serve args]
  --sessions N          real-time sessions kept alive (default 200; --short: 20)
  --minutes M           whole soak, warm-up included (default 30; --short: 3)
  --warmup-s S          first seconds left out of the RSS and lateness criteria (default 120; --short: 60)
  --sample-s S          seconds between samples (default 10)
  --short               a quick self-check: 20 sessions, 3 minutes, 60 s warm-up, shorter lives,
                        -- --history-samples 1000 (a 10 s history ring, full within the warm-up)
  --controllers LIST    controller mix as name[/dt]:weight, dt default 1e-3 (default smc:3,nftsmc:1,anftsmc/1e-4:0.1;
                        ANFTSMC+NDO diverges on the paper scenario at dt >= 2e-4, so it runs at 1e-4, 10x the steps)
  --fixed               a fixed load: each slot keeps its controller and dt (the mix dealt out by
                        weight once) and its finite duration, so what runs at each rate is the
                        same all soak long and a drift measures the server, not the load
  --finite-fraction F   share of sessions with a finite duration (default 0.5)
  --anchor-fraction F   share of open-ended sessions never retired (default 0.1)
  --duration-s A,B      finite durations, uniform in [A, B] s (default 60,240; --short: 20,60)
  --retire-per-min R    open-ended sessions stopped or deleted (and replaced) per minute (default 20; --short: 6)
  --clients C           /stream clients kept connected (default: one per session)
  --client-life-s A,B   a client's life, uniform in [A, B] s (default 5,60; --short: 5,30)
  --patches-per-min P   live gain patches per minute, half over HTTP, half over /api/ws (default 120; --short: 30)
  --archive-hz HZ       each session's archive_hz (default: the server's, 100 Hz). The server runs
                        with --archive-max-mb 0 unless the serve args set it: 200 sessions at 100 Hz
                        write 12 MB/s, and retention would delete ended runs before the check reads
                        them (a 30-min soak leaves about 20 GB in its temp dir, deleted at the end)
  --drift-tolerance F   relative rise of a lateness p99 counted as drift (default 0.25) ...
  --drift-floor-ms MS   ... and by at least this much (default 0.1)
  --rss-limit-pct P     RSS growth criterion (default 5)
  --seed S              random seed of the churn (default 1)
  --out PREFIX          output files PREFIX.csv/.json/.log (default bench/soak/results/soak-<UTC time>)
  --amsim PATH          the binary (default build/amsim of this checkout)`;

function parseArgs(argv) {
  const dashdash = argv.indexOf('--');
  const serveExtra = dashdash >= 0 ? argv.slice(dashdash + 1) : [];
  const args = dashdash >= 0 ? argv.slice(0, dashdash) : argv;
  const short = args.includes('--short');
  const o = {
    // The short mode's warm-up is a third of its run: the ended sessions kept in memory
    // (--max-sessions N + 10) take about 50 s to reach their number with its short runs.
    sessions: short ? 20 : 200, minutes: short ? 3 : 30, warmupS: short ? 60 : 120, sampleS: 10,
    controllers: 'smc:3,nftsmc:1,anftsmc/1e-4:0.1', finiteFraction: 0.5, anchorFraction: 0.1,
    durationS: short ? [20, 60] : [60, 240], retirePerMin: short ? 6 : 20, clients: null,
    clientLifeS: short ? [5, 30] : [5, 60], patchesPerMin: short ? 30 : 120, archiveHz: null,
    driftTolerance: 0.25, driftFloorMs: 0.1, rssLimitPct: 5, seed: 1, out: null,
    amsim: new URL('../../build/amsim', import.meta.url).pathname, short, serveExtra,
  };
  const num = (name, v) => {
    const x = Number(v);
    if (v === undefined || !Number.isFinite(x)) usage(`${name} needs a number, got '${v}'`);
    return x;
  };
  const range = (name, v) => {
    const parts = String(v).split(',').map(Number);
    if (parts.length !== 2 || !parts.every(Number.isFinite) || parts[0] <= 0 || parts[1] < parts[0])
      usage(`${name} needs A,B with 0 < A <= B, got '${v}'`);
    return parts;
  };
  for (let i = 0; i < args.length; i++) {
    const a = args[i];
    const v = args[i + 1];
    switch (a) {
      case '--short': break;
      case '--help': case '-h': console.log(HELP); process.exit(0); break;
      case '--sessions': o.sessions = num(a, v); i++; break;
      case '--minutes': o.minutes = num(a, v); i++; break;
      case '--warmup-s': o.warmupS = num(a, v); i++; break;
      case '--sample-s': o.sampleS = num(a, v); i++; break;
      case '--controllers': o.controllers = v; i++; break;
      case '--fixed': o.fixed = true; break;
      case '--finite-fraction': o.finiteFraction = num(a, v); i++; break;
      case '--anchor-fraction': o.anchorFraction = num(a, v); i++; break;
      case '--duration-s': o.durationS = range(a, v); i++; break;
      case '--retire-per-min': o.retirePerMin = num(a, v); i++; break;
      case '--clients': o.clients = num(a, v); i++; break;
      case '--client-life-s': o.clientLifeS = range(a, v); i++; break;
      case '--patches-per-min': o.patchesPerMin = num(a, v); i++; break;
      case '--archive-hz': o.archiveHz = num(a, v); i++; break;
      case '--drift-tolerance': o.driftTolerance = num(a, v); i++; break;
      case '--drift-floor-ms': o.driftFloorMs = num(a, v); i++; break;
      case '--rss-limit-pct': o.rssLimitPct = num(a, v); i++; break;
      case '--seed': o.seed = num(a, v); i++; break;
      case '--out': o.out = v; i++; break;
      case '--amsim': o.amsim = v; i++; break;
      default: usage(`unknown option '${a}'`);
    }
  }
  if (!Number.isInteger(o.sessions) || o.sessions < 1) usage('--sessions must be a whole number >= 1');
  if (o.minutes <= 0 || o.sampleS <= 0 || o.warmupS < 0) usage('--minutes and --sample-s must be > 0, --warmup-s >= 0');
  if (o.warmupS + 3 * o.sampleS > o.minutes * 60) usage('the soak must be longer than the warm-up plus three samples');
  for (const [name, f] of [['--finite-fraction', o.finiteFraction], ['--anchor-fraction', o.anchorFraction]])
    if (!(f >= 0 && f <= 1)) usage(`${name} must be in [0, 1]`);
  if (o.archiveHz !== null && !(o.archiveHz >= 0)) usage('--archive-hz must be >= 0 (0 = every step)');
  o.clients ??= o.sessions;
  o.mix = o.controllers.split(',').map((part) => {
    const [law, w = '1'] = part.split(':');
    const [name, dt = '1e-3'] = law.split('/');
    if (!name || !(Number(w) > 0) || !(Number(dt) > 0)) usage(`--controllers: bad entry '${part}' (name[/dt]:weight)`);
    return { name, dt: Number(dt), weight: Number(w) };
  });
  return o;
}
function usage(message) {
  console.error(`soak: ${message}\n${HELP}`);
  process.exit(2);
}

const opt = parseArgs(process.argv.slice(2));

// ---- small tools ------------------------------------------------------------------------

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const nowS = () => Date.now() / 1000;
// A seeded generator (mulberry32), so that two soaks with the same seed churn alike.
let seed = opt.seed >>> 0;
const random = () => {
  seed = (seed + 0x6d2b79f5) >>> 0;
  let t = seed;
  t = Math.imul(t ^ (t >>> 15), t | 1);
  t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
  return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
};
const uniform = ([a, b]) => a + (b - a) * random();
const pick = (xs) => xs[Math.floor(random() * xs.length)];
const ms = (s) => (s === null || s === undefined ? null : s * 1e3);
const round = (x, digits = 3) => (x === null || x === undefined || !Number.isFinite(x) ? x ?? null : Number(x.toFixed(digits)));
// VmRSS and its parts: RssAnon (heap and stacks: where a leak shows) and RssFile (mapped
// files: the binary, libraries).
const rssKiB = (pid) => {
  const status = fs.readFileSync(`/proc/${pid}/status`, 'utf8');
  const field = (name) => Number(status.match(new RegExp(`${name}:\\s+(\\d+)`))?.[1] ?? NaN);
  return { total: field('VmRSS'), anon: field('RssAnon'), file: field('RssFile') };
};
const cpuSeconds = (pid) => {
  const fields = fs.readFileSync(`/proc/${pid}/stat`, 'utf8').split(') ')[1].split(' ');
  return (Number(fields[11]) + Number(fields[12])) / 100;  // utime + stime, in clock ticks
};

// ---- the server -------------------------------------------------------------------------

// On any exit (a bad option found late, an exception), the server goes too: a child
// process outlives its parent otherwise.
// (tests/support/server_process.mjs kills it and removes its data dir.)
let server = null;
const stamp = new Date().toISOString().replace(/[-:]/g, '').replace(/\..*/, '');
const outPrefix = opt.out ?? path.join(new URL('.', import.meta.url).pathname, 'results', `soak-${stamp}`);
fs.mkdirSync(path.dirname(path.resolve(outPrefix)), { recursive: true });
const logFile = fs.createWriteStream(`${outPrefix}.log`);

const serveOption = (name) => { const i = opt.serveExtra.indexOf(name); return i >= 0 ? opt.serveExtra[i + 1] : null; };
const conditions = { archive: !opt.serveExtra.includes('--no-archive'), dds: !opt.serveExtra.includes('--no-dds') };
const serverLog = { lines: 0, flagged: [], errors: 0, unrecognised: [] };

// Every stderr line goes to PREFIX.log; lines at warn or error level, and lines that are
// not the logger's at all (a crash message, a library printing on its own), are kept.
function readLogLine(line) {
  if (!line) return;
  serverLog.lines++;
  logFile.write(line + '\n');
  let level = null;
  if (line.startsWith('{')) {
    try { level = JSON.parse(line).level; } catch { /* not the logger's JSON */ }
  } else {
    const m = line.match(/^\d{4}-\d\d-\d\dT[\d:.]+Z\s+(\w+)\s/);
    if (m) level = m[1];
  }
  if (level === null) serverLog.unrecognised.push(line);
  else if (['warn', 'warning', 'error', 'err', 'critical'].includes(level)) {
    serverLog.flagged.push(line);
    if (level !== 'warn' && level !== 'warning') serverLog.errors++;
  }
}

async function startServer() {
  const all = opt.serveExtra;
  const defaults = [];
  // Ended sessions stay in memory (with their sample history) until evicted; a small margin
  // over the live sessions makes eviction part of the soak from its first minutes, so that
  // the RSS after warm-up measures leaks, not a cache still filling up.
  if (!all.includes('--max-sessions')) defaults.push('--max-sessions', String(opt.sessions + 10));
  // Every ended run is checked in the archive at the end, so none may be deleted before.
  if (conditions.archive && !all.includes('--archive-max-mb')) defaults.push('--archive-max-mb', '0');
  // A session's history ring fills in 100 s at the defaults (10,000 samples at 100 Hz);
  // the short mode's warm-up would end with the rings still filling, so it keeps 10 s.
  if (opt.short && !all.includes('--history-samples')) defaults.push('--history-samples', '1000');
  let pending = '';
  const onStderr = (d) => {
    pending += d;
    const lines = pending.split('\n');
    pending = lines.pop();
    for (const l of lines) readLogLine(l);
  };
  let s;
  try {
    s = await startServe({
      amsim: opt.amsim, args: [...defaults, ...all], dataDir: conditions.archive ? 'temp' : null, tempPrefix: 'amsim-soak-',
      ddsDomain: conditions.dds ? 100 + (process.pid % 100) : null, onStderr,
    });
  } catch (e) {
    throw new Error(`${e.message.split('\n')[0]} (log: ${outPrefix}.log)`);
  }
  s.proc.stderr.on('end', () => { readLogLine(pending); pending = ''; });
  return { proc: s.proc, port: s.port, base: s.base, args: s.args, exited: s.exited };
}

// ---- API calls, counted ----------------------------------------------------------------

// Every answer is counted by what it means for the soak: ok, an expected race (the session
// ended or vanished between our choice and the request), or an error (a 5xx, any other 4xx,
// a timeout or a refused connection): errors fail the "API" criterion.
const apiCounts = { ok: 0, races: 0, errors: 0, byStatus: {}, examples: [] };
function countAnswer(what, status, body, raceCodes = []) {
  if (status >= 200 && status < 300) { apiCounts.ok++; return 'ok'; }
  apiCounts.byStatus[status] = (apiCounts.byStatus[status] ?? 0) + 1;
  const code = body?.error?.code;
  if ((status === 404 || status === 409) && (raceCodes.includes(code) || raceCodes.includes(status))) { apiCounts.races++; return 'race'; }
  apiCounts.errors++;
  if (apiCounts.examples.length < 20) apiCounts.examples.push({ what, status, body: typeof body === 'string' ? body.slice(0, 300) : body });
  return 'error';
}
// A session the soak still counts as live may have ended in the last second (the 1 Hz probe
// has not seen it yet) and, with few ended sessions kept in memory, already been evicted
// to the archive: a control request to it is then 409 session_ended or session_archived.
// Without an archive an evicted session is gone altogether: 404.
const endedRace = ['session_ended', 'session_archived', ...(conditions.archive ? [] : [404])];
async function call(method, urlPath, body, raceCodes = [], parse = 'json') {
  let status = 0;
  let answer = null;
  try {
    const r = await fetch(server.base + urlPath, {
      method, body: body === undefined ? undefined : JSON.stringify(body),
      headers: body === undefined ? {} : { 'content-type': 'application/json' },
      signal: AbortSignal.timeout(60000),
    });
    status = r.status;
    const text = await r.text();
    answer = parse === 'json' && (r.headers.get('content-type') || '').startsWith('application/json') ? JSON.parse(text) : text;
  } catch (e) {
    // No answer (refused, reset, timed out) or one that is not the JSON it says it is.
    answer = `${status ? `status ${status}, ` : ''}${e}`;
    status = 0;
  }
  return { status, body: answer, outcome: countAnswer(`${method} ${urlPath.replace(/\?.*/, '')}`, status, answer, raceCodes) };
}

// ---- sessions ---------------------------------------------------------------------------

// N slots, each holding one live session of a fixed kind: 'anchor' (open-ended, lives the
// whole soak: its cumulative lateness spans the whole run), 'open' (open-ended, stopped or
// deleted at random and replaced) and 'finite' (a duration; replaced when it finishes).
const nAnchor = Math.max(1, Math.round(opt.sessions * (1 - opt.finiteFraction) * opt.anchorFraction));
const nFinite = Math.min(opt.sessions - nAnchor, Math.round(opt.sessions * opt.finiteFraction));
const slots = Array.from({ length: opt.sessions }, (_, i) => ({
  index: i, kind: i < nAnchor ? 'anchor' : i < nAnchor + nFinite ? 'finite' : 'open', session: null, busy: false,
}));
const live = new Map();         // id -> session record while it is this soak's live session
const ended = [];               // runs that ended during the soak (finished or stopped): checked in the archive
const counts = { created: 0, createFailed: 0, finished: 0, stopped: 0, deleted: 0, otherEnd: 0, vanished: 0, patchesHttp: 0, patchesWs: 0, patchFailed: 0 };
const totalWeight = opt.mix.reduce((a, m) => a + m.weight, 0);
function pickController() {
  let r = random() * totalWeight;
  for (const m of opt.mix) { r -= m.weight; if (r < 0) return m; }
  return opt.mix[opt.mix.length - 1];
}
let controllerGains = {};       // controller -> [{name, default}] of gains safe to nudge

// --fixed: the mix dealt to the slots once, in proportion to the weights (largest remainder).
if (opt.fixed) {
  const quota = opt.mix.map((m) => (m.weight / totalWeight) * slots.length);
  const counts = quota.map(Math.floor);
  const order = quota.map((q, k) => [q - Math.floor(q), k]).sort((a, b) => b[0] - a[0]);
  for (let left = slots.length - counts.reduce((a, c) => a + c, 0), j = 0; left > 0; left--, j++) counts[order[j][1]]++;
  let k = 0;
  for (const [m, c] of opt.mix.map((m, i) => [m, counts[i]])) for (let j = 0; j < c; j++) slots[k++].mix = m;
  for (const slot of slots) slot.duration = slot.kind === 'finite' ? Math.round((opt.durationS[0] + opt.durationS[1]) / 2) : null;
}

async function createIn(slot) {
  slot.busy = true;
  const { name: controller, dt } = slot.mix ?? pickController();
  const duration = slot.mix ? slot.duration : slot.kind === 'finite' ? Math.round(uniform(opt.durationS)) : null;
  const r = await call('POST', '/api/sessions', {
    scenario: { preset: 'paper', controller: { type: controller }, dt, duration },
    ...(opt.archiveHz === null ? {} : { archive_hz: opt.archiveHz }),
  });
  slot.busy = false;
  if (r.outcome !== 'ok') { counts.createFailed++; return; }
  counts.created++;
  const s = { id: r.body.id, slot, kind: slot.kind, controller, dt, duration, createdAt: nowS(), lateness: [], patchFlip: false, lastBrief: null };
  slot.session = s;
  live.set(s.id, s);
}

// A session left this soak's hands: record how it ended and give its slot a new one.
function release(s, how, brief) {
  live.delete(s.id);
  if (s.slot.session === s) s.slot.session = null;
  const b = brief ?? s.lastBrief;
  if (how === 'finished' || how === 'stopped' || how === 'other') {
    ended.push({
      id: s.id, kind: s.kind, controller: s.controller, dt: s.dt, how, state: b?.state ?? null, endedAt: nowS(),
      createdAt: s.createdAt, lateness_p99: b?.lateness?.p99 ?? null, lateness_max: b?.lateness?.max ?? null,
    });
  }
}

async function retireOne() {
  const candidates = slots.filter((sl) => sl.kind === 'open' && sl.session && !sl.busy);
  if (!candidates.length) return;
  const slot = pick(candidates);
  const s = slot.session;
  slot.busy = true;
  if (random() < 0.5) {
    const r = await call('POST', `/api/sessions/${s.id}/stop`, {}, endedRace);
    if (r.outcome !== 'error') { counts.stopped++; release(s, 'stopped', null); }
  } else {
    const r = await call('DELETE', `/api/sessions/${s.id}`, undefined, [404]);
    if (r.outcome !== 'error') { counts.deleted++; release(s, 'deleted', null); }
  }
  slot.busy = false;
}

// A live gain change: one gain of the session's law to 5 % above its default, the next
// time back to the default (all its rules hold at both values).
function gainPatch(s) {
  const gains = controllerGains[s.controller];
  if (!gains?.length) return null;
  const g = gains[Math.floor(random() * gains.length)];
  s.patchFlip = !s.patchFlip;
  return { [g.name]: s.patchFlip ? g.default * 1.05 : g.default };
}
async function patchOverHttp() {
  const s = pick([...live.values()]);
  const patch = s && gainPatch(s);
  if (!patch) return;
  const r = await call('PATCH', `/api/sessions/${s.id}/gains`, patch, endedRace);
  if (r.outcome === 'ok') counts.patchesHttp++;
  else if (r.outcome === 'error') counts.patchFailed++;
}

// One control socket (/api/ws) carries the other half of the patches (op set_gains); it is
// closed and reopened every minute or so, like a dashboard tab.
// `state`: idle (none), connecting, open; a closed socket's unanswered requests are counted
// apart (we closed it ourselves, replies in flight are not the server's fault).
const control = { ws: null, state: 'idle', nextId: 1, pending: new Map(), opens: 0, unanswered: 0, closeAt: 0 };
function openControl() {
  const ws = new WebSocket(`ws://127.0.0.1:${server.port}/api/ws`, { perMessageDeflate: false });
  control.state = 'connecting';
  ws.on('open', () => { control.ws = ws; control.state = 'open'; control.opens++; control.closeAt = nowS() + uniform([30, 90]); });
  ws.on('message', (d) => {
    let m;
    try { m = JSON.parse(d.toString()); } catch { return; }
    const p = control.pending.get(m.id);
    if (!p) return;
    control.pending.delete(m.id);
    if (m.type === 'reply') { apiCounts.ok++; counts.patchesWs++; }
    else countAnswer('ws set_gains', m.status ?? 0, m, endedRace) === 'error' && counts.patchFailed++;
  });
  ws.on('error', () => {});
  ws.on('close', () => {
    control.ws = null;
    control.state = 'idle';
    control.unanswered += control.pending.size;
    control.pending.clear();
  });
}
function patchOverWs() {
  const ws = control.state === 'open' ? control.ws : null;
  const s = pick([...live.values()]);
  const patch = s && gainPatch(s);
  if (!ws || !patch) return;
  const id = control.nextId++;
  control.pending.set(id, { at: nowS() });
  ws.send(JSON.stringify({ op: 'set_gains', id, session: s.id, gains: patch }));
}

// ---- /stream clients ----------------------------------------------------------------------

const clients = new Set();
const frames = { received: 0, lostMax: new Map(), lostTotalClosed: 0, connects: 0, disconnects: 0, abrupt: 0, errors: 0 };
function openClient() {
  const s = pick([...live.values()]);
  if (!s) return;
  const c = { closeAt: nowS() + uniform(opt.clientLifeS), lost: 0, ws: null };
  const ws = new WebSocket(`ws://127.0.0.1:${server.port}/api/sessions/${s.id}/stream?hz=30`, { perMessageDeflate: false });
  c.ws = ws;
  clients.add(c);
  ws.on('open', () => { frames.connects++; });
  ws.on('message', (d) => {
    // Telemetry is counted, not parsed; only `lost` notices are read (a running total).
    if (d[2] === 116 && d.toString('latin1', 0, 16) === '{"type":"sample"') { frames.received++; return; }
    const text = d.toString();
    if (text.startsWith('{"type":"lost"')) c.lost = JSON.parse(text).lost;
  });
  ws.on('error', () => { frames.errors++; });
  ws.on('close', () => { clients.delete(c); frames.disconnects++; frames.lostTotalClosed += c.lost; });
}
function lostNow() {
  let n = frames.lostTotalClosed;
  for (const c of clients) n += c.lost;
  return n;
}

// ---- sampling -----------------------------------------------------------------------------

const samples = [];   // one row per --sample-s
let t0 = 0;           // when the N sessions and their clients were up
let lastSample = null;
const lastLateness = [];  // [elapsed s, session id, lateness.last]: the 1 Hz probe of every live session

// Each second: the brief list of this process's sessions (one request for all), to notice
// runs that ended and to probe every session's latest batch lateness (see "windowed p99").
async function probe() {
  const r = await call('GET', '/api/sessions?archived=false');
  if (r.outcome !== 'ok') return null;
  const at = nowS() - t0;
  const byId = new Map(r.body.sessions.map((b) => [b.id, b]));
  for (const s of [...live.values()]) {
    const b = byId.get(s.id);
    if (!b) {
      // Not in memory: it ended and was evicted within the second (or vanished), read it.
      if (!s.slot.busy && !s.lookingUp) { s.lookingUp = true; lookUp(s).finally(() => { s.lookingUp = false; }); }
      continue;
    }
    s.lastBrief = b;
    if (b.state === 'running') {
      if (t0 && b.lateness && b.lateness.batches > 0) lastLateness.push([at, s.id, b.lateness.last]);
    } else if (!s.slot.busy) {
      if (b.state === 'finished') counts.finished++; else counts.otherEnd++;
      release(s, b.state === 'finished' ? 'finished' : 'other', b);
    }
  }
  return r.body.sessions;
}

async function lookUp(s) {
  const r = await call('GET', `/api/sessions/${s.id}`, undefined, [404]);
  if (!live.has(s.id) || s.slot.busy) return;
  if (r.outcome === 'race') { counts.vanished++; release(s, 'vanished', null); return; }
  if (r.outcome !== 'ok' || r.body.state === 'running') return;
  if (r.body.state === 'finished') counts.finished++; else counts.otherEnd++;
  release(s, r.body.state === 'finished' ? 'finished' : 'other', r.body);
}

function metricValue(text, name) {
  const m = text.match(new RegExp(`^${name} (\\S+)$`, 'm'));
  return m ? Number(m[1]) : null;
}

async function sample() {
  const [briefs, statsR, metricsR] = await Promise.all([
    call('GET', '/api/sessions?archived=false'), call('GET', '/api/stats'), call('GET', '/metrics', undefined, [], 'text'),
  ]);
  const wall = nowS();
  const pid = server.proc.pid;
  const rss = rssKiB(pid);
  const row = { elapsed_s: wall - t0, rss_mib: rss.total / 1024, cpu_s: cpuSeconds(pid), soak_cpu: process.cpuUsage(), wall };
  const stats = statsR.outcome === 'ok' ? statsR.body : null;
  const running = briefs.outcome === 'ok' ? briefs.body.sessions.filter((b) => b.state === 'running' && b.mode === 'realtime') : [];
  const dtOf = new Map(ended.map((r) => [r.id, r.dt]));  // a run that ended since the list was read
  for (const s of live.values()) dtOf.set(s.id, s.dt);
  const p99s = running.filter((b) => b.lateness?.batches > 0).map((b) => b.lateness.p99);
  const behind = running.map((b) => (wall - b.created_at) - b.t);
  const prev = lastSample;
  const span = prev ? wall - prev.wall : null;
  const windowLast = lastLateness.filter(([at]) => prev && at > prev.elapsed_s).map(([, , v]) => v);
  const fields = {
    phase: row.elapsed_s < opt.warmupS ? 'warmup' : 'measure',
    elapsed_s: round(row.elapsed_s, 1),
    rss_mib: round(row.rss_mib, 1),
    rss_anon_mib: round(rss.anon / 1024, 1),
    rss_file_mib: round(rss.file / 1024, 1),
    server_cpu_cores: prev ? round((row.cpu_s - prev.cpu_s) / span, 3) : null,
    soak_cpu_cores: prev ? round(((row.soak_cpu.user + row.soak_cpu.system) - (prev.soak_cpu.user + prev.soak_cpu.system)) / 1e6 / span, 3) : null,
    load_avg_1m: round(os.loadavg()[0], 2),
    sessions_running: running.length,
    sessions_in_memory: briefs.outcome === 'ok' ? briefs.body.sessions.length : null,
    steps_per_second: stats ? round(stats.steps_per_second, 0) : null,
    steps_due_per_second: Math.round(running.reduce((a, b) => a + 1 / (dtOf.get(b.id) ?? 1e-3), 0)),  // rate 1
    sim_behind_wall_max_s: round(maxOf(behind), 3),
    lateness_p99_cum_median_ms: round(ms(median(p99s)), 3),
    lateness_p99_cum_worst_ms: round(ms(maxOf(p99s)), 3),
    lateness_last_window_p99_ms: round(ms(quantile(windowLast, 0.99)), 3),
    lateness_last_window_probes: windowLast.length,
    lateness_server_p99_ms: stats ? round(ms(stats.lateness.p99), 3) : null,
    frames_received: frames.received - (prev?.frames ?? 0),
    frames_per_second: prev ? round((frames.received - prev.frames) / span, 0) : null,
    frames_dropped_total: stats ? stats.frames_dropped : null,
    lost_notices_total: lostNow(),
    stream_clients: clients.size,
    websocket_clients: stats ? stats.clients : null,
    archive_queue_samples: stats?.archive ? stats.archive.queue_samples : null,
    archive_samples_written: stats?.archive ? stats.archive.samples_written : null,
    archive_samples_dropped: stats?.archive ? stats.archive.samples_dropped : null,
    archive_errors: stats?.archive ? stats.archive.errors : null,
    archive_retention_deleted: stats?.archive ? stats.archive.retention_deleted : null,
    archive_mib: stats?.archive ? round(stats.archive.bytes / 2 ** 20, 1) : null,
    metrics_archive_queue_samples: metricsR.outcome === 'ok' ? metricValue(metricsR.body, 'amsim_archive_queue_samples') : null,
    metrics_steps_total: metricsR.outcome === 'ok' ? metricValue(metricsR.body, 'amsim_steps_total') : null,
    created: counts.created, finished: counts.finished, stopped: counts.stopped, deleted: counts.deleted,
    patches: counts.patchesHttp + counts.patchesWs, api_errors: apiCounts.errors,
  };
  // Every live session's cumulative p99 at this sample (for the anchors' drift check).
  const cumulative = new Map(running.filter((b) => b.lateness?.batches > 0).map((b) => [b.id, b.lateness.p99]));
  samples.push({ ...fields, cumulative });
  lastSample = { ...row, frames: frames.received };
  return fields;
}

// ---- the soak -----------------------------------------------------------------------------

async function main() {
  server = await startServer();
  const serverDied = server.exited.then((e) => { if (!stopping) died = e; });
  let stopping = false;
  let died = null;

  const controllers = (await call('GET', '/api/controllers')).body;
  for (const c of controllers) {
    if (!c.gains) continue;
    controllerGains[c.type] = c.gains.filter((g) => g.rule === 'positive' && g.default > 0).map((g) => ({ name: g.name, default: g.default }));
  }
  for (const m of opt.mix) if (!controllerGains[m.name]) usage(`--controllers: '${m.name}' is not a built-in law of this server`);

  console.error(`soak: ${opt.sessions} sessions (${nAnchor} anchor, ${nFinite} finite, ${opt.sessions - nAnchor - nFinite} open), ` +
    `${opt.minutes} min, warm-up ${opt.warmupS} s; server pid ${server.proc.pid} port ${server.port}; output ${outPrefix}.{csv,json,log}`);
  for (const slot of slots) await createIn(slot);
  openControl();
  await probe();
  t0 = nowS();
  const endAt = t0 + opt.minutes * 60;
  await sample();

  // Churn: a 100 ms tick turns each rate into whole actions (fractions carry over), and
  // caps the requests in flight so that a slow server is measured, not flooded.
  let retireDue = 0;
  let patchDue = 0;
  let inflight = 0;
  const run = (f) => { inflight++; f().catch((e) => { apiCounts.errors++; apiCounts.examples.length < 20 && apiCounts.examples.push({ what: 'soak', error: String(e) }); }).finally(() => { inflight--; }); };
  const tick = setInterval(() => {
    if (stopping) return;
    retireDue += opt.retirePerMin / 600;
    patchDue += opt.patchesPerMin / 600;
    for (; retireDue >= 1; retireDue--) if (inflight < 32) run(retireOne);
    for (; patchDue >= 1; patchDue--) {
      if (random() < 0.5) { if (inflight < 32) run(patchOverHttp); } else patchOverWs();
    }
    for (const slot of slots) if (!slot.session && !slot.busy && inflight < 32) run(() => createIn(slot));
    const now = nowS();
    for (const c of clients) {
      if (now < c.closeAt || c.closing) continue;
      c.closing = true;
      if (random() < 0.2) { frames.abrupt++; c.ws.terminate(); } else c.ws.close(1000);
    }
    for (let k = 0; k < 5 && clients.size < opt.clients; k++) openClient();
    if (control.state === 'open' && now > control.closeAt) { control.state = 'closing'; control.ws.close(1000); control.ws = null; }
    if (control.state === 'idle') openControl();
  }, 100);
  const prober = setInterval(() => { if (!stopping) run(probe); }, 1000);

  let nextSample = t0 + opt.sampleS;
  while (nowS() < endAt && !died) {
    await Promise.race([sleep(Math.max(0, (nextSample - nowS()) * 1000)), serverDied]);
    if (died) break;
    const f = await sample();
    nextSample += opt.sampleS;
    console.error(`soak: ${f.elapsed_s.toFixed(0)} s ${f.phase} rss ${f.rss_mib} MiB cpu ${f.server_cpu_cores} steps/s ${f.steps_per_second}/${f.steps_due_per_second} ` +
      `p99 cum worst ${f.lateness_p99_cum_worst_ms} ms, window ${f.lateness_last_window_p99_ms} ms, clients ${f.stream_clients}, archive queue ${f.archive_queue_samples}, api errors ${f.api_errors}`);
  }

  // Wind down: no more churn, clients closed, then every run that ended is read back.
  stopping = true;
  clearInterval(tick);
  clearInterval(prober);
  for (const c of clients) c.ws.close(1000);
  control.ws?.close(1000);
  while (inflight > 0) await sleep(50);
  const archiveCheck = died ? null : await checkArchive();
  const statsEnd = died ? null : (await call('GET', '/api/stats')).body;

  let exit = died;
  let shutdownS = null;
  if (!died) {
    const t = Date.now();
    server.proc.kill('SIGTERM');
    const timer = setTimeout(() => server.proc.kill('SIGKILL'), 30000);
    exit = await server.exited;
    clearTimeout(timer);
    shutdownS = (Date.now() - t) / 1000;
  }
  await sleep(200);  // the log's last lines
  return report({ died, exit, shutdownS, archiveCheck, statsEnd });
}

// Each run that ended during the soak (finished or stopped), read back through the API:
// its description says `archive.state = "complete"` with no sample dropped, and its archived
// samples (`source=archive`, CSV) are exactly the rule of docs/archive.md: one every
// `every_steps` steps, sample 0 included, i.e. floor(steps / every_steps) + 1, from step 0
// to the last multiple of every_steps; a finished run has all its `total_steps`.
const kFullReadEvery = 10;
async function checkArchive() {
  if (!conditions.archive) return { skipped: 'no archive' };
  const result = { runs: ended.length, complete: 0, problems: [], by_state: {}, waited_s: 0, ends_checked: 0, csv_checked: 0 };
  const t = Date.now();
  const queue = [...ended];
  const worker = async () => {
    for (let run; (run = queue.shift());) {
      let d;
      // A run ended in its last second may still have a batch in the writer's queue.
      for (let i = 0; i < 60; i++) {
        const r = await call('GET', `/api/sessions/${run.id}`);
        d = r.outcome === 'ok' ? r.body : { missing: r.status };
        if (d.missing || d.archive?.state !== 'recording') break;
        await sleep(500);
      }
      result.by_state[d.state ?? 'missing'] = (result.by_state[d.state ?? 'missing'] ?? 0) + 1;
      // Three readers run at once, so a run's own flag says whether it had a problem.
      let hadProblem = false;
      const problem = (why) => { hadProblem = true; result.problems.push({ id: run.id, how: run.how, why }); };
      if (d.missing) { problem(`GET answered ${d.missing}`); continue; }
      const a = d.archive;
      if (!a || a.state !== 'complete') { problem(`archive.state is ${a?.state}`); continue; }
      const expected = Math.floor(d.steps / a.every_steps) + 1;
      if (run.how === 'finished' && (d.state !== 'finished' || d.steps !== d.total_steps)) problem(`state ${d.state}, steps ${d.steps} of ${d.total_steps}`);
      if (run.how === 'stopped' && d.state !== 'stopped') problem(`state ${d.state} after a stop`);
      if ((a.samples_dropped ?? 0) !== 0) problem(`samples_dropped ${a.samples_dropped}`);
      if (a.samples_stored !== expected) problem(`samples_stored ${a.samples_stored}, expected ${expected}`);
      const lastStep = Math.floor(d.steps / a.every_steps) * a.every_steps;
      // Every run: its first and last archived samples are steps 0 and lastStep. One run in
      // kFullReadEvery (and every one with a problem so far): every archived sample, as CSV,
      // counted and checked in order (a 240 s run at 100 Hz is 24,000 rows, 30 MB).
      const dt = d.scenario?.dt ?? run.dt;
      const ends = await call('GET', `/api/sessions/${run.id}/samples?source=archive&from=0&to=${dt / 2}`);
      const tail = await call('GET', `/api/sessions/${run.id}/samples?source=archive&from=${(lastStep - 0.5) * dt}`);
      if (ends.outcome !== 'ok' || tail.outcome !== 'ok') { problem(`samples answered ${ends.status}/${tail.status}`); continue; }
      const first = ends.body.samples?.[0]?.step, last = tail.body.samples?.at(-1)?.step;
      if (first !== 0 || last !== lastStep || tail.body.samples.length !== 1) {
        problem(`archived samples from step ${first} to ${last} (${tail.body.samples?.length} at the end), expected 0 to ${lastStep}`);
        continue;
      }
      const turn = result.ends_checked++;
      if (hadProblem || turn % kFullReadEvery === 0) {
        const csv = await call('GET', `/api/sessions/${run.id}/samples?source=archive&format=csv`, undefined, [], 'text');
        if (csv.outcome !== 'ok') { problem(`samples answered ${csv.status}`); continue; }
        const rows = csv.body.trimEnd().split('\n');
        const steps = rows.slice(1).map((line) => Number(line.split(',')[1]));
        const inOrder = steps.every((st, i) => st === i * a.every_steps);
        if (steps.length !== expected) problem(`${steps.length} archived samples, expected ${expected}`);
        else if (!inOrder) problem(`archived steps are not 0, ${a.every_steps}, ... ${lastStep}`);
        else result.csv_checked++;
      }
      if (!hadProblem) result.complete++;
    }
  };
  await Promise.all([worker(), worker(), worker()]);
  result.waited_s = (Date.now() - t) / 1000;
  return result;
}

// ---- the report -----------------------------------------------------------------------------

function report({ died, exit, shutdownS, archiveCheck, statsEnd }) {
  const measured = samples.filter((s) => s.phase === 'measure');
  const tEnd = samples.at(-1)?.elapsed_s ?? 0;
  const third = (tEnd - opt.warmupS) / 3;
  const firstEnd = opt.warmupS + third;
  const lastStart = tEnd - third;
  const inFirst = (t) => t >= opt.warmupS && t <= firstEnd;
  const inLast = (t) => t >= lastStart;
  const tol = (a, b) => b > a * (1 + opt.driftTolerance) && b - a > opt.driftFloorMs / 1e3;  // did b drift above a?

  // 1. RSS: the median of the first three samples after warm-up against the last three.
  const rss = measured.map((s) => s.rss_mib);
  const rssBase = median(rss.slice(0, 3));
  const rssEnd = median(rss.slice(-3));
  const anon = measured.map((s) => s.rss_anon_mib);
  const anonBase = median(anon.slice(0, 3));
  const anonEnd = median(anon.slice(-3));
  const rssGrowthPct = rssBase ? (rssEnd - rssBase) / rssBase * 100 : null;
  const slope = (() => {  // least squares, MiB per hour, over the measured samples
    const xs = measured.map((s) => s.elapsed_s / 3600);
    const mx = xs.reduce((a, b) => a + b, 0) / xs.length;
    const my = rss.reduce((a, b) => a + b, 0) / rss.length;
    let num = 0, den = 0;
    xs.forEach((x, i) => { num += (x - mx) * (rss[i] - my); den += (x - mx) ** 2; });
    return den ? num / den : null;
  })();

  // 2. Lateness p99, three ways (the API gives per-session cumulative figures only):
  //  a. anchors: each anchor session's cumulative p99 (the server's own histogram since the
  //     session started) at the end of the first third against at the end;
  //  b. finite runs: a finished run's p99 is the p99 of its own life, a window of the soak;
  //     runs that ended in the first third against those that ended in the last;
  //  c. the probe: every session's latest batch lateness, read once a second, is a random
  //     sample of its batches; its p99 per sample window (the CSV), per third, per session.
  const atFirstEnd = samples.find((s) => s.elapsed_s >= firstEnd) ?? samples.at(-1);
  const atEnd = samples.at(-1);
  const anchors = slots.filter((sl) => sl.kind === 'anchor' && sl.session).map((sl) => sl.session.id);
  const anchorRows = anchors.map((id) => ({ id, first_ms: ms(atFirstEnd?.cumulative.get(id) ?? null), end_ms: ms(atEnd?.cumulative.get(id) ?? null) }))
    .filter((a) => a.first_ms !== null && a.end_ms !== null);
  const anchorsDrifted = anchorRows.filter((a) => tol(a.first_ms / 1e3, a.end_ms / 1e3));
  const finishedRuns = ended.filter((r) => r.how === 'finished' && r.lateness_p99 !== null);
  const runsFirst = finishedRuns.filter((r) => inFirst(r.endedAt - t0)).map((r) => r.lateness_p99);
  const runsLast = finishedRuns.filter((r) => inLast(r.endedAt - t0)).map((r) => r.lateness_p99);
  const probesFirst = lastLateness.filter(([at]) => inFirst(at));
  const probesLast = lastLateness.filter(([at]) => inLast(at));
  const perSession = (probes) => {
    const by = new Map();
    for (const [, id, v] of probes) (by.get(id) ?? by.set(id, []).get(id)).push(v);
    return by;
  };
  const psFirst = perSession(probesFirst);
  const psLast = perSession(probesLast);
  const sessionP99s = (by) => [...by.values()].filter((v) => v.length >= 20).map((v) => quantile(v, 0.99));
  const probeP99First = quantile(probesFirst.map((p) => p[2]), 0.99);
  const probeP99Last = quantile(probesLast.map((p) => p[2]), 0.99);
  // The drift check uses the median over a third of each sample window's probe p99, so that
  // one burst of load (another process on the machine) moves one window, not the verdict.
  const windowP99s = (keep) => measured.filter((s) => keep(s.elapsed_s) && s.lateness_last_window_p99_ms !== null).map((s) => s.lateness_last_window_p99_ms / 1e3);
  const windowsFirst = windowP99s(inFirst);
  const windowsLast = windowP99s(inLast);
  const runsDrift = runsFirst.length >= 3 && runsLast.length >= 3 && tol(median(runsFirst), median(runsLast));
  const probeDrift = windowsFirst.length > 0 && windowsLast.length > 0 && tol(median(windowsFirst), median(windowsLast));

  // 3. the archive, 4. the log, 5. the API and the shutdown.
  const cleanExit = !died && exit && exit.code === 0;
  const lateness = {
    note: 'per-session figures from the API are cumulative (whole-run histogram); windowed figures are finished runs\' own lives and a 1 Hz probe of lateness.last',
    anchors: anchorRows.length,
    anchors_p99_first_third_end_ms: { median: round(median(anchorRows.map((a) => a.first_ms))), worst: round(maxOf(anchorRows.map((a) => a.first_ms))) },
    anchors_p99_end_ms: { median: round(median(anchorRows.map((a) => a.end_ms))), worst: round(maxOf(anchorRows.map((a) => a.end_ms))) },
    anchors_drifted: anchorsDrifted.map((a) => ({ id: a.id, first_ms: round(a.first_ms), end_ms: round(a.end_ms) })),
    finished_runs_p99_first_third_ms: { runs: runsFirst.length, median: round(ms(median(runsFirst))), worst: round(ms(maxOf(runsFirst))) },
    finished_runs_p99_last_third_ms: { runs: runsLast.length, median: round(ms(median(runsLast))), worst: round(ms(maxOf(runsLast))) },
    probe_p99_first_third_ms: round(ms(probeP99First)), probe_p99_last_third_ms: round(ms(probeP99Last)),
    probe_window_p99_median_first_third_ms: round(ms(median(windowsFirst))), probe_window_p99_median_last_third_ms: round(ms(median(windowsLast))),
    probe_window_p99_worst_first_third_ms: round(ms(maxOf(windowsFirst))), probe_window_p99_worst_last_third_ms: round(ms(maxOf(windowsLast))),
    probes_first_third: probesFirst.length, probes_last_third: probesLast.length,
    probe_session_p99_first_third_ms: { median: round(ms(median(sessionP99s(psFirst)))), worst: round(ms(maxOf(sessionP99s(psFirst)))) },
    probe_session_p99_last_third_ms: { median: round(ms(median(sessionP99s(psLast)))), worst: round(ms(maxOf(sessionP99s(psLast)))) },
  };
  const ratio = measured.filter((s) => s.steps_due_per_second > 0 && s.steps_per_second !== null).map((s) => s.steps_per_second / s.steps_due_per_second);
  const summary = {
    scenario: 'soak', short: opt.short, sessions: opt.sessions, minutes: opt.minutes, warmup_s: opt.warmupS,
    seconds: round(tEnd, 1), controllers: opt.controllers, fixed: Boolean(opt.fixed), anchors: nAnchor, finite: nFinite, archive_hz: opt.archiveHz,
    serve_args: server.args.slice(1).join(' '),
    rss_mib: { after_warmup: round(rssBase, 1), end: round(rssEnd, 1), max: round(maxOf(rss), 1), growth_pct: round(rssGrowthPct, 2), slope_mib_per_h: round(slope, 1),
      anon_after_warmup: round(anonBase, 1), anon_end: round(anonEnd, 1) },
    lateness,
    steps_ratio_to_due: { min: round(minOf(ratio), 3), median: round(median(ratio), 3) },
    sim_behind_wall_max_s: round(maxOf(measured.map((s) => s.sim_behind_wall_max_s ?? 0)), 3),
    server_cpu_cores_median: round(median(measured.map((s) => s.server_cpu_cores).filter((x) => x !== null)), 2),
    load_avg_1m: { min: round(minOf(samples.map((s) => s.load_avg_1m)), 2), max: round(maxOf(samples.map((s) => s.load_avg_1m)), 2) },
    frames: { received: frames.received, dropped_by_server: statsEnd?.frames_dropped ?? samples.at(-1)?.frames_dropped_total ?? null, lost_notices: lostNow(),
      connects: frames.connects, disconnects: frames.disconnects, abrupt: frames.abrupt, errors: frames.errors },
    archive_queue_samples_max: maxOf(samples.map((s) => s.archive_queue_samples ?? 0)),
    archive_end: statsEnd?.archive ? { runs: statsEnd.archive.runs, mib: round(statsEnd.archive.bytes / 2 ** 20, 1), samples_written: statsEnd.archive.samples_written,
      samples_dropped: statsEnd.archive.samples_dropped, errors: statsEnd.archive.errors, retention_deleted: statsEnd.archive.retention_deleted } : null,
    churn: { ...counts, control_socket_opens: control.opens, ws_patches_unanswered_at_close: control.unanswered },
    api: { ok: apiCounts.ok, expected_races: apiCounts.races, errors: apiCounts.errors, by_status: apiCounts.byStatus, examples: apiCounts.examples },
    archive_check: archiveCheck && { ...archiveCheck, problems: archiveCheck.problems?.slice(0, 50) },
    server_exit: died ? { during_soak: true, ...died } : { code: exit?.code ?? null, signal: exit?.signal ?? null, shutdown_s: shutdownS },
    log: { lines: serverLog.lines, warn_error: serverLog.flagged.length, unrecognised: serverLog.unrecognised.length },
    archive: conditions.archive, dds: conditions.dds,
  };
  const verdict = (pass, text) => ({ pass, text });
  const verdicts = {
    rss_growth: verdict(rssGrowthPct !== null && rssGrowthPct < opt.rssLimitPct,
      `RSS after warm-up ${round(rssBase, 1)} MiB -> ${round(rssEnd, 1)} MiB at the end: ${round(rssGrowthPct, 2)} % (limit ${opt.rssLimitPct} %)`),
    lateness_no_drift: verdict(!died && anchorsDrifted.length === 0 && !runsDrift && !probeDrift,
      `anchors drifted ${anchorsDrifted.length} of ${anchorRows.length}; finished runs' p99 median ${lateness.finished_runs_p99_first_third_ms.median} -> ${lateness.finished_runs_p99_last_third_ms.median} ms` +
      `${runsFirst.length < 3 || runsLast.length < 3 ? ' (too few runs to judge)' : ''}; probe p99 per window, median ${lateness.probe_window_p99_median_first_third_ms} -> ${lateness.probe_window_p99_median_last_third_ms} ms ` +
      `(drift = more than ${opt.driftTolerance * 100} % and ${opt.driftFloorMs} ms higher in the last third)`),
    archive_complete: archiveCheck?.skipped ? verdict(null, `not checked: ${archiveCheck.skipped}`)
      : verdict(!!archiveCheck && archiveCheck.problems.length === 0 && archiveCheck.complete === archiveCheck.runs && archiveCheck.runs > 0 && counts.vanished === 0,
        archiveCheck ? `${archiveCheck.complete} of ${archiveCheck.runs} ended runs complete in the archive (count and end samples of each, every sample of ${archiveCheck.csv_checked}), ${archiveCheck.problems.length} problems` +
          `${counts.vanished ? `, ${counts.vanished} sessions vanished (404) without the soak deleting them` : ''}` : 'not checked: the server died'),
    log_clean: verdict(serverLog.errors === 0 && serverLog.unrecognised.length === 0,
      `${serverLog.errors} error lines, ${serverLog.flagged.length - serverLog.errors} warnings, ${serverLog.unrecognised.length} lines not from the logger (all listed below)`),
    api_and_shutdown: verdict(apiCounts.errors === 0 && cleanExit,
      `${apiCounts.errors} API errors (${apiCounts.races} expected races), server ${died ? 'DIED during the soak' : `exit code ${exit?.code} after SIGTERM in ${shutdownS} s`}`),
  };
  const word = (v) => (v.pass === null ? 'skipped' : v.pass ? 'pass' : 'fail');
  summary.verdicts = Object.fromEntries(Object.entries(verdicts).map(([k, v]) => [k, word(v)]));

  const columns = Object.keys(samples[0] ?? {}).filter((k) => k !== 'cumulative');
  fs.writeFileSync(`${outPrefix}.csv`, [columns.join(','), ...samples.map((s) => columns.map((c) => s[c] ?? '').join(','))].join('\n') + '\n');
  fs.writeFileSync(`${outPrefix}.json`, JSON.stringify({ ...summary, log_lines: [...serverLog.flagged, ...serverLog.unrecognised] }, null, 1) + '\n');
  logFile.end();

  console.log(JSON.stringify(summary));
  for (const [k, v] of Object.entries(verdicts)) console.log(`${word(v).toUpperCase()} ${k}: ${v.text}`);
  for (const l of serverLog.flagged) console.log(`log: ${l}`);
  for (const l of serverLog.unrecognised) console.log(`log (not the logger's): ${l}`);
  console.log(`files: ${outPrefix}.csv ${outPrefix}.json ${outPrefix}.log`);
  return Object.values(verdicts).every((v) => v.pass !== false) ? 0 : 1;
}

main().then((code) => process.exit(code), (e) => {
  console.error(`soak: ${e.stack ?? e}`);
  try { server?.proc.kill('SIGTERM'); } catch { /* already gone */ }
  process.exit(1);
});
