// The dashboard's sessions list in Debian's chromium against a real `amsim serve` holding
// 75 runs (most evicted from memory to the archive by --max-sessions 20): one page of 50,
// newest first, the total, next/previous pages, the debounced search by id or name and the
// state, controller and archived filters, each checked against what the API lists.
import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import path from 'node:path';
import { artifactDir, getJson, launchBrowser, startServer, watchConsole } from './harness.mjs';

const RUNS = 75;
let server;
let browser;
const artifacts = artifactDir();


before(async () => {
  server = await startServer({ extraArgs: ['--max-sessions', '20', '--no-dds'] });
  browser = await launchBrowser();
  for (let i = 0; i < RUNS; ++i) {
    const name = i === 33 ? 'Needle-run' : `page-run-${i}`;
    const controller = i % 3 === 0 ? 'smc' : 'anftsmc';
    const response = await fetch(`${server.base}/api/sessions`, {
      method: 'POST', headers: { 'Content-Type': 'application/json' },
      body: JSON.stringify({ scenario: { preset: 'paper', name, duration: 0.01, controller: { type: controller } }, mode: 'fast' }),
    });
    assert.equal(response.status, 201, await response.clone().text());
  }
  const deadline = Date.now() + 30000;
  while ((await getJson(`${server.base}/api/sessions?state=finished&limit=1`)).total < RUNS) {
    assert.ok(Date.now() < deadline, 'every run finishes');
    await new Promise((r) => setTimeout(r, 200));
  }
});

after(async () => {
  if (browser) await browser.close();
  if (server) assert.equal(await server.stop(), 0, `exit code; output:\n${server.output()}`);
});

const shownIds = (page) => page.$$eval('#sessions tbody tr[data-session]', (trs) => trs.map((tr) => tr.dataset.session));
// Waits until the list shows exactly `ids` (in that order).
const waitForRows = (page, ids) => page.waitForFunction(
  (want) => JSON.stringify([...document.querySelectorAll('#sessions tbody tr[data-session]')].map((tr) => tr.dataset.session)) === JSON.stringify(want),
  ids, { timeout: 10000 });

test('the list shows one page newest first and pages forward and back', async (t) => {
  const page = await browser.context.newPage();
  t.after(() => page.close());
  const consoleWatch = watchConsole(page);
  const api = await getJson(`${server.base}/api/sessions?limit=50`);
  const second = await getJson(`${server.base}/api/sessions?limit=50&cursor=${api.next_cursor}`);
  await page.goto(`${server.base}/`);
  await waitForRows(page, api.sessions.map((s) => s.id));
  assert.equal(await page.textContent('#sessions-range'), `page 1 · 1–50 of ${RUNS}`);
  assert.equal(await page.isDisabled('#sessions-prev'), true);
  // Rows keep what they showed: archived tag, state, controller, actions.
  const last = api.sessions.at(-1);
  assert.equal(last.archived, true);
  const row = page.locator(`tr[data-session="${last.id}"]`);
  assert.equal(await row.getAttribute('data-archived'), 'true');
  assert.equal(await row.locator('.state').textContent(), 'finished');
  assert.equal(await row.locator('button[data-action=replay]').isEnabled(), true);
  assert.equal(await row.locator('button[data-action=stop]').isDisabled(), true);
  await page.screenshot({ path: path.join(artifacts, 'sessions-paged.png') });

  await page.click('#sessions-next');
  await waitForRows(page, second.sessions.map((s) => s.id));
  assert.equal(await page.textContent('#sessions-range'), `page 2 · 51–${RUNS} of ${RUNS}`);
  assert.equal(await page.isDisabled('#sessions-next'), true);
  await page.click('#sessions-prev');
  await waitForRows(page, api.sessions.map((s) => s.id));
  assert.deepEqual(consoleWatch.problems, []);
});

test('search and filters narrow the list to what the API matches', async (t) => {
  const page = await browser.context.newPage();
  t.after(() => page.close());
  const consoleWatch = watchConsole(page);
  await page.goto(`${server.base}/`);
  await page.waitForSelector('#sessions tbody tr[data-session]');

  const needle = (await getJson(`${server.base}/api/sessions?q=needle`)).sessions;
  assert.equal(needle.length, 1);
  await page.fill('#sessions-search', 'NEEDLE');
  await waitForRows(page, [needle[0].id]);
  assert.equal(await page.textContent('#sessions-range'), 'page 1 · 1–1 of 1');
  // By id, too.
  await page.fill('#sessions-search', needle[0].id);
  await waitForRows(page, [needle[0].id]);
  await page.fill('#sessions-search', 'no-such-run');
  await page.waitForSelector('#sessions-empty:not([hidden])');
  await page.fill('#sessions-search', '');

  await page.waitForFunction(() => document.querySelector('#sessions-controller option[value=smc]'));
  await page.selectOption('#sessions-controller', 'smc');
  const smc = await getJson(`${server.base}/api/sessions?limit=50&controller=smc`);
  assert.equal(smc.total, RUNS / 3);
  await waitForRows(page, smc.sessions.map((s) => s.id));

  await page.selectOption('#sessions-controller', '');
  await page.selectOption('#sessions-archived', 'false');
  const live = await getJson(`${server.base}/api/sessions?limit=50&archived=false`);
  assert.equal(live.total, 20);
  await waitForRows(page, live.sessions.map((s) => s.id));
  for (const id of await shownIds(page)) assert.equal(await page.getAttribute(`tr[data-session="${id}"]`, 'data-archived'), 'false');

  await page.selectOption('#sessions-archived', '');
  await page.selectOption('#sessions-state', 'running');
  await page.waitForSelector('#sessions-empty:not([hidden])');
  assert.equal(await page.textContent('#sessions-range'), 'no sessions');
  await page.selectOption('#sessions-state', 'finished');
  const finished = await getJson(`${server.base}/api/sessions?limit=50&state=finished`);
  await waitForRows(page, finished.sessions.map((s) => s.id));
  assert.equal(await page.textContent('#list-error'), '');
  assert.deepEqual(consoleWatch.problems, []);
});
