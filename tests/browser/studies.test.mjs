// The study page in Debian's chromium against a real `amsim serve`: a 2-axis grid study
// started from the form runs to the end with live progress, its heatmaps are drawn (read
// back from the canvas pixels), a cell click opens that run's session in the live view,
// the CSV download matches the study; a Monte Carlo study gets its box plots and
// divergence fractions, and a click on a point opens that run; a bad value gets the
// server's error at its field.

import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { closeBrowserAndServer, artifactDir, getJson, launchBrowser, openPage as openTab, startServer, watchConsole } from './harness.mjs';

let server;
let browser;
const artifacts = artifactDir();
const shot = (page, name) => page.screenshot({ path: path.join(artifacts, `${name}.png`), fullPage: true });


before(async () => {
  server = await startServer();
  browser = await launchBrowser();
});

after(() => closeBrowserAndServer(browser, server));

const openPage = (t) => openTab(browser, t);

// Fills the new-study form; `grid` and `random` are lists of rows as the form shows them.
async function fillStudyForm(page, { duration, controllers, grid = [], random = [], samples, seed }) {
  await page.waitForSelector('#start-study');
  await page.fill('input[name=duration]', String(duration));
  for (const box of await page.locator('input[name=controller]').all()) {
    const value = await box.getAttribute('value');
    if (controllers.includes(value)) await box.check();
    else await box.uncheck();
  }
  for (const [i, axis] of grid.entries()) {
    await page.fill(`input[name=grid-path-${i}]`, axis.path);
    await page.fill(`input[name=grid-values-${i}]`, axis.values);
  }
  for (const [i, axis] of random.entries()) {
    if (i > 0) await page.click('#add-random');
    await page.fill(`input[name=random-path-${i}]`, axis.path);
    await page.selectOption(`select[name=random-dist-${i}]`, axis.dist);
    await page.fill(`input[name=random-a-${i}]`, String(axis.a));
    await page.fill(`input[name=random-b-${i}]`, String(axis.b));
  }
  await page.fill('input[name=samples]', String(samples));
  if (seed !== undefined) await page.fill('input[name=seed]', String(seed));
}

// Starts the study from the form and waits until the page says it finished.
async function startAndFinish(page) {
  await page.click('#start-study');
  await page.waitForURL(/\?studies=./, { timeout: 10000 });
  const id = new URL(page.url()).searchParams.get('studies');
  // Generous: the runs are short, but the machine is shared.
  await page.waitForFunction(() => document.querySelector('#study-state')?.textContent === 'finished', null, { timeout: 90000 });
  return id;
}

// The RGBA of each heatmap cell's centre, per controller, with the cell's place.
function readHeatmapPixels(page) {
  return page.evaluate(() => [...document.querySelectorAll('canvas.heatmap')].map((canvas) => {
    const ctx = canvas.getContext('2d');
    const ratio = canvas.width / canvas.getBoundingClientRect().width;
    return {
      controller: canvas.dataset.controller,
      cells: canvas.cellBoxes.map((b) => ({
        row: b.row,
        col: b.col,
        rgba: Array.from(ctx.getImageData(Math.round((b.x + b.w / 2) * ratio), Math.round((b.y + b.h / 2) * ratio), 1, 1).data),
      })),
    };
  }));
}

test('a 2-axis grid study from the form: live progress, heatmaps, a cell opens its run, CSV', async (t) => {
  const { page, consoleWatch } = await openPage(t);
  await page.goto(`${server.base}/?studies`);
  await fillStudyForm(page, {
    duration: 0.3,
    controllers: ['anftsmc', 'smc'],
    // Paths every chosen law has (smc has no gain k: the server would refuse it).
    grid: [{ path: 'disturbance[0].amplitude', values: '0.5, 3' }, { path: 'uncertainty.M_scale', values: '0.5:1:3' }],
    samples: 1,
  });
  await shot(page, 'study-form');
  await page.click('#start-study');
  await page.waitForURL(/\?studies=./, { timeout: 10000 });
  const id = new URL(page.url()).searchParams.get('studies');
  // Progress arrives over the control socket (study_subscribe), not by polling.
  await page.waitForFunction(() => window.amsimStudies?.feed.live === true, null, { timeout: 10000 });
  await page.waitForFunction(() => document.querySelector('#study-state')?.textContent === 'finished', null, { timeout: 90000 });
  const study = await getJson(`${server.base}/api/studies/${id}`);
  assert.equal(study.state, 'finished');
  assert.equal(study.runs_total, 2 * 2 * 3);
  assert.equal(study.runs_done, study.runs_total);
  assert.match(await page.textContent('#study-progress'), new RegExp(`^${study.runs_total} / ${study.runs_total} runs`));
  assert.match(await page.textContent(`#studies tr[data-study="${id}"]`), /finished/);

  // Heatmaps: one per controller, 2 x 3 cells; the cell with the largest mean RMS is drawn
  // yellow and the smallest dark purple (viridis), as the server's rows say.
  await page.waitForFunction((n) => window.amsimStudies.selected?.rows?.length === n && document.querySelectorAll('canvas.heatmap').length === 2, study.runs_total, { timeout: 10000 });
  await shot(page, 'study-grid');
  const results = await getJson(`${server.base}/api/studies/${id}/results?format=json`);
  const col = (name) => results.columns.indexOf(name);
  const [yAxis, xAxis] = study.grid; // the first axis (by path) varies slowest: the heatmap's rows
  assert.deepEqual(study.grid.map((a) => a.path), ['disturbance[0].amplitude', 'uncertainty.M_scale']);
  assert.deepEqual(study.grid[1].values, [0.5, 0.75, 1], 'start:stop:count');
  const finished = results.rows.filter((r) => r[col('status')] === 'finished');
  assert.ok(finished.length >= 2, 'some runs finished');
  const place = (r) => ({ controller: r[col('controller')], row: yAxis.values.indexOf(r[col(yAxis.path)]), col: xAxis.values.indexOf(r[col(xAxis.path)]) });
  const byValue = [...finished].sort((a, b) => a[col('rms.x')] - b[col('rms.x')]);
  const pixels = await readHeatmapPixels(page);
  assert.deepEqual(pixels.map((p) => p.controller), ['anftsmc', 'smc']);
  for (const map of pixels) assert.equal(map.cells.length, 6);
  const pixelOf = (p) => pixels.find((m) => m.controller === p.controller).cells.find((c) => c.row === p.row && c.col === p.col).rgba;
  const low = pixelOf(place(byValue[0]));
  const high = pixelOf(place(byValue.at(-1)));
  assert.ok(low[0] < 100 && low[1] < 60 && low[2] > 60, `smallest mean is dark purple: ${low}`);
  assert.ok(high[0] > 150 && high[1] > 180 && high[2] < 120, `largest mean is yellow: ${high}`);
  for (const map of pixels) for (const c of map.cells) assert.equal(c.rgba[3], 255, 'every cell is painted');

  // The CSV link: the results.csv text of the study.
  const [download] = await Promise.all([page.waitForEvent('download'), page.click('#study-csv')]);
  const csvPath = path.join(artifacts, `study-${id}.csv`);
  await download.saveAs(csvPath);
  const lines = fs.readFileSync(csvPath, 'utf8').trimEnd().split('\n');
  assert.equal(lines[0], results.columns.join(','), 'the header row is the first line');
  assert.match(lines[0], /^index,controller,disturbance\[0\]\.amplitude,uncertainty\.M_scale,status,t_end,rms\.x,/);
  assert.equal(lines.length - 1, study.runs_total);

  // A click on a cell opens that run as a session in the live view, with telemetry.
  const target = await page.evaluate(() => {
    const canvas = document.querySelector('canvas.heatmap[data-controller="smc"]');
    const b = canvas.cellBoxes.find((box) => box.row === 1 && box.col === 2);
    return { x: b.x + b.w / 2, y: b.y + b.h / 2, run: b.cell.runs[0] };
  });
  const expectedRun = results.rows.find((r) => r[col('controller')] === 'smc' && r[col(yAxis.path)] === yAxis.values[1] && r[col(xAxis.path)] === xAxis.values[2])[col('index')];
  assert.equal(target.run, expectedRun);
  await page.locator('canvas.heatmap[data-controller="smc"]').click({ position: { x: target.x, y: target.y } });
  await page.waitForURL(/\?session=/, { timeout: 10000 });
  const sessionId = new URL(page.url()).searchParams.get('session');
  assert.match(await page.textContent('h2'), new RegExp(sessionId.replace(/[.*+?^${}()|[\]\\]/g, '\\$&')));
  await page.waitForFunction(() => window.amsimLive && window.amsimLive.ring.length > 5, null, { timeout: 15000 });
  const session = await getJson(`${server.base}/api/sessions/${sessionId}`);
  assert.deepEqual(session.study, { id: study.id, run: expectedRun });
  assert.equal(session.mode, 'realtime');
  await fetch(`${server.base}/api/sessions/${sessionId}`, { method: 'DELETE' });
  assert.deepEqual(consoleWatch.problems, []);
});

test('a Monte Carlo study gets box plots of each coordinate\'s RMS and the divergence fractions', async (t) => {
  const { page, consoleWatch } = await openPage(t);
  await page.goto(`${server.base}/?studies`);
  await fillStudyForm(page, {
    duration: 0.3,
    controllers: ['anftsmc', 'nftsmc', 'smc'],
    random: [{ path: 'initial.xi[2]', dist: 'normal', a: 0, b: 0.05 }, { path: 'uncertainty.M_scale', dist: 'uniform', a: 0.7, b: 1.3 }],
    samples: 6,
    seed: 3,
  });
  const id = await startAndFinish(page);
  const study = await getJson(`${server.base}/api/studies/${id}`);
  assert.equal(study.runs_total, 18);
  await page.waitForFunction((n) => window.amsimStudies.selected?.rows?.length === n, study.runs_total, { timeout: 10000 });
  await shot(page, 'study-monte-carlo');
  assert.equal(await page.locator('canvas.heatmap').count(), 0, 'no grid, no heatmap');
  const results = await getJson(`${server.base}/api/studies/${id}/results?format=json`);
  const col = (name) => results.columns.indexOf(name);

  // Eight box plots, each with one point per finished run of each controller, drawn in
  // the controller's colour where the page says the point is.
  const plots = await page.evaluate(() => [...document.querySelectorAll('canvas.boxplot')].map((canvas) => {
    const ctx = canvas.getContext('2d');
    const ratio = canvas.width / canvas.getBoundingClientRect().width;
    return {
      column: canvas.dataset.column,
      axis: canvas.axisRange,
      hits: canvas.pointHits.map((h) => ({ controller: h.controller, index: h.point.index, value: h.point.value, rgba: Array.from(ctx.getImageData(Math.round(h.x * ratio), Math.round(h.y * ratio), 1, 1).data) })),
    };
  }));
  assert.deepEqual(plots.map((p) => p.column), ['x', 'y', 'z', 'phi', 'theta', 'psi', 'q1', 'q2'].map((c) => `rms.${c}`));
  for (const plot of plots) {
    const expected = results.rows.filter((r) => r[col('status')] === 'finished' && typeof r[col(plot.column)] === 'number');
    assert.equal(plot.hits.length, expected.length, `${plot.column}: a point per finished run`);
    // An RMS is never negative: its axis starts at 0 or above, and holds every value.
    const values = expected.map((r) => r[col(plot.column)]);
    assert.ok(plot.axis.lo >= 0, `${plot.column}: the axis starts at ${plot.axis.lo}`);
    assert.ok(plot.axis.lo <= Math.min(...values) && plot.axis.hi >= Math.max(...values), `${plot.column}: ${JSON.stringify(plot.axis)}`);
    for (const hit of plot.hits) {
      const row = results.rows.find((r) => r[col('index')] === hit.index);
      assert.equal(hit.value, row[col(plot.column)]);
      assert.equal(hit.controller, row[col('controller')]);
      assert.ok(hit.rgba[3] > 100 && !(hit.rgba[0] > 240 && hit.rgba[1] > 240 && hit.rgba[2] > 240), `${plot.column} run ${hit.index} is drawn: ${hit.rgba}`);
    }
  }
  // The divergence fraction per controller, from the rows.
  for (const controller of study.controllers) {
    const own = results.rows.filter((r) => r[col('controller')] === controller && r[col('status')] !== 'invalid');
    const diverged = own.filter((r) => r[col('status')] === 'diverged').length;
    const text = await page.textContent(`#divergence tr[data-controller="${controller}"] .fraction`);
    assert.equal(text, own.length ? `${((diverged / own.length) * 100).toFixed(1)} %` : '—');
  }

  // A click on a box plot's point opens that run as a session.
  const plot = plots.find((p) => p.hits.length > 0);
  const hit = await page.evaluate((column) => {
    const canvas = document.querySelector(`canvas.boxplot[data-column="${column}"]`);
    const h = canvas.pointHits.at(-1);
    // Points may overlap: any run drawn within the click radius (6 px) may be the one.
    const under = canvas.pointHits.filter((o) => (o.x - h.x) ** 2 + (o.y - h.y) ** 2 <= 36).map((o) => o.point.index);
    return { x: h.x, y: h.y, under };
  }, plot.column);
  await page.locator(`canvas.boxplot[data-column="${plot.column}"]`).click({ position: { x: hit.x, y: hit.y } });
  await page.waitForURL(/\?session=/, { timeout: 10000 });
  const sessionId = new URL(page.url()).searchParams.get('session');
  const session = await getJson(`${server.base}/api/sessions/${sessionId}`);
  assert.equal(session.study.id, study.id);
  assert.ok(hit.under.includes(session.study.run), `run ${session.study.run} is one of the points under the click (${hit.under})`);
  await page.waitForFunction(() => window.amsimLive && window.amsimLive.ring.length > 5, null, { timeout: 15000 });
  await fetch(`${server.base}/api/sessions/${sessionId}`, { method: 'DELETE' });
  assert.deepEqual(consoleWatch.problems, []);
});

test('a value the server rejects is shown at its field, and what was typed stays', async (t) => {
  const { page, consoleWatch } = await openPage(t);
  consoleWatch.allowStatus(400);
  await page.goto(`${server.base}/?studies`);
  await fillStudyForm(page, {
    duration: 0.3,
    controllers: ['anftsmc'],
    grid: [{ path: 'initial.xi[9]', values: '0, 0.1' }],
    samples: 1,
  });
  await page.click('#start-study');
  await page.waitForFunction(() => document.querySelector('[data-error-for="grid.0.path"]')?.textContent !== '', null, { timeout: 10000 });
  assert.match(await page.textContent('#study-form-error'), /grid\.initial\.xi\[9\]/);
  assert.equal(await page.inputValue('input[name=grid-path-0]'), 'initial.xi[9]');
  assert.equal(await page.inputValue('input[name=grid-values-0]'), '0, 0.1');
  assert.ok(await page.locator('input[name=grid-path-0].invalid').count(), 'the path input is marked');
  // A random distribution's bad number lands at that number.
  await page.fill('input[name=grid-path-0]', '');
  await page.fill('input[name=grid-values-0]', '');
  await page.fill('input[name=random-path-0]', 'initial.xi[2]');
  await page.selectOption('select[name=random-dist-0]', 'normal');
  await page.fill('input[name=random-a-0]', '0');
  await page.fill('input[name=random-b-0]', '-1');
  await page.click('#start-study');
  await page.waitForFunction(() => document.querySelector('[data-error-for="random.0.b"]')?.textContent !== '', null, { timeout: 10000 });
  assert.equal(await page.textContent('[data-error-for="grid.0.path"]'), '', 'the earlier error is gone');
  assert.equal(await page.inputValue('input[name=random-b-0]'), '-1');
  // A value the page itself can tell is wrong never reaches the server.
  await page.fill('input[name=samples]', 'many');
  await page.click('#start-study');
  assert.match(await page.textContent('[data-error-for="samples"]'), /not a number/);
  await shot(page, 'study-form-error');
  const list = await getJson(`${server.base}/api/studies`);
  assert.equal(list.studies.filter((s) => s.runs_total === 1 && s.parameters?.includes('initial.xi[9]')).length, 0, 'no study was made');
  assert.deepEqual(consoleWatch.problems, []);
});
