// A fast-mode session gives bit-identical metrics to `amsim run --json` on the same scenario.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { startServer, createSession, waitForState, AMSIM } from './harness.mjs';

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
