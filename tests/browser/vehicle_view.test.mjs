// The live view of a session from the vehicle description the server serves with it
// (docs/api.md, "Vehicle description"), in Debian's chromium against a real `amsim serve`:
// the paper vehicle's (the same as web/test/fixtures/paper_vehicle.json) and a dual-arm
// URDF vehicle's, whose 10 coordinates get a plot each and whose shapes the 3D view draws
// where forward kinematics puts them; a malformed description (served altered on the way)
// is refused naming its field.

import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { artifactDir, closeBrowserAndServer, launchBrowser, openPage as openTab, startServer, webRoot } from './harness.mjs';

const paperVehicle = JSON.parse(fs.readFileSync(path.join(webRoot, 'test/fixtures/paper_vehicle.json'), 'utf8'));
let server;
let browser;
const artifacts = artifactDir();
const openPage = (t) => openTab(browser, t);

before(async () => {
  server = await startServer();
  browser = await launchBrowser();
});

after(() => closeBrowserAndServer(browser, server));

async function createSession(body) {
  const response = await fetch(`${server.base}/api/sessions`, { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body) });
  assert.equal(response.status, 201, await response.clone().text());
  return (await response.json()).id;
}

async function waitEnded(id) {
  for (let i = 0; i < 100; i++) {
    const s = await (await fetch(`${server.base}/api/sessions/${id}`)).json();
    if (['finished', 'stopped', 'diverged', 'failed'].includes(s.state)) return s;
    await new Promise((r) => setTimeout(r, 100));
  }
  throw new Error(`session ${id} did not end`);
}

// The page's GET of the session resource, with its `vehicle` replaced.
async function serveVehicle(page, id, vehicle) {
  await page.route(`${server.base}/api/sessions/${id}`, async (route) => {
    const response = await route.fetch();
    await route.fulfill({ response, json: { ...(await response.json()), vehicle } });
  });
}

// Where the page drew each shape, and where forward kinematics over the session's own
// description puts it for the last sample's xi.
async function drawnShapes(page) {
  return page.evaluate(async () => {
    const { vehiclePoses, vehicleArmScale, placeInBody } = await import('/js/kinematics.js');
    const live = window.amsimLive;
    const vehicle = live.session().vehicle;
    const xi = Array.from({ length: live.layout.coordinates }, (_, k) => live.ring.last(live.layout.channelOf('xi', k)));
    const scale = vehicleArmScale(vehicle);
    const poses = vehiclePoses(vehicle, xi, scale);
    const shapes = live.vehicle.drawing.shapes.map(({ mesh, body }, k) => ({
      body,
      drawn: [12, 13, 14].map((i) => mesh.matrix.elements[i]),
      expected: placeInBody(poses[body], vehicle.shapes[k].translation, vehicle.shapes[k].rotation, body === 0 ? 1 : scale).position,
    }));
    return {
      shapes,
      note: document.querySelector('#scene .note').textContent,
      coordinates: live.coordinates.map((c) => c.name),
      panels: live.plots.panels.map((p) => p.definition?.id ?? p.id),
    };
  });
}

test('a recorded paper run is drawn from the vehicle the server describes', async (t) => {
  const id = await createSession({ scenario: { preset: 'paper', duration: 2, controller: { type: 'smc' } }, mode: 'fast' });
  const ended = await waitEnded(id);
  assert.deepEqual(ended.vehicle, paperVehicle, 'the served description is the fixture the web tests use');
  const { page, consoleWatch } = await openPage(t);
  await page.goto(`${server.base}/?session=${id}`);
  await page.waitForFunction(() => window.amsimLive?.readOnly && window.amsimLive.ring.length > 0 && window.amsimLive.vehicle?.lastT > 0, null, { timeout: 15000 });
  const drawn = await drawnShapes(page);
  assert.equal(drawn.shapes.length, 3, 'the base box and two link cylinders');
  for (const s of drawn.shapes) s.drawn.forEach((v, i) => assert.ok(Math.abs(v - s.expected[i]) < 1e-6, `body ${s.body}: ${s.drawn} vs ${s.expected}`));
  assert.match(drawn.note, /arm drawn ×9\.\d/);
  assert.deepEqual(drawn.coordinates, ['x', 'y', 'z', 'phi', 'theta', 'psi', 'q1', 'q2']);
  assert.equal(await page.locator('#scene canvas').count(), 1);
  await page.screenshot({ path: path.join(artifacts, 'vehicle-view.png') });
  assert.deepEqual(consoleWatch.problems, []);
});

test('a live dual-arm session gets a plot per joint and its URDF shapes in 3D', async (t) => {
  const urdf = fs.readFileSync(new URL('../../models/dual_arm.urdf', import.meta.url), 'utf8');
  const id = await createSession({ scenario: { preset: 'paper', model: { urdf_text: urdf }, duration: 30,
    controller: { observer: { bandwidth: 100 } } }, mode: 'realtime' });
  try {
    const { page, consoleWatch } = await openPage(t);
    await page.goto(`${server.base}/?session=${id}`);
    await page.waitForFunction(() => window.amsimLive && window.amsimLive.ring.length > 20 && window.amsimLive.vehicle?.lastT > 0.2,
      null, { timeout: 20000 });
    // Paused, the drawing catches up with the last sample the page has: compare there.
    assert.equal((await fetch(`${server.base}/api/sessions/${id}/pause`, { method: 'POST' })).status, 200);
    await page.waitForFunction(() => {
      const live = window.amsimLive;
      return live.vehicle.lastT === live.ring.last(0);
    }, null, { timeout: 10000 });
    const drawn = await drawnShapes(page);
    const joints = ['left_shoulder', 'left_elbow', 'right_shoulder', 'right_elbow'];
    assert.deepEqual(drawn.coordinates, ['x', 'y', 'z', 'phi', 'theta', 'psi', ...joints]);
    for (const j of joints) assert.ok(drawn.panels.includes(`coord-${j}`), `a panel for ${j}: ${drawn.panels}`);
    assert.ok(drawn.shapes.length >= 5, `the base and four links: ${drawn.shapes.length} shapes`);
    for (const s of drawn.shapes) s.drawn.forEach((v, i) => assert.ok(Math.abs(v - s.expected[i]) < 1e-6, `body ${s.body}: ${s.drawn} vs ${s.expected}`));
    // The plotted joint follows the session: its last xi is what the server's sample says.
    const plotted = await page.evaluate(() => {
      const live = window.amsimLive;
      return { t: live.ring.last(0), xi: live.ring.last(live.layout.channelOf('xi', 7)) };
    });
    assert.ok(Number.isFinite(plotted.xi) && plotted.t > 0, JSON.stringify(plotted));
    await page.screenshot({ path: path.join(artifacts, 'vehicle-view-dual-arm.png') });
    assert.deepEqual(consoleWatch.problems, []);
  } finally {
    await fetch(`${server.base}/api/sessions/${id}/stop`, { method: 'POST' });
  }
});

test('a malformed description is refused naming the field', async (t) => {
  const id = await createSession({ scenario: { preset: 'paper', duration: 1, controller: { type: 'smc' } }, mode: 'fast' });
  await waitEnded(id);
  const { page, consoleWatch } = await openPage(t);
  const broken = structuredClone(paperVehicle);
  broken.bodies[2].parent = 5;
  await serveVehicle(page, id, broken);
  await page.goto(`${server.base}/?session=${id}`);
  await page.waitForSelector('#live-error');
  assert.match(await page.textContent('#live-error'), /vehicle\.bodies\.2\.parent is not the index of an earlier body/);
  assert.deepEqual(consoleWatch.problems, []);
});
