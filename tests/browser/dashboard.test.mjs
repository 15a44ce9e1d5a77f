// The dashboard in Debian's chromium against a real `amsim serve` on an ephemeral port:
// start a session from the form, watch the plots update, tune a gain live (and get a
// rejected value's error), open /?session=<id> directly, export CSV and JSON, compare the
// three controllers, survive a server restart, and read back an archived run after a
// restart that kept the data dir (and replay it). Screenshots go to the artifact folder.

import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { spawn } from 'node:child_process';
import { once } from 'node:events';
import { closeBrowserAndServer, amsimBinary, artifactDir, getJson, launchBrowser, openPage as openTab, startServer, watchConsole } from './harness.mjs';

let server;
let browser;
let sessionId;
const artifacts = artifactDir();
const shot = (page, name) => page.screenshot({ path: path.join(artifacts, `${name}.png`) });


before(async () => {
  server = await startServer();
  browser = await launchBrowser();
});

after(() => closeBrowserAndServer(browser, server));

const openPage = (t) => openTab(browser, t);

test('starts a session from the form and the plots scroll', async (t) => {
  const { page, consoleWatch } = await openPage(t);
  await page.goto(`${server.base}/`);
  await page.waitForSelector('#start-session');
  // Every gain of the chosen controller is offered with its symbol and default.
  const controllers = await getJson(`${server.base}/api/controllers`);
  const table = (controllers.controllers ?? controllers).find((c) => c.type === 'anftsmc');
  await page.selectOption('select[name=controller]', 'anftsmc');
  for (const gain of table.gains) {
    assert.equal(await page.locator(`input[name="gain-${gain.name}"]`).count(), 1, `input for gain ${gain.name}`);
  }
  await page.selectOption('select[name=mode]', 'realtime');
  await page.fill('input[name=rate]', '1');
  await page.fill('input[name=duration]', '60');
  await page.fill('input[name=stream_hz]', '30');
  await shot(page, 'sessions-form');
  await page.click('#start-session');
  await page.waitForURL(/\?session=/);
  sessionId = new URL(page.url()).searchParams.get('session');
  assert.ok(sessionId);

  await page.waitForFunction(() => window.amsimLive && window.amsimLive.ring.length > 15 && window.amsimLive.plots.panels[0].chart.data[0].length > 15, null, { timeout: 10000 });
  const first = await page.evaluate(() => window.amsimLive.plots.panels[0].chart.data[0].at(-1));
  // The x chart's newest time moves on by half a second of sim time (real time, rate 1);
  // generous limit because the machine may be busy.
  await page.waitForFunction((t0) => window.amsimLive.plots.panels[0].chart.data[0].at(-1) > t0 + 0.5, first, { timeout: 10000 });
  const later = await page.evaluate(() => {
    const panels = window.amsimLive.plots.panels;
    return { t: panels[0].chart.data[0].at(-1), points: panels[0].chart.data[1].length, titles: panels.map((p) => p.definition.id) };
  });
  assert.ok(later.points > 15);
  assert.deepEqual(later.titles.slice(0, 8), ['coord-x', 'coord-y', 'coord-z', 'coord-phi', 'coord-theta', 'coord-psi', 'coord-q1', 'coord-q2']);
  await page.waitForFunction(() => document.querySelector('#metrics table'), null, { timeout: 10000 });
  assert.match(await page.textContent('#connection'), /stream: live/);
  assert.match(await page.textContent('#convergence-status'), /Real-time session: its metrics were not checked for convergence/);
  assert.equal(await page.locator('#scene canvas').count(), 1, '3D view canvas');
  await shot(page, 'live-view');
  assert.deepEqual(consoleWatch.problems, []);
  await page.close();
});

test('starts an external-controller session from the form; the live view says where to connect; amsim controller drives it', async (t) => {
  const { page, consoleWatch } = await openPage(t);
  await page.goto(`${server.base}/`);
  await page.waitForSelector('#start-session');
  await page.selectOption('select[name=controller]', 'external');
  await page.waitForSelector('#external-settings');
  assert.equal(await page.locator('input[name^="gain-"]').count(), 0, 'an external law has no gains here');
  await page.selectOption('select[name="external.sync"]', 'lockstep');
  await page.fill('input[name="external.timeout"]', '20');
  await page.check('input[name="observer.enabled"]');
  await page.selectOption('select[name=mode]', 'fast');
  await page.fill('input[name=duration]', '0.2');
  await page.click('#start-session');
  await page.waitForURL(/\?session=/);
  const id = new URL(page.url()).searchParams.get('session');
  const session = await getJson(`${server.base}/api/sessions/${id}`);
  assert.equal(session.controller, 'external');
  assert.deepEqual(session.scenario.controller.external, { transport: 'websocket', sync: 'lockstep', timeout: 20, on_timeout: 'stop' });
  assert.equal(session.scenario.controller.observer.enabled, true);
  // Until a controller connects, the live view says where it connects.
  await page.waitForSelector('#controller-hint:not([hidden])', { timeout: 10000 });
  const hint = await page.textContent('#controller-hint');
  assert.ok(hint.includes(`/api/sessions/${id}/control`), hint);
  assert.match(await page.textContent('#controller-link'), /waiting for a controller/);
  const controller = spawn(amsimBinary(), ['controller', '--transport', 'websocket', '--session', id, '--law', 'smc', '--server', server.base], { stdio: 'ignore' });
  const timer = setTimeout(() => controller.kill('SIGKILL'), 60000);
  const [code] = await once(controller, 'exit');
  clearTimeout(timer);
  assert.equal(code, 0, 'amsim controller exits 0 when its session ends');
  await page.waitForFunction(() => document.querySelector('#session-state')?.dataset.state === 'finished', null, { timeout: 15000 });
  await page.waitForSelector('#controller-hint[hidden]', { state: 'attached', timeout: 10000 });
  assert.deepEqual(consoleWatch.problems, []);
});

test('changes a gain live, sees when it applied, and sees a rejected value', async (t) => {
  const { page, consoleWatch } = await openPage(t);
  // Opening the live view directly by its address.
  await page.goto(`${server.base}/?session=${sessionId}`);
  await page.waitForFunction(() => window.amsimLive && window.amsimLive.ring.length > 5, null, { timeout: 10000 });
  await page.waitForSelector('#apply-gains');

  await page.fill('input[name="gain-k"]', '42');
  await page.click('#apply-gains');
  await page.waitForFunction(() => /applied at t = [0-9.]+ s/.test(document.querySelector('#gains-result').textContent), null, { timeout: 5000 });
  const appliedText = await page.textContent('#gains-result');
  const appliedT = Number(/t = ([0-9.]+) s/.exec(appliedText)[1]);
  const session = await getJson(`${server.base}/api/sessions/${sessionId}`);
  const k = Array.isArray(session.gains.k) ? session.gains.k : [session.gains.k];
  assert.ok(k.every((v) => v === 42), `server gains.k = ${JSON.stringify(session.gains.k)}`);
  const commands = await getJson(`${server.base}/api/sessions/${sessionId}/commands`);
  const gainCommand = (commands.commands ?? commands).filter((c) => c.kind === 'gains').at(-1);
  assert.ok(Math.abs(gainCommand.t - appliedT) < 1e-3, `page says ${appliedT}, command log says ${gainCommand.t}`);
  const markers = await page.evaluate(() => window.amsimLive.plots.markers.map((m) => m.label));
  assert.ok(markers.includes('gains'), `plot markers ${markers}`);

  consoleWatch.allowStatus(400);
  await page.fill('input[name="gain-k"]', '-5');
  await page.click('#apply-gains');
  await page.waitForFunction(() => /rejected/.test(document.querySelector('#gains-result').textContent), null, { timeout: 5000 });
  const rejected = await page.textContent('#gains-result');
  assert.match(rejected, /gains\.k/, rejected);
  assert.ok(await page.locator('input[name="gain-k"].invalid').count() === 1, 'the rejected input is marked');
  await shot(page, 'gain-rejected');
  assert.deepEqual(consoleWatch.problems, []);
  await page.close();
});

test('replaces the disturbance live and shows a rejected one', async (t) => {
  const { page, consoleWatch } = await openPage(t);
  await page.goto(`${server.base}/?session=${sessionId}`);
  await page.waitForSelector('#apply-disturbance');
  await page.fill('textarea[name=disturbance]', '[{"type": "constant", "amplitude": [0.5, 0, 0, 0, 0, 0, 0, 0]}]');
  await page.click('#apply-disturbance');
  await page.waitForFunction(() => /applied at t = [0-9.]+ s/.test(document.querySelector('#disturbance-result').textContent), null, { timeout: 5000 });
  const session = await getJson(`${server.base}/api/sessions/${sessionId}`);
  assert.equal(session.disturbance.length, 1);
  assert.equal(session.disturbance[0].type, 'constant');
  const markers = await page.evaluate(() => window.amsimLive.plots.markers.map((m) => m.label));
  assert.ok(markers.includes('disturbance'), `plot markers ${markers}`);

  consoleWatch.allowStatus(400);
  await page.fill('textarea[name=disturbance]', '[{"type": "constant", "amplitude": [1, 2]}]');
  await page.click('#apply-disturbance');
  await page.waitForFunction(() => /rejected/.test(document.querySelector('#disturbance-result').textContent), null, { timeout: 5000 });
  assert.match(await page.textContent('#disturbance-result'), /disturbance\.0\.amplitude/);
  assert.deepEqual(consoleWatch.problems, []);
  await page.close();
});

test('pauses, resumes, stops and deletes a session from the list', async (t) => {
  const created = await fetch(`${server.base}/api/sessions`, {
    method: 'POST',
    headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify({ scenario: { preset: 'paper', duration: 30, controller: { type: 'smc' } }, mode: 'realtime' }),
  });
  assert.equal(created.status, 201);
  const { id } = await created.json();
  const { page, consoleWatch } = await openPage(t);
  await page.goto(`${server.base}/`);
  const row = page.locator(`tr[data-session="${id}"]`);
  const stateIs = (state) => page.waitForFunction(([rowId, s]) => document.querySelector(`tr[data-session="${rowId}"] .state`)?.textContent === s, [id, state], { timeout: 5000 });
  await stateIs('running');
  assert.match(await row.textContent(), /smc/);
  for (const [action, state] of [['pause', 'paused'], ['resume', 'running'], ['stop', 'stopped']]) {
    await row.locator(`button[data-action=${action}]`).click();
    await stateIs(state);
    assert.equal((await getJson(`${server.base}/api/sessions/${id}`)).state, state);
  }
  await row.locator('button[data-action=delete]').click();
  await page.waitForFunction((rowId) => !document.querySelector(`tr[data-session="${rowId}"]`), id, { timeout: 5000 });
  assert.equal((await fetch(`${server.base}/api/sessions/${id}`)).status, 404);
  assert.equal(await page.textContent('#list-error'), '');
  assert.deepEqual(consoleWatch.problems, []);
  await page.close();
});

test('exports the samples as CSV and the summary as JSON', async (t) => {
  const { page, consoleWatch } = await openPage(t);
  await page.goto(`${server.base}/?session=${sessionId}`);
  await page.waitForSelector('#export-csv');
  const [csvDownload] = await Promise.all([page.waitForEvent('download'), page.click('#export-csv')]);
  const csvPath = path.join(artifacts, 'export.csv');
  await csvDownload.saveAs(csvPath);
  const lines = fs.readFileSync(csvPath, 'utf8').trim().split('\n');
  assert.match(lines[0], /^t\b|,/, 'header row');
  assert.ok(lines.length > 10, `${lines.length} CSV lines`);
  assert.equal(lines[1].split(',').length, lines[0].split(',').length);

  const [jsonDownload] = await Promise.all([page.waitForEvent('download'), page.click('#export-summary')]);
  const jsonPath = path.join(artifacts, 'summary.json');
  await jsonDownload.saveAs(jsonPath);
  const summary = JSON.parse(fs.readFileSync(jsonPath, 'utf8'));
  assert.equal(String(summary.id), sessionId);
  assert.ok(summary.metrics && summary.metrics.rms, 'summary has metrics');
  assert.deepEqual(consoleWatch.problems, []);
  await page.close();
});

test('compares the three controllers on one scenario', async (t) => {
  const { page, consoleWatch } = await openPage(t);
  await page.goto(`${server.base}/?compare`);
  await page.waitForSelector('#run-compare');
  // Long enough for the chattering window (it starts at 1 s).
  await page.fill('input[name=duration]', '2');
  await page.click('#run-compare');
  await page.waitForSelector('#compare-plots[data-ready=true]', { timeout: 30000 });
  const rows = await page.$$eval('#compare-table tbody tr', (trs) => trs.map((tr) => tr.textContent));
  for (const law of ['anftsmc', 'nftsmc', 'smc']) {
    assert.ok(rows.some((r) => r.includes(`RMS error: ${law}`)), `RMS row for ${law}`);
    assert.ok(rows.some((r) => r.includes(`chattering: ${law}`)), `chattering row for ${law}`);
  }
  assert.equal(await page.locator('#compare-plots .plot').count(), 8);
  const ids = new URL(page.url()).searchParams.get('compare').split(',');
  assert.equal(ids.length, 3);
  // The table shows the server's own numbers.
  const first = await getJson(`${server.base}/api/sessions/${ids[0]}`);
  assert.equal(first.state, 'finished');
  const table = await page.$$eval('#compare-table tbody tr', (trs) => trs.map((tr) => [...tr.querySelectorAll('td')].map((td) => parseFloat(td.textContent))));
  const close = (shown, exact) => Math.abs(shown - exact) <= 1e-3 * Math.abs(exact) + 1e-12;
  assert.ok(close(table[0][0], first.metrics.rms.x), `RMS x shown ${table[0][0]}, server ${first.metrics.rms.x}`);
  assert.ok(close(table[3][0], first.metrics.chattering.x), `chattering x shown ${table[3][0]}, server ${first.metrics.chattering.x}`);
  await shot(page, 'compare');

  // Convergence on the screen: each law's run was checked at dt/2 and dt/4 beside it; an
  // RMS cell is greyed with its ± margin exactly when the server's check says it is not
  // converged (at dt = 1e-4 s some of ANFTSMC+NDO's are not, most baselines' are).
  const sessions = await Promise.all(ids.map((id) => getJson(`${server.base}/api/sessions/${id}`)));
  const cells = await page.$$eval('#compare-table td[data-metric=rms]', (tds) => tds.map((td) => ({
    controller: td.dataset.controller, coordinate: td.dataset.coordinate, text: td.textContent,
    unconverged: td.classList.contains('unconverged'), title: td.title })));
  assert.equal(cells.length, 24);
  let marked = 0;
  for (const cell of cells) {
    const s = sessions.find((x) => x.controller === cell.controller);
    const entry = s.convergence.rms[cell.coordinate];
    assert.equal(cell.unconverged, entry.converged === false, `${cell.controller} ${cell.coordinate}: ${cell.text}`);
    assert.equal(cell.text.includes('±'), entry.converged === false, cell.text);
    if (cell.unconverged) {
      marked += 1;
      assert.match(cell.title, /not converged to 1%: by the convergence check/);
    }
  }
  assert.ok(marked > 0, 'an unconverged metric is marked');
  assert.ok(marked < cells.length, 'a converged metric is not');
  assert.match(await page.textContent('#compare-convergence'), /Convergence checked at dt\/2 and dt\/4 beside each run/);
  // The line under the table counts each run's unconverged values as the server's check does.
  const countBad = (s) => ['rms', 'max_abs', 'final', 'peak_u', 'integral_u_sq']
    .reduce((n, m) => n + Object.values(s.convergence[m]).filter((e) => e.converged === false).length, 0);
  for (const s of sessions) {
    assert.match(await page.textContent('#compare-convergence'), new RegExp(`${s.controller} ${countBad(s)} of 40`));
  }

  // The session view of one of these fast runs marks its metrics the same way.
  const anftsmc = sessions.find((s) => s.controller === 'anftsmc');
  await page.goto(`${server.base}/?session=${anftsmc.id}`);
  await page.waitForSelector('#convergence-status[data-state=checked]', { timeout: 10000 });
  await page.waitForSelector('#metrics table');
  const rmsRow = await page.$$eval('#metrics tbody tr', (trs) => {
    const tr = trs.find((r) => r.querySelector('th').textContent === 'RMS error');
    return [...tr.querySelectorAll('td')].map((td) => ({ text: td.textContent, unconverged: td.classList.contains('unconverged') }));
  });
  const coordinates = ['x', 'y', 'z', 'phi', 'theta', 'psi', 'q1', 'q2'];
  rmsRow.forEach((cell, k) => assert.equal(cell.unconverged, anftsmc.convergence.rms[coordinates[k]].converged === false, `${coordinates[k]}: ${cell.text}`));
  assert.ok(rmsRow.some((c) => c.unconverged));
  assert.match(await page.textContent('#convergence-status'), /not converged to 1%/);
  await shot(page, 'session-convergence');
  assert.deepEqual(consoleWatch.problems, []);
  await page.close();
});

test('says when the server goes away and recovers when it is back', async (t) => {
  // A session that runs until stopped, so it is live whatever the earlier tests took.
  const created = await fetch(`${server.base}/api/sessions`, {
    method: 'POST',
    headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify({ scenario: { preset: 'paper', duration: null }, mode: 'realtime' }),
  });
  assert.equal(created.status, 201);
  const { id } = await created.json();
  const list = await openPage(t);
  const live = await openPage(t);
  await list.page.goto(`${server.base}/`);
  await list.page.waitForFunction(() => /connected/.test(document.querySelector('#connection').textContent), null, { timeout: 15000 });
  await live.page.goto(`${server.base}/?session=${id}`);
  await live.page.waitForFunction(() => /stream: live/.test(document.querySelector('#connection').textContent), null, { timeout: 10000 });

  const address = server.address;
  await server.stop();
  // A poll caught mid-shutdown waits for its request timeout, so allow for it.
  await list.page.waitForFunction(() => /offline/.test(document.querySelector('#connection').textContent), null, { timeout: 15000 });
  await live.page.waitForFunction(() => /disconnected, retrying/.test(document.querySelector('#connection').textContent), null, { timeout: 15000 });
  await shot(live.page, 'stream-disconnected');

  server = await startServer({ listen: address });
  await list.page.waitForFunction(() => /server: connected/.test(document.querySelector('#connection').textContent), null, { timeout: 15000 });
  // A restarted server has forgotten the session: the page says so instead of spinning.
  // Within the reconnect backoff (at most 5 s) plus a request timeout (3 s), with room for a
  // request caught by the old server mid-shutdown.
  await live.page.waitForFunction(() => /no longer exists/.test(document.querySelector('#connection').textContent), null, { timeout: 30000 })
    .catch(async (e) => { throw new Error(`${e.message}; badge: ${await live.page.textContent('#connection')}; log: ${await live.page.textContent('#event-log')}`); });
  await shot(live.page, 'session-gone');

  // While the server was down the browser logged the refused connections; that is the
  // point of this test, anything else is not.
  const expected = /ERR_CONNECTION_REFUSED|Failed to fetch|WebSocket connection to .* failed|status of 404/;
  assert.deepEqual(list.consoleWatch.problems.filter((p) => !expected.test(p)), []);
  assert.deepEqual(live.consoleWatch.problems.filter((p) => !expected.test(p)), []);
  await list.page.close();
  await live.page.close();
});

test('a run kept in the archive reads back after a restart and replays', async (t) => {
  // Its own server on a data dir that outlives a restart (the shared server's archive is
  // fresh on every start, see the test above).
  const dataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'amsim-browser-kept-'));
  let own = await startServer({ dataDir });
  t.after(async () => {
    if (own) await own.stop();
    fs.rmSync(dataDir, { recursive: true, force: true });
  });
  const post = async (url, body) => {
    const response = await fetch(url, { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body) });
    assert.equal(response.status, 201, `POST ${url}: ${await response.clone().text()}`);
    return response.json();
  };
  // A short real-time run, so its replay visibly runs, and one that runs until the server dies.
  const finished = await post(`${own.base}/api/sessions`, { scenario: { preset: 'paper', duration: 1.5 }, mode: 'realtime', rate: 1 });
  const running = await post(`${own.base}/api/sessions`, { scenario: { preset: 'paper', duration: null }, mode: 'realtime' });
  const until = async (what, check, timeoutMs = 15000) => {
    const deadline = Date.now() + timeoutMs;
    for (;;) {
      const value = await check();
      if (value) return value;
      if (Date.now() > deadline) throw new Error(`timed out waiting for ${what}`);
      await new Promise((resolve) => setTimeout(resolve, 200));
    }
  };
  await until('the short run to finish and be archived whole', async () => {
    const d = await getJson(`${own.base}/api/sessions/${finished.id}`);
    return d.state === 'finished' && d.archive?.state === 'complete';
  });

  const live = await openPage(t);
  await live.page.goto(`${own.base}/?session=${running.id}`);
  await live.page.waitForFunction(() => /stream: live/.test(document.querySelector('#connection').textContent), null, { timeout: 10000 });

  // Killed, not stopped: the running session becomes an interrupted run in the archive.
  const address = own.address;
  const exited = new Promise((resolve) => own.child.once('exit', resolve));
  own.child.kill('SIGKILL');
  await exited;
  own = await startServer({ listen: address, dataDir });

  // The page that was streaming switches to the archived view instead of "no longer exists".
  await live.page.waitForFunction(() => document.querySelector('#session-state')?.textContent === 'interrupted' && window.amsimLive?.readOnly === true, null, { timeout: 30000 })
    .catch(async (e) => { throw new Error(`${e.message}; badge: ${await live.page.textContent('#connection')}; log: ${await live.page.textContent('#event-log')}`); });
  assert.equal(await live.page.isVisible('#archived-tag'), true);
  assert.match(await live.page.textContent('#read-only-note'), /archived run - read only; Replay to run it again/);
  await shot(live.page, 'archived-interrupted');
  await live.page.close();

  // The finished run opened directly: its samples fetched once, plotted, nothing streamed.
  const viewer = await openPage(t);
  const sockets = [];
  viewer.page.on('websocket', (socket) => sockets.push(socket.url()));
  await viewer.page.goto(`${own.base}/?session=${finished.id}`);
  await viewer.page.waitForFunction(() => window.amsimLive?.readOnly === true && window.amsimLive.ring.length > 0 && window.amsimLive.plots.panels[0].chart.data[0].length > 0, null, { timeout: 15000 });
  const description = await getJson(`${own.base}/api/sessions/${finished.id}`);
  assert.equal(description.archived, true);
  const archived = await getJson(`${own.base}/api/sessions/${finished.id}/samples?source=archive`);
  const shown = await viewer.page.evaluate(() => {
    const live = window.amsimLive;
    const chart = live.plots.panels[0].chart;
    return {
      rows: live.ring.length, first: live.ring.at(0, 0), last: live.ring.last(0), plottedLast: chart.data[0].at(-1),
      streaming: live.streaming(),
      trailPoints: live.vehicle ? live.vehicle.trailCount : null,
      tuningEnabled: [...document.querySelectorAll('#tuning input, #tuning textarea, #tuning button')].filter((n) => !n.disabled).length,
      controlsEnabled: [...document.querySelectorAll('button[data-action]')].filter((n) => !n.disabled).length,
    };
  });
  // A 1.5 s run at the archive's rate is under the page's point budget: every sample.
  assert.equal(shown.rows, archived.samples.length);
  assert.equal(shown.first, archived.samples[0].t);
  assert.equal(shown.last, archived.samples.at(-1).t);
  assert.equal(shown.plottedLast, shown.last, 'the whole run is on the chart');
  assert.equal(shown.streaming, false);
  // The 3D view traces the whole recorded path (when WebGL is there), not just its end.
  console.log(`3D trail points: ${shown.trailPoints}`);
  if (shown.trailPoints !== null) assert.ok(shown.trailPoints > 100, `3D trail of ${shown.trailPoints} points`);
  assert.deepEqual(sockets, [], 'no WebSocket for an archived run');
  assert.equal(shown.tuningEnabled, 0, 'tuning inputs disabled');
  assert.equal(shown.controlsEnabled, 0, 'pause/resume/stop disabled');
  assert.equal(await viewer.page.textContent('#session-state'), 'finished');
  assert.match(await viewer.page.textContent('#archive-status'), /archive complete · \d+ samples/);
  assert.match(await viewer.page.textContent('#read-only-note'), /archived run - read only/);
  assert.ok(await viewer.page.locator('#metrics table').count() === 1, 'metrics table');
  assert.equal(await viewer.page.getAttribute('#export-run', 'href'), `/api/sessions/${finished.id}/export`);
  assert.equal(await viewer.page.getAttribute('#export-mcap', 'href'), `/api/sessions/${finished.id}/export?format=mcap`);
  assert.match(await viewer.page.getAttribute('#export-csv', 'href'), /source=archive/);
  await shot(viewer.page, 'archived-finished');

  // Replay: a new session with this run's scenario, opened live; it runs and then ends.
  await viewer.page.click('#replay');
  await viewer.page.waitForURL((url) => url.searchParams.get('session') && url.searchParams.get('session') !== finished.id, { timeout: 10000 });
  const replayId = new URL(viewer.page.url()).searchParams.get('session');
  const replay = await getJson(`${own.base}/api/sessions/${replayId}`);
  assert.equal(replay.replay_of, finished.id);
  assert.equal(replay.archived, false);
  await viewer.page.waitForFunction(() => window.amsimLive && window.amsimLive.ring.length > 5, null, { timeout: 10000 });
  await viewer.page.waitForFunction(() => /session finished - read only/.test(document.querySelector('#read-only-note')?.textContent ?? ''), null, { timeout: 15000 });
  const replayed = await until('the replay to be archived whole', async () => {
    const d = await getJson(`${own.base}/api/sessions/${replayId}`);
    return d.archive?.state === 'complete' && d;
  });
  assert.equal(replayed.steps, description.steps);
  // Bit-identical: the replay's last archived sample is the original's.
  const replaySamples = await getJson(`${own.base}/api/sessions/${replayId}/samples?source=archive`);
  assert.deepEqual(replaySamples.samples.at(-1), archived.samples.at(-1));
  await shot(viewer.page, 'replay-finished');
  await viewer.page.close();

  // The list marks archived runs, offers replay, and deletes one.
  const list = await openPage(t);
  await list.page.goto(`${own.base}/`);
  const row = (id) => list.page.locator(`tr[data-session="${id}"]`);
  await list.page.waitForFunction((id) => document.querySelector(`tr[data-session="${id}"] .state`)?.textContent === 'interrupted', running.id, { timeout: 10000 });
  for (const id of [finished.id, running.id]) {
    assert.equal(await row(id).getAttribute('data-archived'), 'true');
    assert.equal(await row(id).locator('.tag').isVisible(), true, `archived badge of ${id}`);
    assert.equal(await row(id).locator('button[data-action=stop]').isDisabled(), true);
    assert.equal(await row(id).locator('button[data-action=replay]').isEnabled(), true);
  }
  assert.equal(await row(replayId).locator('.tag').isVisible(), false, 'the replay is live, not archived');
  assert.match(await row(replayId).locator('.replay-of').textContent(), new RegExp(`replay of ${finished.id}`));
  await shot(list.page, 'sessions-archived');
  await row(running.id).locator('button[data-action=delete]').click();
  await list.page.waitForFunction((id) => !document.querySelector(`tr[data-session="${id}"]`), running.id, { timeout: 5000 });
  assert.equal((await fetch(`${own.base}/api/sessions/${running.id}`)).status, 404);
  assert.equal(await list.page.textContent('#list-error'), '');
  await list.page.close();

  // The killed server's refused connections are this test's doing; nothing else may show.
  const expected = /ERR_CONNECTION_REFUSED|Failed to fetch|WebSocket connection to .* failed/;
  for (const watch of [live.consoleWatch, viewer.consoleWatch, list.consoleWatch]) assert.deepEqual(watch.problems.filter((p) => !expected.test(p)), []);
  const code = await own.stop();
  own = null;
  assert.equal(code, 0, 'the restarted server exits cleanly');
});
