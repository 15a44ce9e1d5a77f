// The opt-in real-time scheduling of `amsim serve --realtime-priority N`: the workers and
// I/O threads run under SCHED_FIFO (read back from /proc), the writers do not, a bad or
// refused priority is a clear error at start, and with the flag no session starves: fast
// sessions, a study and many real-time sessions all finish side by side while the API
// answers.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import fs from 'node:fs';
import { AMSIM, api, createSession, startServer, waitFor, waitForState } from './harness.mjs';

// The policy of each of a process's threads, by thread name (/proc/PID/task/TID/stat
// field 41: 0 SCHED_OTHER, 1 SCHED_FIFO, ...).
function threadPolicies(pid) {
  const out = [];
  for (const tid of fs.readdirSync(`/proc/${pid}/task`)) {
    try {
      const name = fs.readFileSync(`/proc/${pid}/task/${tid}/comm`, 'utf8').trim();
      const stat = fs.readFileSync(`/proc/${pid}/task/${tid}/stat`, 'utf8');
      // Fields after the parenthesised name, which may itself hold spaces.
      const fields = stat.slice(stat.lastIndexOf(')') + 2).split(' ');
      out.push({ name, policy: Number(fields[41 - 3]), priority: Number(fields[40 - 3]) });
    } catch {
      // the thread ended meanwhile
    }
  }
  return out;
}

// Whether this machine lets a process use SCHED_FIFO (root, CAP_SYS_NICE or RLIMIT_RTPRIO):
// `chrt` from util-linux tries it on a trivial command.
const fifoAllowed = spawnSync('chrt', ['-f', '10', 'true']).status === 0;

test('an out-of-range priority is refused at start, naming the flag', () => {
  const r = spawnSync(AMSIM, ['serve', '--listen', '127.0.0.1:0', '--no-dds', '--no-archive', '--realtime-priority', '100'],
    { encoding: 'utf8', timeout: 20000 });
  assert.notEqual(r.status, 0);
  assert.match(r.stderr, /--realtime-priority/);
});

test('a priority the system refuses is a clear error at start, not a silent normal run', { skip: spawnSync('setpriv', ['--help']).status !== 0 && 'setpriv (util-linux) missing' }, () => {
  // Without CAP_SYS_NICE (dropped from the bounding set, so the exec'd server lacks it)
  // and with RLIMIT_RTPRIO 0, the kernel refuses SCHED_FIFO even to root.
  const r = spawnSync('prlimit', ['--rtprio=0', 'setpriv', '--bounding-set', '-sys_nice', '--inh-caps', '-sys_nice',
    AMSIM, 'serve', '--listen', '127.0.0.1:0', '--no-dds', '--no-archive', '--realtime-priority', '10'],
    { encoding: 'utf8', timeout: 20000 });
  assert.equal(r.status, 2, `stdout: ${r.stdout} stderr: ${r.stderr}`);
  assert.match(r.stderr, /--realtime-priority 10: the system refuses SCHED_FIFO at priority 10/);
  assert.match(r.stderr, /CAP_SYS_NICE/);
  assert.doesNotMatch(r.stdout, /listening on/);
});

test('with --realtime-priority the workers and I/O threads are SCHED_FIFO and no session starves', { skip: !fifoAllowed && 'this machine refuses SCHED_FIFO (chrt -f 10 true failed)' }, async () => {
  const server = await startServer(['--realtime-priority', '10']);
  try {
    const stats = await api(server, 'GET', '/api/stats');
    assert.deepEqual(stats.body.scheduling, { policy: 'fifo', priority: 10, spin_us: 50, wake_hold_us: 100 });
    const threads = threadPolicies(server.proc.pid);
    const workers = threads.filter((t) => t.name.startsWith('amsim-sim-'));
    const io = threads.filter((t) => t.name.startsWith('amsim-io-'));
    assert.equal(workers.length, 2, JSON.stringify(threads));
    assert.ok(io.length >= 1, JSON.stringify(threads));
    // Idle workers wait under SCHED_FIFO, so that a due batch preempts whatever runs.
    for (const t of [...workers, ...io]) assert.deepEqual([t.name, t.policy, t.priority], [t.name, 1, 10]);
    // Everything else (the main thread, the archive writer, the handlers) keeps the normal policy.
    for (const t of threads.filter((x) => !x.name.startsWith('amsim-sim-') && !x.name.startsWith('amsim-io-')))
      assert.equal(t.policy, 0, `${t.name} should be SCHED_OTHER`);

    // Enough work to keep both workers busy for seconds: fast sessions (run under the
    // normal policy), a study (background slices) and twenty real-time sessions.
    const fast = [];
    for (let i = 0; i < 4; i++)
      fast.push(await createSession(server, { scenario: { preset: 'paper', duration: 2.0, controller: { type: 'anftsmc' } }, mode: 'fast' }));
    const study = await api(server, 'POST', '/api/studies',
      { base: { preset: 'paper', duration: 0.5 }, controllers: ['smc', 'nftsmc'], samples: 3, seed: 1 });
    assert.equal(study.status, 201, JSON.stringify(study.body));
    const realtime = [];
    for (let i = 0; i < 20; i++)
      realtime.push(await createSession(server, { scenario: { preset: 'paper', duration: 1.5, dt: 0.001, controller: { type: 'smc' } }, rate: 1 }));

    // While they all run, the API (SCHED_OTHER handlers) keeps answering.
    for (let i = 0; i < 5; i++) assert.equal((await api(server, 'GET', '/api/health')).status, 200);

    for (const s of [...realtime, ...fast]) {
      const done = await waitForState(server, s.id, ['finished', 'failed', 'diverged', 'stopped'], 90000);
      assert.equal(done.state, 'finished', `${s.id}: ${JSON.stringify(done.error ?? done.reason)}`);
      assert.equal(done.steps, done.total_steps);
    }
    const ended = await waitFor(async () => {
      const r = await api(server, 'GET', `/api/studies/${study.body.id}`);
      return ['finished', 'failed', 'cancelled'].includes(r.body.state) ? r.body : null;
    }, 90000, 'the study to end');
    assert.equal(ended.state, 'finished');
    assert.equal(await server.stop(), 0);
  } finally {
    await server.stop();
  }
});
