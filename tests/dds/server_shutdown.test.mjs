// Deleting a session and shutting the server down stay bounded in time while a reliable
// reader is matched but no longer reads (SIGSTOPped `amsim dds-echo`): the server's writers
// then hold a growing list of unacknowledged samples, which once made the bridge's teardown
// hang for minutes (docs/dds.md, Shutdown).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { AMSIM, PROFILE, start, ddsEcho, api, waitFor } from './dds_harness.mjs';


test('DELETE and SIGTERM are bounded with a stalled reliable reader', async () => {
  const domain = 131;
  const sessions = 4;
  const server = start(AMSIM, ['serve', '--listen', '127.0.0.1:0', '--workers', '2', '--no-archive',
    '--dds-profile', PROFILE, '--dds-domain', String(domain)]);
  const echo = ddsEcho(domain, 'state');
  try {
    await waitFor(() => /listening on 127\.0\.0\.1:\d+/.test(server.stdout), 10000, 'the server');
    const base = `http://${server.stdout.match(/listening on (127\.0\.0\.1:\d+)/)[1]}`;
    await echo.waitStderr(/matched 1 writer/);

    // Real-time sessions at dt = 1e-4 s with every step published: 10 kHz each, long enough
    // to still be running when the server is told to stop.
    const ids = [];
    for (let k = 0; k < sessions; ++k) {
      const r = await api(base, 'POST', '/api/sessions', {
        scenario: { preset: 'paper', controller: { type: 'smc' }, dt: 1e-4, duration: 60 },
        mode: 'realtime', dds_hz: 0,
      });
      assert.equal(r.status, 201, JSON.stringify(r.body));
      ids.push(r.body.id);
    }
    await waitFor(() => echo.stdout.length > 0, 10000, 'dds-echo to receive samples');

    // The reader stops reading but stays matched: its lease (5 s in the loopback profile)
    // has not expired when the server is asked to delete a session and then to stop.
    echo.proc.kill('SIGSTOP');
    await new Promise((r) => setTimeout(r, 1500));

    const deleteStart = Date.now();
    const deleted = await api(base, 'DELETE', `/api/sessions/${ids[0]}`);
    const deleteMs = Date.now() - deleteStart;
    assert.ok(deleted.status === 200 || deleted.status === 204, `DELETE answered ${deleted.status}`);
    assert.ok(deleteMs < 1000, `DELETE took ${deleteMs} ms with a stalled reader (it never waits for DDS)`);

    const stopStart = Date.now();
    server.proc.kill('SIGTERM');
    const code = await server.wait(20000);
    const stopMs = Date.now() - stopStart;
    assert.equal(code, 0, `server exit: ${code}; stderr: ${server.stderr}`);
    // 1 s for the bridge's drain and acknowledgements, plus stopping the sessions and
    // deleting the participant on a loaded machine.
    console.log(`DELETE ${deleteMs} ms, shutdown ${stopMs} ms`);
    assert.ok(stopMs < 8000, `shutdown took ${stopMs} ms with a stalled reader`);
  } finally {
    if (echo.exitCode === null) {
      echo.proc.kill('SIGCONT');
      echo.proc.kill('SIGKILL');
    }
    await echo.exited;
    await server.stop();
  }
});
