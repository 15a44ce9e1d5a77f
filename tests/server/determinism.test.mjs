// A fast-mode session gives bit-identical metrics to `amsim run --json` on the same scenario,
// and with the convergence option the same convergence table as `amsim run --convergence`.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { startServer, createSession, waitForState, api, AMSIM } from './harness.mjs';

let server;
before(async () => { server = await startServer(); });
after(async () => { await server.stop(); });

for (const controller of ['anftsmc', 'nftsmc', 'smc']) {
  test(`fast session equals amsim run --json (${controller})`, async () => {
    const scenario = { preset: 'paper', controller: { type: controller }, duration: 0.5 };
    const file = path.join(fs.mkdtempSync(path.join(os.tmpdir(), 'amsim-det-')), 'scenario.json');
    fs.writeFileSync(file, JSON.stringify(scenario));
    const cli = JSON.parse(execFileSync(AMSIM, ['run', '--scenario', file, '--json'], { encoding: 'utf8' }));
    fs.rmSync(path.dirname(file), { recursive: true });

    const s = await createSession(server, { scenario, mode: 'fast' });
    const done = await waitForState(server, s.id, ['finished', 'diverged'], 30000);
    assert.equal(done.state, cli.status);
    assert.equal(done.steps, cli.steps);
    assert.equal(done.t, cli.t_end);
    for (const key of ['rms', 'max_abs', 'final', 'settling_time', 'chattering', 'peak_u', 'integral_u_sq']) {
      assert.deepEqual(done.metrics[key], cli[key], `${key} identical`);
    }
  });
}

test('a fast session with convergence reports the same table as amsim run --convergence', async () => {
  const scenario = { preset: 'paper', duration: 0.2 };
  const file = path.join(fs.mkdtempSync(path.join(os.tmpdir(), 'amsim-conv-')), 'scenario.json');
  fs.writeFileSync(file, JSON.stringify(scenario));
  const cli = JSON.parse(execFileSync(AMSIM, ['run', '--scenario', file, '--convergence', '--json'], { encoding: 'utf8' }));
  fs.rmSync(path.dirname(file), { recursive: true });

  const s = await createSession(server, { scenario, mode: 'fast', convergence: true });
  const done = await waitForState(server, s.id, ['finished'], 30000);
  assert.deepEqual(done.metrics.rms, cli.rms);
  let view = done;
  const deadline = Date.now() + 30000;
  while (view.convergence === null && Date.now() < deadline) {
    await new Promise((r) => setTimeout(r, 50));
    view = (await api(server, 'GET', `/api/sessions/${s.id}`)).body;
  }
  assert.deepEqual(view.convergence, cli.convergence);
  assert.equal(view.convergence.rms.q2.converged, false);  // the interactive step is too coarse for q2

  // Only for fast sessions, as a boolean.
  const realtime = await api(server, 'POST', '/api/sessions', { scenario, convergence: true });
  assert.equal(realtime.status, 400);
  assert.equal(realtime.body.error.path, 'convergence');
  const notBool = await api(server, 'POST', '/api/sessions', { scenario, mode: 'fast', convergence: 'yes' });
  assert.equal(notBool.status, 400);
  assert.equal(notBool.body.error.code, 'invalid_type');
});
