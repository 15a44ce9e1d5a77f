// The live view of a session whose JSON carries a vehicle description (docs/api.md,
// "Vehicle description"), in Debian's chromium against a real `amsim serve`. Until the
// server serves `vehicle` itself, the page's session request gets the paper vehicle's
// description (web/test/fixtures/paper_vehicle.json, what the server will serve for it)
// added on the way: the 3D view draws the description's shapes where forward kinematics
// puts them, and a malformed description is refused naming its field.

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

// The page's GET of the session resource, with `vehicle` added.
async function serveVehicle(page, id, vehicle) {
  await page.route(`${server.base}/api/sessions/${id}`, async (route) => {
    const response = await route.fetch();
    await route.fulfill({ response, json: { ...(await response.json()), vehicle } });
  });
}

test('a recorded run is drawn from its vehicle description', async (t) => {
  const id = await createSession({ scenario: { preset: 'paper', duration: 2, controller: { type: 'smc' } }, mode: 'fast' });
  await waitEnded(id);
  const { page, consoleWatch } = await openPage(t);
  await serveVehicle(page, id, paperVehicle);
  await page.goto(`${server.base}/?session=${id}`);
  await page.waitForFunction(() => window.amsimLive?.readOnly && window.amsimLive.ring.length > 0 && window.amsimLive.vehicle?.lastT > 0, null, { timeout: 15000 });
  const drawn = await page.evaluate(async () => {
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
    return { shapes, note: document.querySelector('#scene .note').textContent, coordinates: live.coordinates.map((c) => c.name) };
  });
  assert.equal(drawn.shapes.length, 3, 'the base box and two link cylinders');
  for (const s of drawn.shapes) s.drawn.forEach((v, i) => assert.ok(Math.abs(v - s.expected[i]) < 1e-6, `body ${s.body}: ${s.drawn} vs ${s.expected}`));
  assert.match(drawn.note, /arm drawn ×9\.\d/);
  assert.deepEqual(drawn.coordinates, ['x', 'y', 'z', 'phi', 'theta', 'psi', 'q1', 'q2']);
  assert.equal(await page.locator('#scene canvas').count(), 1);
  await page.screenshot({ path: path.join(artifacts, 'vehicle-view.png') });
  assert.deepEqual(consoleWatch.problems, []);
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
