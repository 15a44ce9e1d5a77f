#!/usr/bin/env node
// Churn benchmark of `amsim serve` (issue 20, "memory is bounded by what is live"): a measurement,
// not a test. Starts its own server with the defaults a user gets (the archive on in a fresh
// temp data dir, DDS on on a domain of its own), creates N short fast sessions one after
// another (a few in flight at once), lets each finish, and samples the server's RSS. After
// a warm-up of W sessions (when the kept ended sessions have reached --max-sessions) the RSS
// should stay flat: what grows after it grows with what was served, not with what is live.
//
// Usage: node bench/churn/churn.mjs [--sessions 100000] [--warmup 1000] [--in-flight 4]
//          [--duration-s 0.2] [--sample-every 1000] [--out PREFIX] [--amsim PATH] [-- serve args]
// Prints one JSON line per sample and a summary line; writes PREFIX.json (default
// bench/results/churn-<UTC time>). Exit status 0 when the RSS growth after the warm-up is
// below --limit-mib (default 2), 1 otherwise, 2 for bad arguments.
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { startServe } from '../../tests/support/server_process.mjs';

const root = path.resolve(path.dirname(new URL(import.meta.url).pathname), '../..');
const argv = process.argv.slice(2);
const dashdash = argv.indexOf('--');
const serveExtra = dashdash >= 0 ? argv.slice(dashdash + 1) : [];
const args = dashdash >= 0 ? argv.slice(0, dashdash) : argv;
const o = {
  sessions: 100000, warmup: 1000, inFlight: 4, durationS: 0.2, sampleEvery: 1000, limitMib: 2,
  amsim: path.join(root, 'build/amsim'),
  out: path.join(root, 'bench/results', `churn-${new Date().toISOString().replace(/[:.]/g, '-')}`),
};
const flags = {
  '--sessions': ['sessions', Number], '--warmup': ['warmup', Number], '--in-flight': ['inFlight', Number],
  '--duration-s': ['durationS', Number], '--sample-every': ['sampleEvery', Number], '--limit-mib': ['limitMib', Number],
  '--amsim': ['amsim', String], '--out': ['out', String],
};
for (let i = 0; i < args.length; i += 2) {
  const flag = flags[args[i]];
  const value = flag ? flag[1](args[i + 1]) : undefined;
  if (!flag || args[i + 1] === undefined || (flag[1] === Number && !(value > 0))) {
    console.error(`churn.mjs: bad option ${args[i]} ${args[i + 1] ?? ''} (see the header of this file)`);
    process.exit(2);
  }
  o[flag[0]] = value;
}
if (o.warmup >= o.sessions) {
  console.error('churn.mjs: --warmup must be below --sessions');
  process.exit(2);
}

const domain = 150 + (process.pid % 50);
const serve = await startServe({
  amsim: o.amsim, args: ['--log-level', 'warn', ...serveExtra], tempPrefix: 'amsim-churn-', ddsDomain: domain, stderr: 'inherit',
});
const server = serve.proc;
process.on('SIGINT', () => process.exit(130));
const base = serve.base;

function memory() {
  const status = fs.readFileSync(`/proc/${server.pid}/status`, 'utf8');
  const kib = (key) => Number(status.match(new RegExp(`${key}:\\s+(\\d+)`))[1]);
  return { rss_kib: kib('VmRSS'), rss_anon_kib: kib('RssAnon') };
}

const body = JSON.stringify({
  scenario: { preset: 'paper-l015', controller: { type: 'smc' }, dt: 1e-3, duration: o.durationS }, mode: 'fast',
});
async function oneSession() {
  const created = await fetch(`${base}/api/sessions`, { method: 'POST', body });
  if (created.status !== 201) throw new Error(`POST /api/sessions: ${created.status} ${await created.text()}`);
  const { id } = await created.json();
  // Done when it has ended and settled (its counts final, the archive holding it whole).
  for (const deadline = Date.now() + 60000; Date.now() < deadline;) {
    const d = await (await fetch(`${base}/api/sessions/${id}`)).json();
    if (d.settled === true) {
      if (d.state !== 'finished') throw new Error(`${id} ended ${d.state}: ${d.reason}`);
      return;
    }
    await new Promise((r) => setTimeout(r, 5));
  }
  throw new Error(`${id} did not settle within 60 s`);
}

const samples = [];
const started = Date.now();
let next = 0;
let done = 0;
let warmRss = null;
async function worker() {
  while (next < o.sessions) {
    next++;
    await oneSession();
    done++;
    if (done === o.warmup || done % o.sampleEvery === 0 || done === o.sessions) {
      const m = { sessions: done, elapsed_s: (Date.now() - started) / 1000, ...memory() };
      if (done === o.warmup) warmRss = m.rss_kib;
      samples.push(m);
      console.log(JSON.stringify(m));
    }
  }
}
await Promise.all(Array.from({ length: o.inFlight }, worker));
const last = samples.at(-1);
const stats = await (await fetch(`${base}/api/stats`)).json();
const summary = {
  benchmark: 'churn', date: new Date().toISOString(), host: os.hostname(), cpus: os.cpus().length,
  cpu_model: os.cpus()[0]?.model, options: o, serve_args: serve.args.slice(1),
  sessions: done, warmup: o.warmup, wall_s: (Date.now() - started) / 1000,
  rss_after_warmup_mib: warmRss / 1024, rss_end_mib: last.rss_kib / 1024,
  growth_after_warmup_mib: (last.rss_kib - warmRss) / 1024,
  growth_per_1000_sessions_kib: ((last.rss_kib - warmRss) / (done - o.warmup)) * 1000,
  archive: stats.archive, dds: stats.dds, samples,
};
summary.pass = summary.growth_after_warmup_mib < o.limitMib;
fs.mkdirSync(path.dirname(o.out), { recursive: true });
fs.writeFileSync(`${o.out}.json`, JSON.stringify(summary, null, 1));
console.log(JSON.stringify({ ...summary, samples: undefined }));
await serve.stop();
process.exit(summary.pass ? 0 : 1);
