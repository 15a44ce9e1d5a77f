// Studies on the server (docs/api.md, Studies) against a real `amsim serve`: the lifecycle
// with progress events on /api/ws, results equal to `amsim study`'s files byte for byte,
// bad specs naming their field, cancel, delete, a session of one run, a restart on the
// same data dir, and a real-time session's lateness while a study runs.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { AMSIM, api, openSocket, startServer, tempDataDir, waitFor, waitForState } from './harness.mjs';

// 2 controllers x 2 grid points x 2 draws = 8 short runs.
const SPEC = {
  base: { preset: 'paper', duration: 0.3 },
  controllers: ['anftsmc', 'smc'],
  grid: { 'uncertainty.M_scale': [0.8, 1.0] },
  random: { 'initial.xi[2]': { dist: 'uniform', low: -0.05, high: 0.05 } },
  samples: 2,
  seed: 3,
};

// `amsim study` on the same spec: its results.csv and summary.json.
function cliStudy(spec) {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'amsim-study-cli-'));
  try {
    const file = path.join(dir, 'spec.json');
    fs.writeFileSync(file, JSON.stringify(spec));
    const r = spawnSync(AMSIM, ['study', file, '--out', path.join(dir, 'out'), '--jobs', '1'], { encoding: 'utf8', timeout: 120000 });
    assert.equal(r.status, 0, r.stderr);
    return {
      csv: fs.readFileSync(path.join(dir, 'out', 'results.csv'), 'utf8'),
      summary: JSON.parse(fs.readFileSync(path.join(dir, 'out', 'summary.json'), 'utf8')),
    };
  } finally {
    fs.rmSync(dir, { recursive: true, force: true });
  }
}

async function createStudy(server, spec) {
  const r = await api(server, 'POST', '/api/studies', spec);
  assert.equal(r.status, 201, JSON.stringify(r.body));
  return r.body;
}

async function waitForStudy(server, id, state, timeoutMs = 40000) {
  return waitFor(async () => {
    const r = await api(server, 'GET', `/api/studies/${id}`);
    return r.body.state === state ? r.body : null;
  }, timeoutMs, `study ${id} to be ${state}`);
}

async function csvOf(server, id) {
  const res = await fetch(`${server.base}/api/studies/${id}/results?format=csv`);
  assert.equal(res.status, 200);
  return { text: await res.text(), headers: res.headers };
}

test('a study runs to the end, reports progress on /api/ws and gives the CLI\'s results', async () => {
  const server = await startServer();
  try {
    const ws = await openSocket(server, '/api/ws');
    const sub = await ws.request('study_subscribe', { study: '*' });
    assert.deepEqual(sub.result, { study: '*', subscribed: true });

    const study = await createStudy(server, SPEC);
    assert.equal(study.state, 'running');
    assert.equal(study.runs_total, 8);
    assert.deepEqual(study.controllers, ['anftsmc', 'smc']);
    assert.deepEqual(study.parameters, ['uncertainty.M_scale', 'initial.xi[2]']);
    assert.deepEqual(study.grid, [{ path: 'uncertainty.M_scale', values: [0.8, 1.0] }]);
    assert.equal(study.random[0].path, 'initial.xi[2]');
    assert.equal(study.random[0].dist, 'uniform');
    assert.equal(study.samples, 2);
    assert.match(study.spec_hash, /^[0-9a-f]{16}$/);
    assert.equal(study.spec.seed, 3);

    const last = await ws.next((m) => m.type === 'study' && m.study === study.id && m.state === 'finished', 40000);
    assert.equal(last.runs_done, 8);
    assert.equal(last.runs_total, 8);
    assert.equal(last.runs_failed, 0);
    for (const k of ['rate', 'eta']) assert.ok(k in last);
    const events = ws.messages.filter((m) => m.type === 'study' && m.study === study.id);
    assert.ok(events.every((e) => e.state === 'running'), 'only the last event has the final state');

    const done = await waitForStudy(server, study.id, 'finished');
    assert.equal(done.runs_done, 8);
    assert.equal(typeof done.finished, 'number');

    const cli = cliStudy(SPEC);
    const csv = await csvOf(server, study.id);
    assert.equal(csv.text, cli.csv, 'the server\'s results.csv is the CLI\'s, byte for byte');
    assert.match(csv.headers.get('content-type'), /^text\/csv/);
    assert.equal(csv.headers.get('content-disposition'), `attachment; filename="study-${study.id}.csv"`);
    assert.deepEqual(done.summary, cli.summary);

    const json = await api(server, 'GET', `/api/studies/${study.id}/results`);
    assert.equal(json.status, 200);
    assert.equal(json.body.spec_hash, study.spec_hash);
    const lines = cli.csv.trim().split('\n');
    assert.deepEqual(json.body.columns, lines[0].split(','), 'the header row is the first line');
    assert.equal(json.body.rows.length, 8);
    const col = (name) => json.body.columns.indexOf(name);
    json.body.rows.forEach((row, i) => {
      assert.equal(row[col('index')], i);
      assert.equal(typeof row[col('controller')], 'string');
      assert.equal(row[col('status')], 'finished');
      assert.equal(row[col('rms.q2')], Number(lines[1 + i].split(',')[col('rms.q2')]));
    });

    const list = await api(server, 'GET', '/api/studies');
    assert.equal(list.body.studies[0].id, study.id);
    assert.deepEqual(Object.keys(list.body.studies[0]).sort(),
      ['controllers', 'created', 'id', 'parameters', 'runs_done', 'runs_total', 'spec_hash', 'state']);

    const stats = await api(server, 'GET', '/api/stats');
    assert.ok(stats.body.studies.runs_done >= 8);
    const metrics = await (await fetch(`${server.base}/metrics`)).text();
    assert.match(metrics, /amsim_study_runs_total \d+/);

    // The same over /api/ws.
    const got = await ws.request('study_get', { study: study.id });
    assert.equal(got.result.state, 'finished');
    const listed = await ws.request('study_list');
    assert.ok(listed.result.studies.some((s) => s.id === study.id));
    const again = await ws.request('study_cancel', { study: study.id });
    assert.equal(again.type, 'error');
    assert.equal(again.error.code, 'not_running');
    await ws.close();
  } finally {
    await server.stop();
  }
});

test('a convergence study\'s rows (dt, dt/2, dt/4 sliced on the workers) equal the CLI\'s', async () => {
  const server = await startServer(['--no-archive']);
  try {
    const spec = { base: { preset: 'paper', duration: 0.2 }, controllers: ['anftsmc'], grid: { 'initial.xi[2]': [0, 0.05] }, convergence: true };
    const study = await createStudy(server, spec);
    await waitForStudy(server, study.id, 'finished');
    assert.equal((await csvOf(server, study.id)).text, cliStudy(spec).csv);
  } finally {
    await server.stop();
  }
});

test('bad specs are refused with the field\'s path', async () => {
  const server = await startServer(['--no-archive', '--max-study-runs', '50']);
  try {
    const cases = [
      [{ grid: { 'no.such.field': [1] } }, 'grid.no.such.field'],
      [{ grid: { 'initial.xi[9]': [0] } }, 'grid.initial.xi[9]'],
      [{ grid: { 'initial.xi[2]': [] } }, 'grid.initial.xi[2]'],
      [{ samples: 0 }, 'samples'],
      [{ base: 'scenario.json' }, 'base'],
    ];
    for (const [spec, field] of cases) {
      const r = await api(server, 'POST', '/api/studies', spec);
      assert.equal(r.status, 400, JSON.stringify(spec));
      assert.equal(r.body.error.path, field, JSON.stringify(r.body));
      assert.ok(r.body.error.message.length > 0);
    }
    const big = await api(server, 'POST', '/api/studies', { base: { preset: 'paper', duration: 0.1 }, samples: 51 });
    assert.equal(big.status, 429);
    assert.equal(big.body.error.code, 'limit_reached');
    assert.equal(big.body.error.path, 'samples');
    const unknown = await api(server, 'GET', '/api/studies/nope');
    assert.equal(unknown.status, 404);
    assert.equal(unknown.body.error.code, 'not_found');
    const ws = await openSocket(server, '/api/ws');
    const bad = await ws.request('study_start', { spec: { samples: 0 } });
    assert.equal(bad.type, 'error');
    assert.equal(bad.error.path, 'samples');
    await ws.close();
  } finally {
    await server.stop();
  }
});

test('cancel keeps the finished rows; delete forgets the study and tells subscribers', async () => {
  const server = await startServer();
  try {
    const ws = await openSocket(server, '/api/ws');
    const study = await createStudy(server, { base: { preset: 'paper', duration: 0.5 }, samples: 40, random: { 'initial.xi[2]': { dist: 'uniform', low: -0.05, high: 0.05 } } });
    await ws.request('study_subscribe', { study: study.id });
    await waitFor(async () => (await api(server, 'GET', `/api/studies/${study.id}`)).body.runs_done >= 1, 30000, 'a first row');
    const cancelled = await api(server, 'POST', `/api/studies/${study.id}/cancel`);
    assert.equal(cancelled.status, 200);
    assert.equal(cancelled.body.state, 'cancelled');
    assert.ok(cancelled.body.runs_done >= 1 && cancelled.body.runs_done < 40);
    const final = await ws.next((m) => m.type === 'study' && m.study === study.id && m.state === 'cancelled');
    assert.equal(final.runs_done, cancelled.body.runs_done);
    const twice = await api(server, 'POST', `/api/studies/${study.id}/cancel`);
    assert.equal(twice.status, 409);
    assert.equal(twice.body.error.code, 'not_running');
    await new Promise((r) => setTimeout(r, 300));
    const kept = await api(server, 'GET', `/api/studies/${study.id}/results`);
    assert.equal(kept.body.rows.length, cancelled.body.runs_done, 'no rows after the cancel');

    const del = await fetch(`${server.base}/api/studies/${study.id}`, { method: 'DELETE' });
    assert.equal(del.status, 204);
    await ws.next((m) => m.type === 'study_deleted' && m.study === study.id);
    assert.equal((await api(server, 'GET', `/api/studies/${study.id}`)).status, 404);
    assert.ok(!(await api(server, 'GET', '/api/studies')).body.studies.some((s) => s.id === study.id));
    assert.equal((await fetch(`${server.base}/api/studies/${study.id}`, { method: 'DELETE' })).status, 404);
    await ws.close();
  } finally {
    await server.stop();
  }
});

test('a session of run i has run i\'s scenario: its fast-mode metrics are row i\'s', async () => {
  const server = await startServer(['--no-archive']);
  try {
    const study = await createStudy(server, SPEC);
    await waitForStudy(server, study.id, 'finished');
    const results = (await api(server, 'GET', `/api/studies/${study.id}/results`)).body;
    const i = 5;
    const r = await api(server, 'POST', `/api/studies/${study.id}/runs/${i}/session`, { mode: 'fast' });
    assert.equal(r.status, 201, JSON.stringify(r.body));
    assert.deepEqual(r.body.study, { id: study.id, run: i });
    assert.equal(r.body.mode, 'fast');
    const session = await waitForState(server, r.body.id, 'finished', 20000);
    const row = results.rows[i];
    for (const name of ['x', 'z', 'q2']) {
      assert.equal(session.metrics.rms[name], row[results.columns.indexOf(`rms.${name}`)], `rms.${name}`);
    }
    const realtime = await api(server, 'POST', `/api/studies/${study.id}/runs/0/session`);
    assert.equal(realtime.status, 201);
    assert.equal(realtime.body.mode, 'realtime');
    const out = await api(server, 'POST', `/api/studies/${study.id}/runs/8/session`, {});
    assert.equal(out.status, 400);
    assert.equal(out.body.error.path, 'run');
    assert.equal((await api(server, 'POST', '/api/studies/nope/runs/0/session', {})).status, 404);
  } finally {
    await server.stop();
  }
});

test('after a restart on the same data dir the study is listed and its results served; a running one resumes', async () => {
  const dir = tempDataDir();
  try {
    let server = await startServer(['--data-dir', dir]);
    const finished = await createStudy(server, SPEC);
    await waitForStudy(server, finished.id, 'finished');
    const before = (await csvOf(server, finished.id)).text;
    // A longer one, stopped by the shutdown while running.
    const longSpec = { base: { preset: 'paper', duration: 0.5 }, samples: 30, random: { 'initial.xi[2]': { dist: 'uniform', low: -0.05, high: 0.05 } } };
    const running = await createStudy(server, longSpec);
    await waitFor(async () => (await api(server, 'GET', `/api/studies/${running.id}`)).body.runs_done >= 1, 30000, 'a first row');
    assert.equal(await server.stop(), 0);

    server = await startServer(['--data-dir', dir]);
    try {
      const list = (await api(server, 'GET', '/api/studies')).body.studies;
      assert.deepEqual(list.map((s) => s.id), [running.id, finished.id]);
      assert.equal((await csvOf(server, finished.id)).text, before);
      const resumed = await waitForStudy(server, running.id, 'finished', 60000);
      assert.equal(resumed.runs_done, 30);
      const computedHere = (await api(server, 'GET', '/api/stats')).body.studies.runs_done;
      assert.ok(computedHere < 30, `only the missing runs were computed (${computedHere})`);
      assert.equal((await csvOf(server, running.id)).text, cliStudy(longSpec).csv);
    } finally {
      await server.stop();
    }
  } finally {
    fs.rmSync(dir, { recursive: true, force: true });
  }
});

test('a real-time session stays on time while a study runs', async () => {
  const server = await startServer(['--no-archive']);
  try {
    // Enough runs to outlast the session (a run of 1 s takes a few ms).
    const ws = await openSocket(server, '/api/ws');
    await ws.request('study_subscribe', { study: '*' });
    const study = await createStudy(server, { base: { preset: 'paper', duration: 1.0 }, samples: 5000, random: { 'initial.xi[2]': { dist: 'uniform', low: -0.05, high: 0.05 } } });
    const started = performance.now();
    const rt = await api(server, 'POST', '/api/sessions', { scenario: { preset: 'paper', duration: 2.0 }, mode: 'realtime' });
    assert.equal(rt.status, 201);
    const session = await waitForState(server, rt.body.id, 'finished', 20000);
    const during = (await api(server, 'GET', `/api/studies/${study.id}`)).body;
    assert.ok(during.runs_done > 0, 'the study made progress meanwhile');
    assert.equal(during.state, 'running', 'the study outlasted the session');
    assert.ok(session.lateness.p99 < 0.02, `p99 lateness ${session.lateness.p99} s`);
    // Progress events: throttled to at most 4 a second, but they come.
    const elapsed = (performance.now() - started) / 1000;
    const events = ws.messages.filter((m) => m.type === 'study' && m.study === study.id);
    assert.ok(events.length >= 2, `${events.length} progress events`);
    assert.ok(events.length <= Math.ceil(elapsed * 4) + 2, `${events.length} events in ${elapsed} s`);
    assert.ok(events.at(-1).runs_done > events[0].runs_done);
    await ws.close();
  } finally {
    await server.stop();
  }
});

test('--max-studies evicts the oldest ended study from memory; it stays listed and readable from the archive', async () => {
  const server = await startServer(['--max-studies', '1']);
  try {
    const first = await createStudy(server, SPEC);
    await waitForStudy(server, first.id, 'finished');
    const before = (await csvOf(server, first.id)).text;
    const second = await createStudy(server, { ...SPEC, seed: 4 });
    await waitForStudy(server, second.id, 'finished');
    const list = (await api(server, 'GET', '/api/studies')).body.studies;
    assert.deepEqual(list.map((s) => s.id), [second.id, first.id]);
    assert.equal(list[1].runs_done, 8);
    assert.equal((await csvOf(server, first.id)).text, before);
    assert.equal((await api(server, 'GET', `/api/studies/${first.id}`)).body.state, 'finished');
  } finally {
    await server.stop();
  }
});
