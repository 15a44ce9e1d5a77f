// One way to run a real `amsim serve` for the tests and the benchmarks: an ephemeral
// loopback port read from the server's "listening on" line, a data directory of its own
// that is removed when the server exits, an optional DDS domain of its own, and a bounded
// stop. The test harnesses (tests/server, tests/browser) and the load, soak and churn
// generators (bench/) wrap it with their own defaults.
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';

const running = new Set();
// A test or benchmark that dies leaves no server and no data directory behind.
process.on('exit', () => {
  for (const s of running) {
    if (s.proc.exitCode === null && s.proc.signalCode === null) s.proc.kill('SIGKILL');
    if (s.ownedDataDir) fs.rmSync(s.ownedDataDir, { recursive: true, force: true });
  }
});

// Options:
//   amsim        the binary
//   args         serve's arguments after `--listen` (the caller's defaults and flags)
//   listen       the address to bind (default an ephemeral loopback port)
//   dataDir      a directory to use and keep, or 'temp' (default) for a fresh one removed
//                when the server exits; ignored when args name --data-dir or --no-archive
//   tempPrefix   the fresh directory's name prefix
//   ddsDomain    a domain to publish on, unless args name --dds-domain or --no-dds
//   stderr       'pipe' (default: kept, see stderr()) or 'inherit'
//   onStderr     called with each chunk of the server's stderr (with stderr 'pipe')
//   startTimeoutMs  how long to wait for the address (default 15 s)
// Resolves to {proc, port, address, base, dataDir, args, exited, stdout(), stderr(),
// output(), stop()}.
export function startServe({
  amsim, args = [], listen = '127.0.0.1:0', dataDir = 'temp', tempPrefix = 'amsim-serve-', ddsDomain = null,
  stderr = 'pipe', onStderr = null, startTimeoutMs = 15000,
} = {}) {
  const defaults = [];
  let ownedDataDir = null;
  let usedDataDir = null;
  if (!args.includes('--data-dir') && !args.includes('--no-archive')) {
    if (dataDir === 'temp') {
      ownedDataDir = fs.mkdtempSync(path.join(os.tmpdir(), tempPrefix));
      usedDataDir = ownedDataDir;
    } else if (dataDir) {
      usedDataDir = dataDir;
    }
    if (usedDataDir) defaults.push('--data-dir', usedDataDir);
  }
  if (ddsDomain !== null && !args.includes('--dds-domain') && !args.includes('--no-dds')) {
    defaults.push('--dds-domain', String(ddsDomain));
  }
  const fullArgs = ['serve', '--listen', listen, ...defaults, ...args];
  const proc = spawn(amsim, fullArgs, { stdio: ['ignore', 'pipe', stderr] });
  const entry = { proc, ownedDataDir };
  running.add(entry);
  let out = '';
  let err = '';
  proc.stdout.on('data', (d) => { out += d; });
  if (proc.stderr) {
    proc.stderr.on('data', (d) => {
      err += d;
      if (onStderr) onStderr(d);
    });
  }
  const exited = new Promise((resolve) => {
    proc.on('exit', (code, signal) => {
      running.delete(entry);
      if (ownedDataDir) fs.rmSync(ownedDataDir, { recursive: true, force: true });
      resolve({ code, signal });
    });
  });
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => {
      proc.kill('SIGKILL');
      reject(new Error(`amsim serve did not report its address within ${startTimeoutMs / 1000} s; stderr:\n${err}`));
    }, startTimeoutMs);
    const onData = () => {
      const m = /listening on (127\.0\.0\.1:(\d+))/.exec(out);
      if (!m) return;
      clearTimeout(timer);
      proc.stdout.off('data', onData);
      resolve({
        proc,
        port: Number(m[2]),
        address: m[1],
        base: `http://${m[1]}`,
        dataDir: usedDataDir,
        args: fullArgs,
        exited,
        stdout: () => out,
        stderr: () => err,
        output: () => out + err,
        // SIGTERM (or `signal`), then SIGKILL after graceMs; resolves to the exit code
        // (null when it had to be killed).
        async stop({ signal = 'SIGTERM', graceMs = 10000 } = {}) {
          if (proc.exitCode === null && proc.signalCode === null) {
            proc.kill(signal);
            const killer = setTimeout(() => proc.kill('SIGKILL'), graceMs);
            await exited;
            clearTimeout(killer);
          }
          return proc.exitCode;
        },
      });
    };
    proc.stdout.on('data', onData);
    proc.on('exit', (code, signal) => {
      clearTimeout(timer);
      reject(new Error(`amsim serve exited (${code ?? signal}) before listening; stderr:\n${err}`));
    });
  });
}
