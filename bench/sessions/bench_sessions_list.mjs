// The sessions list on a server whose archive holds many runs (issue 15: 10,000 archived
// runs must still open in under 200 ms). Fills a fresh data dir with synthetic runs
// (build/bench/bench_fill_archive), starts `amsim serve` on it, then times
//   - GET /api/sessions?limit=50 (the dashboard's first page), a deep page by cursor,
//     filtered and searched pages, and the unpaged legacy listing for contrast;
//   - the dashboard's first page load in chromium: navigation start to 50 rows shown.
// Prints the figures; a benchmark, not a test (run it on a quiet machine).
//
//   node bench/sessions/bench_sessions_list.mjs [RUNS=10000] [REPS=30]
// AMSIM_BIN, AMSIM_FILL (the fill tool) and AMSIM_BENCH_DIR (the disk, default /var/tmp)
// override the defaults.
import fs from 'node:fs';
import path from 'node:path';
import { execFileSync } from 'node:child_process';
import { quantile } from '../../tests/support/stats.mjs';
import { amsimBinary, launchBrowser, repoRoot, startServer } from '../../tests/browser/harness.mjs';

const runs = Number(process.argv[2] ?? 10000);
const reps = Number(process.argv[3] ?? 30);
const fill = process.env.AMSIM_FILL ?? path.join(repoRoot, 'build/bench/bench_fill_archive');
if (!fs.existsSync(fill)) throw new Error(`no ${fill}: cmake --build build --target bench_fill_archive`);

const dataDir = fs.mkdtempSync(path.join(process.env.AMSIM_BENCH_DIR ?? '/var/tmp', 'amsim-bench-sessions-'));
const ms = (v) => `${v.toFixed(1)} ms`;

async function timeRequest(base, target) {
  const times = [];
  let bytes = 0;
  let body;
  for (let i = 0; i < reps; ++i) {
    const start = performance.now();
    const response = await fetch(base + target);
    const text = await response.text();
    times.push(performance.now() - start);
    if (response.status !== 200) throw new Error(`${target}: ${response.status} ${text.slice(0, 200)}`);
    bytes = text.length;
    body = JSON.parse(text);
  }
  times.sort((a, b) => a - b);
  return { target, median: quantile(times, 0.5), p95: quantile(times, 0.95), bytes, shown: body.sessions.length, total: body.total, body };
}

let server;
let browser;
try {
  console.log(`filling ${dataDir} with ${runs} runs: ${execFileSync(fill, [dataDir, String(runs)]).toString().trim()}`);
  console.log(`amsim: ${amsimBinary()}`);
  server = await startServer({ dataDir, extraArgs: ['--no-dds'] });

  const first = await timeRequest(server.base, '/api/sessions?limit=50');
  // A page deep in the list: follow cursors to about the middle.
  let cursor = first.body.next_cursor;
  for (let i = 1; i < Math.floor(runs / 100) && cursor; ++i) cursor = (await (await fetch(`${server.base}/api/sessions?limit=50&cursor=${cursor}`)).json()).next_cursor;
  const results = [
    first,
    await timeRequest(server.base, `/api/sessions?limit=50&cursor=${cursor}`),
    await timeRequest(server.base, '/api/sessions?limit=50&offset=5000'),
    await timeRequest(server.base, '/api/sessions?limit=50&state=stopped&controller=anftsmc'),
    await timeRequest(server.base, '/api/sessions?limit=50&q=study-7'),
    await timeRequest(server.base, '/api/sessions'),
  ];
  console.log(`\nGET timings over ${reps} requests each (loopback, keep-alive):`);
  console.log('| request | median | p95 | sessions | total | bytes |');
  console.log('|---|---|---|---|---|---|');
  for (const r of results) {
    const target = r.target.replace(/cursor=[0-9a-f]+/, 'cursor=<page ' + Math.floor(runs / 100) + '>');
    console.log(`| \`${target}\` | ${ms(r.median)} | ${ms(r.p95)} | ${r.shown} | ${r.total} | ${r.bytes} |`);
  }

  browser = await launchBrowser();
  const loads = [];
  for (let i = 0; i < Math.max(5, Math.floor(reps / 3)); ++i) {
    const page = await browser.context.newPage();
    await page.goto(`${server.base}/`, { waitUntil: 'commit' });
    // Page time (ms since navigation start) when the first page's rows are in the table.
    const handle = await page.waitForFunction(() => document.querySelectorAll('#sessions tbody tr[data-session]').length >= 50 && performance.now(), null, { timeout: 30000, polling: 'raf' });
    loads.push(await handle.jsonValue());
    await page.close();
  }
  loads.sort((a, b) => a - b);
  console.log(`\ndashboard first page (navigation start to 50 rows), ${loads.length} loads: median ${ms(quantile(loads, 0.5))}, worst ${ms(loads.at(-1))}`);
} finally {
  if (browser) await browser.close();
  if (server) await server.stop();
  fs.rmSync(dataDir, { recursive: true, force: true });
}
