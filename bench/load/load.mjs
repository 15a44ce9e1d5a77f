#!/usr/bin/env node
// Load generator for `amsim serve` (a measurement, not a test). Starts its own server on an
// ephemeral 127.0.0.1 port, drives it with real HTTP and WebSocket clients, and prints one
// JSON line per measurement. Scenarios:
//   realtime N [seconds]   N real-time sessions (SMC, dt = 1 ms, i.e. 1 kHz control), each
//                          streamed at 30 Hz to its own client; per-session lateness p99
//   fanout M [seconds]     one real-time session, M clients at 60 Hz; sample-to-client
//                          latency (client receive time - server serialize time) p50/p99,
//                          server CPU per 1000 delivered frames; --client-procs K spreads
//                          the clients over K Node processes (default 1)
//   foxglove M [seconds]   one real-time session, M Foxglove clients (/foxglove?hz=60)
//                          subscribed to every channel; latency = client receive time -
//                          the server time the sample was fanned out (the `wall` of the
//                          same sample on a /stream client), as in fanout
//   memory N M             server RSS per idle session (N sessions) and per stalled
//                          client (M clients that stop reading)
//   archive N [s]          N real-time sessions recording at full rate into the archive:
//                          lateness, CPU, archive throughput, queue depth, batch latency
//   lockstep [steps]       one fast external-controller session (lockstep) driven by
//                          `amsim controller --law smc`: steps/s, round trip. With
//                          --transport dds the controller is on DDS (same domain and
//                          --dds-profile as the server), else on its WebSocket
//   latest N [s]           N real-time external-controller sessions (latest, --rate-hz, 1 kHz
//                          by default), answered from another process than the server
//                          (--controller node|amsim, --encoding binary|json, --transport):
//                          late fraction, round trip, inter-arrival, diverged, CPU per instant
// The real-time scenarios (realtime, archive, latest) run the floor probe
// (build/bench/bench_floor_probe, 1 kHz) over the same window and report it as `floor`.
// Usage: node bench/load/load.mjs realtime 500 15 [--amsim build/amsim] [-- extra serve args]
// The server has the archive and DDS on unless the serve args say --no-archive / --no-dds;
// every JSON line ends with "archive" and "dds" saying which.
import { fork, spawn } from 'node:child_process';
import { createRequire } from 'node:module';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { startServe } from '../../tests/support/server_process.mjs';
import { maxOf, quantile } from '../../tests/support/stats.mjs';

const require = createRequire(new URL('../../tests/server/package.json', import.meta.url));
const WebSocket = require('ws');

const argv = process.argv.slice(2);
const dashdash = argv.indexOf('--');
const serveExtra = dashdash >= 0 ? argv.slice(dashdash + 1) : [];
const args = dashdash >= 0 ? argv.slice(0, dashdash) : argv;
let amsim = new URL('../../build/amsim', import.meta.url).pathname;
const ai = args.indexOf('--amsim');
if (ai >= 0) { amsim = args[ai + 1]; args.splice(ai, 2); }
let transport = 'websocket';
const ti = args.indexOf('--transport');
if (ti >= 0) { transport = args[ti + 1]; args.splice(ti, 2); }
let clientProcs = 1;  // fanout: how many Node processes share the clients
const ci = args.indexOf('--client-procs');
if (ci >= 0) { clientProcs = Math.max(1, Number(args[ci + 1])); args.splice(ci, 2); }
let controllerKind = 'node';  // latest: who answers (node or amsim)
const ki = args.indexOf('--controller');
if (ki >= 0) { controllerKind = args[ki + 1]; args.splice(ki, 2); }
let encoding = 'binary';  // latest: the controller socket's encoding
const ei = args.indexOf('--encoding');
if (ei >= 0) { encoding = args[ei + 1]; args.splice(ei, 2); }
let rateHz = null;  // latest: control rate (the session's 1/dt)
const ri = args.indexOf('--rate-hz');
if (ri >= 0) { rateHz = Number(args[ri + 1]); args.splice(ri, 2); }
const [scenarioName, a1, a2, a3] = args;

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const nowEpochMs = () => performance.timeOrigin + performance.now();
// The server runs with the defaults a user gets: the archive on (in a fresh temp folder,
// removed on exit) and DDS on (on a domain of its own, so that other DDS programs on the
// machine neither see nor load it). `-- --no-archive` and `-- --no-dds` measure without them.
const conditions = { archive: !serveExtra.includes('--no-archive'), dds: !serveExtra.includes('--no-dds') };
// Scratch directories of the load generator itself (a controller's --stats file).
const tempDirs = [];
process.on('exit', () => { for (const d of tempDirs) fs.rmSync(d, { recursive: true, force: true }); });
// The server's DDS domain and profile (a DDS controller must use the same).
const serveOption = (name) => { const i = serveExtra.indexOf(name); return i >= 0 ? serveExtra[i + 1] : null; };
const ddsDomain = Number(serveOption('--dds-domain') ?? 100 + (process.pid % 100));
const ddsProfile = serveOption('--dds-profile');
function startServer(extra) {
  return startServe({
    amsim, args: [...extra, ...serveExtra], dataDir: conditions.archive ? 'temp' : null, tempPrefix: 'amsim-load-',
    ddsDomain: conditions.dds ? ddsDomain : null, stderr: 'inherit',
  });
}
const rssKiB = (pid) => Number(fs.readFileSync(`/proc/${pid}/status`, 'utf8').match(/VmRSS:\s+(\d+)/)[1]);
async function post(server, path, body) {
  const r = await fetch(server.base + path, { method: 'POST', body: JSON.stringify(body) });
  if (!r.ok) throw new Error(`${path}: ${r.status} ${await r.text()}`);
  return r.json();
}
const get = async (server, path) => (await fetch(server.base + path)).json();
function stream(server, id, hz, onMessage) {
  return new Promise((resolve, reject) => {
    const ws = new WebSocket(`ws://127.0.0.1:${server.port}/api/sessions/${id}/stream?hz=${hz}`, { perMessageDeflate: false });
    ws.on('message', onMessage);
    ws.once('open', () => resolve(ws));
    ws.once('error', reject);
  });
}
// The machine's own floor beside a real-time measurement (bench/floor/floor_probe.cpp): a
// bare periodic thread at the benchmark's rate over the same window, so each figure is read
// against what the machine allows under the same load. Resolves with the probe's JSON line
// (or an `error` when the probe is not built: `cmake --build build --target bench_floor_probe`).
const floorProbe = path.join(path.dirname(amsim), 'bench/bench_floor_probe');
function runFloor(rateHz, seconds) {
  if (!fs.existsSync(floorProbe)) return Promise.resolve({ error: `no ${floorProbe}` });
  return new Promise((resolve) => {
    // Under the server's policy: with --realtime-priority, the probe's thread is SCHED_FIFO too.
    const fifo = serveExtra.includes('--realtime-priority') ? ['--fifo'] : [];
    const probe = spawn(floorProbe, ['--rate-hz', String(rateHz), '--seconds', String(seconds), ...fifo], { stdio: ['ignore', 'pipe', 'inherit'] });
    let out = '';
    probe.stdout.on('data', (d) => { out += d; });
    probe.on('exit', (code) => {
      try { resolve(JSON.parse(out)); } catch { resolve({ error: `floor probe exit ${code}: ${out}` }); }
    });
  });
}
const scenario = { preset: 'paper', controller: { type: 'smc' }, dt: 0.001, duration: null };
const wallOf = (data) => { const s = data.toString(); const i = s.indexOf('"wall":'); return i < 0 ? null : parseFloat(s.slice(i + 7)); };

async function realtime(n, seconds) {
  const server = await startServer(['--history-samples', '1000', '--max-sessions', String(n + 10)]);
  const ids = [];
  const clients = [];
  let frames = 0;
  let lost = 0;
  for (let i = 0; i < n; i++) {
    const s = await post(server, '/api/sessions', { scenario, stream_hz: 30 });
    ids.push(s.id);
    clients.push(await stream(server, s.id, 30, (d) => { frames++; const t = d.toString(); if (t.startsWith('{"lost"') || t.includes('"type":"lost"')) lost++; }));
  }
  const cpu0 = process.cpuUsage();
  const serverCpu0 = cpuSeconds(server.proc.pid);
  const steps0 = (await get(server, '/api/stats')).steps_total;
  const f0 = frames;
  const t0 = Date.now();
  const floor = runFloor(1000, seconds);
  await sleep(seconds * 1000);
  const elapsed = (Date.now() - t0) / 1000;
  const serverCpu = cpuSeconds(server.proc.pid) - serverCpu0;
  const steps = (await get(server, '/api/stats')).steps_total - steps0;
  const infos = await Promise.all(ids.map((id) => get(server, `/api/sessions/${id}`)));
  const p99s = infos.map((x) => x.lateness.p99);
  const stats = await get(server, '/api/stats');
  const behind = infos.map((x) => (Date.now() / 1000 - x.created_at) - x.t);
  const result = {
    scenario: 'realtime', sessions: n, seconds: elapsed,
    sessions_p99_under_1ms: p99s.filter((p) => p < 1e-3).length,
    lateness_p99_median: quantile(p99s, 0.5), lateness_p99_worst: maxOf(p99s),
    lateness_server_p99: stats.lateness.p99, lateness_server_max: stats.lateness.max,
    sim_behind_wall_max_s: maxOf(behind),
    steps_per_second: stats.steps_per_second,
    frames_per_second_received: (frames - f0) / elapsed, frames_dropped: stats.frames_dropped, lost_notices: lost,
    server_rss_mib: rssKiB(server.proc.pid) / 1024,
    // The server's CPU over the measured window, and per step taken in it (everything the
    // server does: the steps, streaming, archive, DDS), which the machine's load changes
    // far less than it changes lateness.
    server_cpu_cores: serverCpu / elapsed, server_cpu_us_per_step: steps > 0 ? (serverCpu * 1e6) / steps : null,
    loadgen_cpu_s: (process.cpuUsage(cpu0).user + process.cpuUsage(cpu0).system) / 1e6,
    floor: await floor,
  };
  for (const c of clients) c.terminate();
  server.proc.kill('SIGTERM');
  return result;
}

// A Foxglove client reduced to what the measurement needs: subscribe to every advertised
// channel, read the binary header (op, subscription, timestamp) of each message.
function foxgloveClient(server, id, onMessage) {
  return new Promise((resolve, reject) => {
    const ws = new WebSocket(`ws://127.0.0.1:${server.port}/foxglove?session=${id}&hz=60`, ['foxglove.websocket.v1'], { perMessageDeflate: false });
    let nextSub = 0;
    ws.on('message', (data, isBinary) => {
      if (isBinary) return onMessage(data);
      const msg = JSON.parse(data.toString());
      if (msg.op === 'advertise') {
        ws.send(JSON.stringify({ op: 'subscribe', subscriptions: msg.channels.map((c) => ({ id: nextSub++, channelId: c.id })) }));
        resolve(ws);
      }
    });
    ws.on('error', reject);
  });
}

async function foxglove(m, seconds) {
  const server = await startServer([]);
  const s = await post(server, '/api/sessions', { scenario });
  // When each sample was fanned out: the `wall` of the same sample on a /stream client
  // (written in the same loop that hands the sample to the Foxglove encoders).
  const wallAt = new Map();  // sim time in us -> server wall ms
  const reference = await stream(server, s.id, 60, (d) => {
    const text = d.toString();
    const i = text.indexOf('"t":');
    if (i >= 0) wallAt.set(Math.round(parseFloat(text.slice(i + 4)) * 1e6), wallOf(d) * 1000);
  });
  const received = [];  // [sim time us, receive ms]
  const perClient = new Array(m).fill(0);
  let others = 0;
  let measuring = false;
  const clients = [];
  for (let i = 0; i < m; i++) {
    clients.push(await foxgloveClient(server, s.id, (d) => {
      if (!measuring) return;
      if (d[0] !== 1) { others++; return; }  // Time messages
      received.push([Math.round(Number(d.readBigUInt64LE(5)) / 1e3), nowEpochMs()]);
      perClient[i]++;
    }));
  }
  await sleep(1000);
  const serverCpu0 = cpuSeconds(server.proc.pid);
  const clientCpu0 = process.cpuUsage();
  measuring = true;
  await sleep(seconds * 1000);
  measuring = false;
  await sleep(200);  // the reference stream's last frames
  const serverCpu = cpuSeconds(server.proc.pid) - serverCpu0;
  const clientCpu = process.cpuUsage(clientCpu0);
  const latencies = [];
  for (const [t, at] of received) if (wallAt.has(t)) latencies.push(at - wallAt.get(t));
  const stats = await get(server, '/api/stats');
  const info = await get(server, `/api/sessions/${s.id}`);
  const result = {
    scenario: 'foxglove', clients: m, hz: 60, seconds, channels_per_client: 6,
    messages_received: received.length, latencies_matched: latencies.length, time_messages: others,
    per_client_min: Math.min(...perClient), per_client_max: Math.max(...perClient),
    // (a loop: 100 clients x 3 channels x 60 Hz is too many values to spread into Math.max)
    latency_ms_p50: quantile(latencies, 0.5), latency_ms_p99: quantile(latencies, 0.99),
    latency_ms_max: latencies.reduce((a, b) => Math.max(a, b), -Infinity),
    frames_dropped: stats.frames_dropped, session_lateness_p99: info.lateness.p99,
    server_cpu_cores: serverCpu / seconds, loadgen_cpu_cores: (clientCpu.user + clientCpu.system) / 1e6 / seconds,
    server_rss_mib: rssKiB(server.proc.pid) / 1024,
  };
  for (const c of clients) c.terminate();
  reference.terminate();
  server.proc.kill('SIGTERM');
  return result;
}

// The fanout clients live in `procs` child processes (this file again, `fanout-clients`
// mode), so that the receiving side can be spread over cores and its share of the latency
// seen: with 1000 clients in one Node process, that process is a large part of the figure.
// Each child reports its latencies (client receive time - the frame's `wall`) and its CPU.
async function fanoutClients(port, id, count) {
  const latencies = [];
  let measuring = false;
  const clients = [];
  let cpu0 = null;
  for (let i = 0; i < count; i++) {
    clients.push(await stream({ port }, id, 60, (d) => {
      if (!measuring) return;
      const w = wallOf(d);
      if (w !== null) latencies.push(nowEpochMs() - w * 1000);
    }));
  }
  process.on('message', (msg) => {
    if (msg === 'measure') { cpu0 = process.cpuUsage(); measuring = true; }
    if (msg === 'stop') {
      measuring = false;
      const cpu = process.cpuUsage(cpu0);
      for (const c of clients) c.terminate();
      process.send({ latencies: Float64Array.from(latencies), cpu_s: (cpu.user + cpu.system) / 1e6 }, () => process.exit(0));
    }
  });
  process.send('ready');
}

async function fanout(m, seconds, procs) {
  const server = await startServer([]);
  const s = await post(server, '/api/sessions', { scenario });
  const children = [];
  for (let p = 0; p < procs; p++) {
    const count = Math.floor(m / procs) + (p < m % procs ? 1 : 0);
    const child = fork(new URL(import.meta.url).pathname, ['fanout-clients', String(server.port), s.id, String(count)],
                       { serialization: 'advanced', stdio: ['ignore', 'inherit', 'inherit', 'ipc'] });
    await new Promise((resolve, reject) => {
      child.once('message', resolve);
      child.once('exit', (c) => reject(new Error(`fanout client process exited ${c}`)));
    });
    children.push(child);
  }
  await sleep(1000);
  const stats0 = await get(server, '/api/stats');
  const serverCpu0 = cpuSeconds(server.proc.pid);
  const serverUser0 = userCpuSeconds(server.proc.pid);
  for (const c of children) c.send('measure');
  await sleep(seconds * 1000);
  const serverCpu = cpuSeconds(server.proc.pid) - serverCpu0;
  const serverUser = userCpuSeconds(server.proc.pid) - serverUser0;
  const stats = await get(server, '/api/stats');
  const reports = children.map((c) => new Promise((resolve) => c.once('message', resolve)));
  for (const c of children) c.send('stop');
  const done = await Promise.all(reports);
  const latencies = [];
  for (const r of done) for (const x of r.latencies) latencies.push(x);
  const info = await get(server, `/api/sessions/${s.id}`);
  const sent = stats.frames_sent - stats0.frames_sent;
  const result = {
    scenario: 'fanout', clients: m, client_processes: procs, hz: 60, seconds,
    frames_received: latencies.length, expected_frames: Math.round(m * 60 * seconds),
    latency_ms_p50: quantile(latencies, 0.5), latency_ms_p99: quantile(latencies, 0.99), latency_ms_max: maxOf(latencies),
    frames_dropped: stats.frames_dropped, clients_at_end: stats.clients, session_lateness_p99: info.lateness.p99,
    // Everything the server did in the window (session, archive, DDS included), per 1000
    // frames it handed to sockets: robust on a shared machine, where latency is not.
    // frames_sent counts frames handed to sockets in the window; the user part leaves out
    // the kernel's TCP work (a sendmsg per frame), which no server-side change avoids.
    frames_sent: sent,
    server_cpu_cores: serverCpu / seconds, server_cpu_s_per_1000_frames: sent ? (serverCpu / sent) * 1000 : null,
    server_user_cpu_s_per_1000_frames: sent ? (serverUser / sent) * 1000 : null,
    loadgen_cpu_cores: done.reduce((a, r) => a + r.cpu_s, 0) / seconds,
    load_average_1m: os.loadavg()[0],
    server_rss_mib: rssKiB(server.proc.pid) / 1024,
  };
  server.proc.kill('SIGTERM');
  return result;
}

async function memory(n, m) {
  const server = await startServer(['--max-sessions', String(n + 10)]);
  await sleep(500);
  const base = rssKiB(server.proc.pid);
  // Idle sessions: paused right away, history at its default (10,000 samples at 100 Hz).
  const ids = [];
  for (let i = 0; i < n; i++) {
    const s = await post(server, '/api/sessions', { scenario: { ...scenario, duration: 10 }, mode: 'fast' });
    ids.push(s.id);
  }
  await sleep(3000);  // they finish 10 s of sim time each: a full default history of 1001 samples
  const withSessions = rssKiB(server.proc.pid);
  // Stalled clients on one fast-streaming session: each stops reading at once.
  const live = await post(server, '/api/sessions', { scenario: { ...scenario, dt: 0.0001 } });
  const stalled = [];
  for (let i = 0; i < m; i++) {
    const ws = await stream(server, live.id, 10000, () => {});
    ws._socket.pause();
    stalled.push(ws);
  }
  await sleep(4000);  // kernel buffers and the per-client queues fill up
  const withClients = rssKiB(server.proc.pid);
  const stats = await get(server, '/api/stats');
  const result = {
    scenario: 'memory', sessions: n, stalled_clients: m,
    base_rss_mib: base / 1024,
    kib_per_finished_10s_session: (withSessions - base) / n,
    kib_per_stalled_client: (withClients - withSessions) / m,
    frames_dropped: stats.frames_dropped,
  };
  for (const c of stalled) c.terminate();
  server.proc.kill('SIGTERM');
  return result;
}

// CPU seconds (user + system) of a process so far, from /proc; userCpuSeconds: user only.
const cpuSeconds = (pid) => {
  const fields = fs.readFileSync(`/proc/${pid}/stat`, 'utf8').split(') ')[1].split(' ');
  return (Number(fields[11]) + Number(fields[12])) / 100;  // utime, stime in clock ticks
};
const userCpuSeconds = (pid) => Number(fs.readFileSync(`/proc/${pid}/stat`, 'utf8').split(') ')[1].split(' ')[11]) / 100;

// N real-time 1 kHz sessions recording into the archive (at its default rate, or every
// step with `-- --archive-hz 0`) or not (`-- --no-archive`), no telemetry clients: what the
// archive costs the simulation, and whether it keeps up.
async function archiveLoad(n, seconds) {
  const server = await startServer(['--history-samples', '1000', '--max-sessions', String(n + 10)]);
  const ids = [];
  for (let i = 0; i < n; i++) ids.push((await post(server, '/api/sessions', { scenario, stream_hz: 1 })).id);
  const cpu0 = cpuSeconds(server.proc.pid);
  const t0 = Date.now();
  const floor = runFloor(1000, seconds);
  let queueMax = 0;
  while (Date.now() - t0 < seconds * 1000) {
    await sleep(250);
    const a = (await get(server, '/api/stats')).archive;
    if (a) queueMax = Math.max(queueMax, a.queue_samples);
  }
  const elapsed = (Date.now() - t0) / 1000;
  const cpu = cpuSeconds(server.proc.pid) - cpu0;
  const infos = await Promise.all(ids.map((id) => get(server, `/api/sessions/${id}`)));
  const stats = await get(server, '/api/stats');
  const p99s = infos.map((x) => x.lateness.p99);
  const stopAt = Date.now();
  const exited = new Promise((r) => server.proc.once('exit', r));
  server.proc.kill('SIGTERM');
  await exited;
  const a = stats.archive;
  return {
    scenario: 'archive', sessions: n, seconds: elapsed,
    sessions_p99_under_1ms: p99s.filter((p) => p < 1e-3).length,
    lateness_p99_median: quantile(p99s, 0.5), lateness_p99_worst: maxOf(p99s),
    lateness_server_p99: stats.lateness.p99,
    steps_per_second: stats.steps_per_second,
    server_cpu_cores: cpu / elapsed,
    archive_samples_written: a ? a.samples_written : null,
    archive_samples_per_second: a ? a.samples_written / elapsed : null,
    archive_samples_dropped: a ? a.samples_dropped : null,
    archive_queue_max_samples: a ? queueMax : null,
    archive_batch_p50_ms: a ? a.write_latency.p50 * 1e3 : null,
    archive_batch_p99_ms: a ? a.write_latency.p99 * 1e3 : null,
    archive_db_mib: a ? a.bytes / 2 ** 20 : null,
    shutdown_s: (Date.now() - stopAt) / 1000,
    floor: await floor,
  };
}

async function lockstep(steps) {
  const server = await startServer([]);
  const dt = 1e-4;
  const s = await post(server, '/api/sessions', {
    scenario: { preset: 'paper', dt, duration: steps * dt, controller: { type: 'external', external: { sync: 'lockstep', transport } } },
    mode: 'fast', history_hz: 100,
  });
  const t0 = Date.now();
  const cpu0 = process.cpuUsage();
  const link = transport === 'dds'
    ? ['--dds-domain', String(ddsDomain), ...(ddsProfile ? ['--dds-profile', ddsProfile] : [])]
    : ['--server', server.base];
  const ctl = spawn(amsim, ['controller', '--transport', transport, '--session', s.id, '--law', 'smc', ...link], { stdio: 'inherit' });
  const code = await new Promise((r) => ctl.on('exit', r));
  const elapsed = (Date.now() - t0) / 1000;
  const info = await get(server, `/api/sessions/${s.id}`);
  server.proc.kill('SIGTERM');
  return {
    scenario: 'lockstep', transport, law: 'smc', controller_exit: code, state: info.state,
    steps: info.steps, seconds: elapsed, steps_per_second: info.steps / elapsed,
    round_trip_p50_s: info.controller_link.round_trip.p50, round_trip_p99_s: info.controller_link.round_trip.p99,
    round_trip_max_s: info.controller_link.round_trip.max, timeouts: info.controller_link.timeouts,
    loadgen_cpu_s: (process.cpuUsage(cpu0).user + process.cpuUsage(cpu0).system) / 1e6,
  };
}

// Latest mode (hardware-in-the-loop style): N real-time external-controller sessions at
// --rate-hz (1000 by default; the session's dt is the period) driven by a controller in
// another process than the server, for `seconds` after a 1 s warm-up.
//   --controller node  (default; WebSocket) this process answers every session with a
//                      computed-torque PD law from the request fields alone, over --encoding
//                      binary (default) or json; it records each session's request
//                      inter-arrival itself
//   --controller amsim one `amsim controller --law smc` process for all the sessions
//                      (--transport websocket or dds, --encoding for websocket), which
//                      reports inter-arrival in its --stats file
// Reports the late fraction (all sessions and the worst), the server's round trip p50/p99,
// the controller's inter-arrival p50/p99, diverged sessions, the server's CPU per session
// instant, and the floor probe at the same rate.
const KP_LATEST = 400, KD_LATEST = 40;  // 20 rad/s error dynamics: tolerates a few late instants at 1 kHz
const PD_FIELDS = ['xi_ref_ddot', 'e', 'e_dot', 'M0', 'C0_xidot', 'G0'];
const PD_SIZES = { xi_ref_ddot: 8, e: 8, e_dot: 8, M0: 64, C0_xidot: 8, G0: 8 };
function pdLaw(get) {
  const a = new Float64Array(8), u = new Float64Array(8);
  for (let i = 0; i < 8; i++) a[i] = get('xi_ref_ddot', i) - KD_LATEST * get('e_dot', i) - KP_LATEST * get('e', i);
  for (let i = 0; i < 8; i++) {
    let sum = get('C0_xidot', i) + get('G0', i);
    for (let j = 0; j < 8; j++) sum += get('M0', 8 * i + j) * a[j];
    u[i] = sum;
  }
  return u;
}
function nodeController(server, id, encoding, gaps) {
  const query = encoding === 'binary' ? `?encoding=binary&fields=${PD_FIELDS.join(',')}` : '';
  const ws = new WebSocket(`ws://127.0.0.1:${server.port}/api/sessions/${id}/control${query}`, { perMessageDeflate: false });
  const offsets = {};
  let at = 24;
  for (const f of PD_FIELDS) { offsets[f] = at; at += 8 * PD_SIZES[f]; }
  const command = Buffer.alloc(24 + 64);
  command.write('AMCM', 0, 'latin1');
  command.writeUInt16LE(1, 4); command.writeUInt16LE(8, 6); command.writeUInt32LE(1, 8);
  let last = null;
  ws.on('message', (d, isBinary) => {
    const now = performance.now();
    let u, seq, link;
    if (isBinary) {
      if (d.toString('latin1', 0, 4) !== 'AMRQ') return;
      link = d.readUInt32LE(12); seq = d.readBigUInt64LE(16);
      u = pdLaw((f, i) => d.readDoubleLE(offsets[f] + 8 * i));
    } else {
      const m = JSON.parse(d.toString());
      if (m.type !== 'control_request') return;
      seq = m.seq;
      u = pdLaw((f, i) => (f === 'M0' ? m.M0[Math.floor(i / 8)][i % 8] : m[f][i]));
    }
    if (last !== null) gaps.push(now - last);
    last = now;
    if (isBinary) {
      command.writeUInt32LE(link, 12); command.writeBigUInt64LE(seq, 16);
      for (let i = 0; i < 8; i++) command.writeDoubleLE(u[i], 24 + 8 * i);
      ws.send(command, { binary: true });
    } else {
      ws.send(`{"op":"control","seq":${seq},"u":[${Array.from(u).join(',')}]}`);
    }
  });
  return new Promise((r, j) => { ws.once('open', () => r(ws)); ws.once('error', j); });
}

async function latest(n, seconds) {
  const hz = rateHz ?? 1000;
  const dt = 1 / hz;
  if (controllerKind === 'node' && transport !== 'websocket') throw new Error('--controller node drives over WebSocket only');
  const server = await startServer(['--history-samples', '1000', '--max-sessions', String(n + 10)]);
  const sc = { preset: 'paper', dt, duration: null,
    controller: { type: 'external', sample_period: 0, external: { sync: 'latest', transport, timeout: 10 } } };
  // Each session is paused as soon as it exists and resumed once every controller is
  // attached: a vehicle left without commands while the others are created starts its
  // run far from the reference (and a law's transient from there is not what is measured).
  const ids = [];
  for (let i = 0; i < n; i++) {
    const id = (await post(server, '/api/sessions', { scenario: sc, stream_hz: 30 })).id;
    await post(server, `/api/sessions/${id}/pause`, {});
    ids.push(id);
  }
  const gaps = ids.map(() => []);
  const sockets = [];
  let ctl = null, ctlExit = null, statsFile = null;
  if (controllerKind === 'node') {
    for (let i = 0; i < n; i++) sockets.push(await nodeController(server, ids[i], encoding, gaps[i]));
  } else {
    const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'amsim-latest-'));
    tempDirs.push(dir);
    statsFile = path.join(dir, 'stats.json');
    const link = transport === 'dds'
      ? ['--dds-domain', String(ddsDomain), ...(ddsProfile ? ['--dds-profile', ddsProfile] : [])]
      : ['--server', server.base, '--encoding', encoding];
    ctl = spawn(amsim, ['controller', '--transport', transport, '--law', 'smc', '--stats', statsFile,
      ...ids.flatMap((id) => ['--session', id]), ...link], { stdio: ['ignore', 'ignore', 'pipe'] });
    let ctlErr = '';
    ctl.stderr.on('data', (d) => { ctlErr += d; });
    ctlExit = new Promise((r) => ctl.on('exit', (code) => r({ code, stderr: ctlErr })));
  }
  // Attached: over WebSocket once each socket is open; over DDS when the server has
  // matched the controller's reader (controller_link.connected).
  const attached = async () => (await Promise.all(ids.map((id) => get(server, `/api/sessions/${id}`))))
    .every((d) => d.controller_link.connected);
  for (const deadline = Date.now() + 30000; !(await attached());) {
    if (Date.now() > deadline) throw new Error('the controller did not attach to every session within 30 s');
    await sleep(50);
  }
  await Promise.all(ids.map((id) => post(server, `/api/sessions/${id}/resume`, {})));
  await sleep(1000);  // warm-up: the first instants served
  for (const g of gaps) g.length = 0;
  const before = await Promise.all(ids.map((id) => get(server, `/api/sessions/${id}`)));
  const t0 = Date.now();
  const serverCpu0 = cpuSeconds(server.proc.pid), loadCpu0 = process.cpuUsage();
  const ctlCpu0 = ctl ? cpuSeconds(ctl.pid) : 0;
  const floor = runFloor(hz, seconds);
  await sleep(seconds * 1000);
  const serverCpu = cpuSeconds(server.proc.pid) - serverCpu0, loadCpu = process.cpuUsage(loadCpu0);
  const ctlCpu = ctl ? cpuSeconds(ctl.pid) - ctlCpu0 : (loadCpu.user + loadCpu.system) / 1e6;
  const elapsed = (Date.now() - t0) / 1000;
  const after = await Promise.all(ids.map((id) => get(server, `/api/sessions/${id}`)));
  const stats = await get(server, '/api/stats');
  let requests = 0, late = 0;
  const fractions = [], rtP50 = [], rtP99 = [];
  after.forEach((a, i) => {
    const r = a.controller_link.requests - before[i].controller_link.requests;
    const l = a.controller_link.late - before[i].controller_link.late;
    requests += r; late += l; fractions.push(r ? l / r : 1);
    rtP50.push(a.controller_link.round_trip.p50); rtP99.push(a.controller_link.round_trip.p99);
  });
  const diverged = after.filter((a) => a.state !== 'running').map((a) => `${a.id}: ${a.state} ${a.reason ?? ''}`.trim());
  // The sessions end (stopped), so `amsim controller` exits and writes its report.
  await Promise.all(ids.map((id) => fetch(`${server.base}/api/sessions/${id}/stop`, { method: 'POST' })));
  let interArrival;
  if (ctl) {
    const ended = await Promise.race([ctlExit, sleep(30000).then(() => null)]);
    if (!ended) ctl.kill('SIGKILL');
    const report = ended && fs.existsSync(statsFile) ? JSON.parse(fs.readFileSync(statsFile, 'utf8')) : null;
    interArrival = report && {
      p50_ms_median: quantile(report.sessions.map((s) => s.inter_arrival.p50 * 1e3), 0.5),
      p99_ms_median: quantile(report.sessions.map((s) => s.inter_arrival.p99 * 1e3), 0.5),
      p99_ms_worst: maxOf(report.sessions.map((s) => s.inter_arrival.p99 * 1e3)),
      max_ms: maxOf(report.sessions.map((s) => s.inter_arrival.max * 1e3)),
      resolution: report.sessions[0]?.inter_arrival.resolution,
      source: 'amsim controller --stats (whole run, warm-up included)',
    };
  } else {
    const p99s = gaps.map((g) => quantile(g, 0.99));
    interArrival = {
      p50_ms_median: quantile(gaps.map((g) => quantile(g, 0.5)), 0.5), p99_ms_median: quantile(p99s, 0.5),
      p99_ms_worst: maxOf(p99s), max_ms: maxOf(gaps.map(maxOf)), source: 'this process, exact, measured window',
    };
    for (const ws of sockets) ws.terminate();
  }
  server.proc.kill('SIGTERM');
  return {
    scenario: 'latest', sessions: n, control_hz: hz, controller: controllerKind === 'node' ? `node pd (${encoding})` : `amsim controller --law smc (${transport === 'dds' ? 'dds' : encoding})`,
    transport, seconds: elapsed, requests, late,
    late_fraction: requests ? late / requests : null, late_fraction_worst_session: maxOf(fractions),
    diverged: diverged.length, not_running: diverged.slice(0, 5),
    round_trip_ms: { p50_median: quantile(rtP50, 0.5) * 1e3, p99_median: quantile(rtP99, 0.5) * 1e3, p99_worst: maxOf(rtP99) * 1e3 },
    inter_arrival_ms: interArrival,
    lateness_server_p99: stats.lateness.p99, scheduling: stats.scheduling,
    server_cpu_cores: serverCpu / elapsed, server_cpu_us_per_instant: requests ? serverCpu / requests * 1e6 : null,
    controller_cpu_cores: ctlCpu / elapsed,
    floor: await floor,
  };
}

if (!['websocket', 'dds'].includes(transport) || (transport === 'dds' && !conditions.dds)) {
  console.error('--transport is websocket or dds (dds needs the server\'s DDS: no --no-dds)');
  process.exit(2);
}
const runs = {
  lockstep: () => lockstep(Number(a1 || 50000)),
  latest: () => latest(Number(a1 || 50), Number(a2 || 10)),
  archive: () => archiveLoad(Number(a1 || 100), Number(a2 || 15)),
  realtime: () => realtime(Number(a1 || 100), Number(a2 || 15)),
  fanout: () => fanout(Number(a1 || 100), Number(a2 || 10), clientProcs),
  foxglove: () => foxglove(Number(a1 || 100), Number(a2 || 10)),
  memory: () => memory(Number(a1 || 200), Number(a2 || 20)),
};
if (scenarioName === 'fanout-clients') {
  await fanoutClients(Number(a1), a2, Number(a3));  // a child of `fanout`; exits when told
} else if (!runs[scenarioName]) {
  console.error('usage: node bench/load/load.mjs realtime N [s] | fanout M [s] [--client-procs K] | memory N M | archive N [s] | lockstep [steps] [--transport dds|websocket] | latest N [s] [--controller node|amsim] [--encoding binary|json] [--transport websocket|dds] [--rate-hz HZ] [--amsim PATH] [-- serve args]');
  process.exit(2);
} else {
  console.log(JSON.stringify({ ...(await runs[scenarioName]()), ...conditions }));
  process.exit(0);
}
