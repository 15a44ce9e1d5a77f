// The real Foxglove Studio app against amsim: the Foxglove Studio 1.48 web app from npm
// (@foxglove/studio-base's production bundle and React 17, installed by
// `scripts/bootstrap --test` into tests/foxglove-app/, whose index.html renders its App as
// the web build does) served by a real `amsim serve` (--web-root), in Debian's chromium
// through playwright-core, connected to the server's /foxglove endpoint with
// docs/foxglove-layout.json as its layout. What a user sees is read from the page: the topic
// list, the plots' canvases (pixels of their lines), the 3D panel's canvas (the vehicle's
// pixels) and its settings tree (no missing-transform error), a gain edited in the
// Parameters panel (applied in the server's command log) and a refused one (an error in
// Problems). Then an ended run: it opens as its recording, with a status naming the MCAP
// export.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { closeBrowserAndServer, getJson, launchBrowser, repoRoot, startServer } from './harness.mjs';

const appRoot = path.join(repoRoot, 'tests/foxglove-app');
const bundle = path.join(appRoot, 'node_modules/@foxglove/studio-base/assets/index.js');
const layoutText = fs.readFileSync(path.join(repoRoot, 'docs/foxglove-layout.json'), 'utf8');
const artifacts = process.env.AMSIM_ARTIFACTS ?? path.join(repoRoot, 'build/browser-artifacts');

let server;
let browser;

before(async () => {
  if (!fs.existsSync(bundle)) throw new Error(`${bundle} is missing: run scripts/bootstrap --test (npm ci in tests/foxglove-app/)`);
  fs.mkdirSync(artifacts, { recursive: true });
  server = await startServer({ extraArgs: ['--web-root', appRoot, '--no-dds'] });
  browser = await launchBrowser({ viewport: { width: 1600, height: 1000 } });
});

after(async () => closeBrowserAndServer(browser, server));

async function post(url, body) {
  const response = await fetch(url, { method: 'POST', headers: { 'content-type': 'application/json' }, body: JSON.stringify(body) });
  const json = await response.json();
  if (response.status !== 201) throw new Error(`POST ${url}: ${response.status} ${JSON.stringify(json)}`);
  return json;
}

// Polls `condition` (async, a truthy value when met) until it holds or `ms` pass.
async function waitFor(condition, ms, what) {
  const deadline = Date.now() + ms;
  let last;
  for (;;) {
    last = await condition();
    if (last) return last;
    if (Date.now() > deadline) throw new Error(`not within ${ms / 1000} s: ${what}`);
    await new Promise((resolve) => setTimeout(resolve, 250));
  }
}

// The app on `id`'s /foxglove URL with the documented layout for that session.
async function openApp(t, id) {
  const page = await browser.context.newPage();
  t.after(async () => { if (!page.isClosed()) await page.close(); });
  const pageErrors = [];
  page.on('pageerror', (e) => pageErrors.push(e.message));
  await page.addInitScript({ content: `window.amsimLayout = ${layoutText.replaceAll('SESSION_ID', id)};` });
  const ws = `ws://${server.address}/foxglove?session=${id}`;
  // The bundle is 56 MB of JavaScript: parsing it takes tens of seconds on a loaded machine.
  await page.goto(`${server.base}/index.html?ds=foxglove-websocket&ds.url=${encodeURIComponent(ws)}`, { waitUntil: 'load', timeout: 240000 });
  const state = await waitFor(() => page.evaluate(() => window.amsimApp && (window.amsimApp.ready || window.amsimApp.error) && window.amsimApp), 60000, 'the app to render');
  assert.equal(state.error, null, 'the app page started');
  return { page, pageErrors };
}

// The screen rectangle of the canvas in the panel titled `title`.
async function panelCanvas(page, title) {
  return page.evaluate((wanted) => {
    const labels = [...document.querySelectorAll('body *')].filter((e) => e.childElementCount === 0 && e.textContent.trim() === wanted);
    for (const label of labels) {
      for (let p = label.parentElement; p; p = p.parentElement) {
        const canvas = p.querySelector('canvas');
        if (!canvas) continue;
        const r = canvas.getBoundingClientRect();
        if (r.width > 50 && r.height > 50) return { x: r.x, y: r.y, width: r.width, height: r.height };
        break;
      }
    }
    return null;
  }, title);
}

// Pixels of a screenshot of `clip` that are strongly coloured (a plotted line: the grid,
// axes and text are grey) or dark grey (the vehicle's body and rotors in the 3D view).
async function countPixels(page, clip) {
  const png = await page.screenshot({ clip });
  return page.evaluate(async (b64) => {
    const image = new Image();
    image.src = `data:image/png;base64,${b64}`;
    await image.decode();
    const canvas = document.createElement('canvas');
    canvas.width = image.width;
    canvas.height = image.height;
    const ctx = canvas.getContext('2d');
    ctx.drawImage(image, 0, 0);
    const d = ctx.getImageData(0, 0, canvas.width, canvas.height).data;
    let coloured = 0;
    let darkGrey = 0;
    for (let i = 0; i < d.length; i += 4) {
      const [r, g, b] = [d[i], d[i + 1], d[i + 2]];
      const spread = Math.max(r, g, b) - Math.min(r, g, b);
      if (spread > 80) coloured += 1;
      else if (spread < 30 && Math.max(r, g, b) < 120) darkGrey += 1;
    }
    return { coloured, darkGrey };
  }, png.toString('base64'));
}

// A plot panel with data: lines in the right half of its canvas (its legend is on the left).
async function waitForPlotData(page, title) {
  return waitFor(async () => {
    const box = await panelCanvas(page, title);
    if (!box) return null;
    const right = { x: box.x + box.width / 2, y: box.y + 5, width: box.width / 2 - 5, height: box.height - 30 };
    const { coloured } = await countPixels(page, right);
    return coloured >= 150 ? coloured : null;
  }, 60000, `the plot '${title}' to draw lines`);
}

// The 3D panel drawing the vehicle (its dark-grey body and rotors on base_link) in the
// world: the grid (blue, on the world frame) and the reference path (green) are drawn only
// once the transforms from world to the followed base_link are known.
async function waitForVehicle(page) {
  return waitFor(async () => {
    const box = await panelCanvas(page, '3D');
    if (!box) return null;
    const { darkGrey, coloured } = await countPixels(page, box);
    return darkGrey >= 200 && coloured >= 1000 ? { darkGrey, coloured } : null;
  }, 60000, 'the 3D panel to draw the vehicle in the world (grid and reference path)');
}

// Opens the 3D panel's settings and waits until its tree shows no error (a missing
// transform is an error on the frame, the topics and the layers that need it).
async function expectNoSettingsErrors(page) {
  // The gear of the panel that has the 3D view's tools (the measure button).
  const gears = page.locator('button', { has: page.locator('[data-testid="SettingsIcon"]') });
  let opened = false;
  for (let i = 0; i < await gears.count() && !opened; i += 1) {
    const in3d = await gears.nth(i).evaluate((b) => {
      for (let p = b.parentElement; p; p = p.parentElement) {
        const canvas = p.querySelector('canvas');
        if (canvas) return p.querySelector('[data-testid="measure-button"]') !== null;
      }
      return false;
    });
    if (in3d) {
      await gears.nth(i).click();
      opened = true;
    }
  }
  assert.ok(opened, 'the 3D panel has a settings button');
  await page.screenshot({ path: path.join(artifacts, 'foxglove-app-settings.png') });
  await page.getByText(/^Transforms \(\d+\)$/).first().waitFor({ timeout: 30000 });
  await waitFor(async () => {
    const errors = await page.locator('[data-testid="ErrorIcon"]').count();
    return errors === 0;
  }, 30000, 'no error in the 3D panel\'s settings (a missing transform)');
}

// The data source sidebar's Problems tab (where the app lists the server's status messages).
async function showProblems(page) {
  await page.locator('button[title="Data source"]').click();
  await page.getByRole('tab', { name: /Problems/ }).click();
}

// Types `text` into the Parameters panel's editor of `name` and submits it.
async function editParameter(page, name, text) {
  const row = page.locator('tr', { has: page.locator(`[title="${name}"]`) });
  const editor = row.locator('textarea');
  await editor.click();
  await page.keyboard.press('Control+A');
  await page.keyboard.press('Delete');
  await page.keyboard.insertText(text);
  await row.locator('button', { has: page.locator('[data-testid="CheckIcon"]') }).click();
}

test('a live session in Foxglove Studio 1.48: topics, plots, the vehicle, gains edited and refused', async (t) => {
  const session = await post(`${server.base}/api/sessions`, { scenario: { preset: 'paper', duration: null } });
  const { page, pageErrors } = await openApp(t, session.id);

  // The six topics in the data source's topic list.
  for (const topic of ['state', 'control', 'events', 'scene', 'reference_path'].map((n) => `/amsim/${session.id}/${n}`).concat('/tf')) {
    await page.getByText(topic, { exact: true }).first().waitFor({ timeout: 60000 });
  }
  await waitForPlotData(page, 'tracking error: arm (rad)');
  await waitForPlotData(page, 'control input u');
  await waitForVehicle(page);
  await expectNoSettingsErrors(page);

  // An edit of L1 in the Parameters panel: one command, applied at the sim time the
  // server reported, and the panel shows the new value.
  const prefix = `/amsim/${session.id}/gains/`;
  await page.getByText(`${prefix}L1`, { exact: true }).waitFor({ timeout: 30000 });
  await editParameter(page, `${prefix}L1`, '0.0025');
  const command = await waitFor(async () => {
    const log = await getJson(`${server.base}/api/sessions/${session.id}/commands`);
    return log.commands.find((c) => c.kind === 'gains' && c.status === 'applied');
  }, 20000, 'the L1 change in the command log');
  assert.deepEqual(command.patch, { L1: 0.0025 });
  assert.equal((await getJson(`${server.base}/api/sessions/${session.id}`)).gains.L1, 0.0025);

  // A refused k: the app lists the server's error status among its problems.
  await editParameter(page, `${prefix}k`, '-2');
  await showProblems(page);
  const problem = page.getByText(new RegExp(`setParameters ${prefix.replace(/[/]/g, '\\/')}k: gain 'k'`));
  await problem.first().waitFor({ timeout: 20000 });
  assert.match(await problem.first().textContent(), /must be > 0/);
  const after = await getJson(`${server.base}/api/sessions/${session.id}/commands`);
  assert.equal(after.commands.filter((c) => c.kind === 'gains').length, 1, 'the refused k made no command');
  await page.screenshot({ path: path.join(artifacts, 'foxglove-app-live.png') });
  assert.deepEqual(pageErrors, [], 'no uncaught error in the app');
  await fetch(`${server.base}/api/sessions/${session.id}`, { method: 'DELETE' });
});

test('an ended run opens in Foxglove Studio as its recording, with a status naming the MCAP export', async (t) => {
  const session = await post(`${server.base}/api/sessions`, { scenario: { preset: 'paper', duration: 2 }, mode: 'fast' });
  await waitFor(async () => (await getJson(`${server.base}/api/sessions/${session.id}`)).settled === true, 30000, 'the run to end');
  const { page, pageErrors } = await openApp(t, session.id);
  await waitForPlotData(page, 'control input u');
  await waitForVehicle(page);
  await expectNoSettingsErrors(page);
  await showProblems(page);
  const status = page.getByText(new RegExp(`session ${session.id} has ended \\(finished at t = 2 s\\)`));
  await status.first().waitFor({ timeout: 20000 });
  assert.match(await status.first().textContent(), new RegExp(`/api/sessions/${session.id}/export\\?format=mcap`));
  await page.screenshot({ path: path.join(artifacts, 'foxglove-app-ended.png') });
  assert.deepEqual(pageErrors, [], 'no uncaught error in the app');
});
