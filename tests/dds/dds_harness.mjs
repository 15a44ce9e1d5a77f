// Helpers for the DDS tests: real processes (publisher, `amsim dds-echo`, the Cyclone DDS
// reader, `amsim serve`) with captured output, bounded waits, and JSON-line parsing.
import { spawn } from 'node:child_process';
import { once } from 'node:events';
import { readdirSync } from 'node:fs';

const root = new URL('../../', import.meta.url).pathname;
export const AMSIM = process.env.AMSIM_BIN || `${root}build/amsim`;
export const PUBLISHER = process.env.AMSIM_DDS_PUBLISHER || `${root}build/tests/dds/amsim_dds_test_publisher`;
export const CYCLONE = process.env.AMSIM_CYCLONE_READER || `${root}build/tests/dds/amsim_cyclone_reader`;
export const CYCLONE_V2 = process.env.AMSIM_CYCLONE_READER_V2 || `${root}build/tests/dds/amsim_cyclone_reader_v2`;
export const CYCLONE_CONTROLLER = process.env.AMSIM_CYCLONE_CONTROLLER || `${root}build/tests/dds/amsim_cyclone_controller`;
export const PROFILE = process.env.AMSIM_DDS_PROFILE || `${root}server/dds/profiles/loopback.xml`;

// Starts a process; `stdout` and `stderr` accumulate, `lines()` parses stdout JSON lines.
export function start(cmd, args, env = {}) {
  const proc = spawn(cmd, args, { stdio: ['ignore', 'pipe', 'pipe'], env: { ...process.env, ...env } });
  const p = {
    proc, stdout: '', stderr: '', exitCode: null,
    exited: once(proc, 'exit').then(([code, signal]) => { p.exitCode = code ?? signal; return p.exitCode; }),
    lines() { return p.stdout.split('\n').filter((l) => l.length > 0).map((l) => JSON.parse(l)); },
    // Resolves when stderr matches `pattern`; rejects after `ms` or if the process exits.
    async waitStderr(pattern, ms = 10000) {
      const deadline = Date.now() + ms;
      while (!pattern.test(p.stderr)) {
        if (p.exitCode !== null) throw new Error(`${cmd} exited (${p.exitCode}) before ${pattern}: ${p.stderr}`);
        if (Date.now() > deadline) throw new Error(`${cmd}: no ${pattern} in ${ms} ms: ${p.stderr}`);
        await new Promise((r) => setTimeout(r, 20));
      }
    },
    // Resolves to the exit code; kills the process (SIGKILL) if it takes longer than `ms`.
    async wait(ms = 20000) {
      const timer = setTimeout(() => proc.kill('SIGKILL'), ms);
      const code = await p.exited;
      clearTimeout(timer);
      return code;
    },
    async stop(ms = 10000) {
      if (p.exitCode === null) proc.kill('SIGTERM');
      return p.wait(ms);
    },
  };
  proc.stdout.on('data', (d) => { p.stdout += d; });
  proc.stderr.on('data', (d) => { p.stderr += d; });
  return p;
}

export function ddsEcho(domain, topic, extra = []) {
  return start(AMSIM, ['dds-echo', '--topic', topic, '--domain', String(domain), '--profile', PROFILE, ...extra]);
}

export function cycloneReader(domain, topics, extra = []) {
  const args = ['--loopback', '--domain', String(domain), ...extra];
  for (const t of topics) args.push('--topic', t);
  return start(CYCLONE, args);
}

// The version 2 reader (amsim/v2/...): topics state, torque, vehicle, ros2-state, ...
export function cycloneReaderV2(domain, topics, extra = []) {
  const args = ['--loopback', '--domain', String(domain), ...extra];
  for (const t of topics) args.push('--topic', t);
  return start(CYCLONE_V2, args);
}

// Fast DDS shared-memory segments and port files currently in /dev/shm.
export function shmSegments() {
  try {
    return new Set(readdirSync('/dev/shm').filter((f) => f.includes('fastrtps')));
  } catch {
    return new Set();
  }
}

// Groups samples by session id, keeping arrival order.
export function bySession(samples) {
  const out = new Map();
  for (const s of samples) {
    if (!out.has(s.session_id)) out.set(s.session_id, []);
    out.get(s.session_id).push(s);
  }
  return out;
}

export const STATE_FIELDS = ['t', 'xi', 'xi_dot', 'xi_ref', 'e'];
export const TORQUE_FIELDS = ['t', 'u', 'f_hat', 'f', 's', 'c_hat'];

// A JSON call to a server under test: {status, body} (body null when not JSON).
export async function api(base, method, path, body) {
  const init = { method, headers: {} };
  if (body !== undefined) {
    init.body = JSON.stringify(body);
    init.headers['content-type'] = 'application/json';
  }
  const res = await fetch(base + path, init);
  return { status: res.status, body: await res.json().catch(() => null) };
}

// Polls `predicate` every 50 ms until it holds, or fails after `ms` naming `what`.
export async function waitFor(predicate, ms, what) {
  const deadline = Date.now() + ms;
  while (!(await predicate())) {
    if (Date.now() > deadline) throw new Error(`timed out waiting for ${what}`);
    await new Promise((r) => setTimeout(r, 50));
  }
}
