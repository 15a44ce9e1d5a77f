// Measures the live view under load: one real-time session streamed to the page at 60 Hz
// for a minute (node tests/browser/measure_dashboard.mjs [seconds] [hz] [viewport height];
// 2300 px shows all 13 charts, 1400 px the 8 coordinate charts). Frame times come
// from requestAnimationFrame and performance.now() in the page, memory and DOM size from
// the DevTools protocol. Prints one JSON object; docs/performance.md quotes it.

import os from 'node:os';
import path from 'node:path';
import { quantile } from '../support/stats.mjs';
import { artifactDir, chromiumCpuSeconds, launchBrowser, startServer } from './harness.mjs';

const seconds = Number(process.argv[2] ?? 60);
const hz = Number(process.argv[3] ?? 60);
const viewportHeight = Number(process.argv[4] ?? 2300);


const server = await startServer();
const browser = await launchBrowser({ viewport: { width: 1440, height: viewportHeight } });
try {
  const created = await fetch(`${server.base}/api/sessions`, {
    method: 'POST',
    headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify({ scenario: { preset: 'paper', duration: null }, mode: 'realtime', rate: 1, stream_hz: hz }),
  });
  if (created.status !== 201) throw new Error(`POST /api/sessions: ${created.status} ${await created.text()}`);
  const { id } = await created.json();
  const page = await browser.context.newPage();
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(e.message));
  await page.goto(`${server.base}/?session=${id}&hz=${hz}`);
  await page.waitForFunction(() => window.amsimLive && window.amsimLive.ring.length > 60, null, { timeout: 15000 });
  await page.waitForTimeout(3000); // warm-up: JIT, first layout

  const cdp = await page.context().newCDPSession(page);
  await cdp.send('Performance.enable');
  const metrics = async () => Object.fromEntries((await cdp.send('Performance.getMetrics')).metrics.map((m) => [m.name, m.value]));
  await cdp.send('HeapProfiler.collectGarbage');
  const before = await metrics();
  const visiblePlots = await page.evaluate(() => window.amsimLive.plots.visible.size);
  const samplesBefore = await page.evaluate(() => window.amsimLive.ring.written);
  const cpuBefore = chromiumCpuSeconds(browser.userDataDir);
  const redrawsBefore = await page.evaluate(() => window.amsimLive.plots.redraws);

  await page.evaluate(() => {
    window.frameTimes = [];
    let last = performance.now();
    const tick = (now) => {
      window.frameTimes.push(now - last);
      last = now;
      if (!window.stopFrames) requestAnimationFrame(tick);
    };
    requestAnimationFrame(tick);
  });
  const heapTrace = [];
  for (let elapsed = 0; elapsed < seconds; elapsed += 5) {
    await page.waitForTimeout(Math.min(5, seconds - elapsed) * 1000);
    heapTrace.push(Math.round((await metrics()).JSHeapUsedSize / 1e5) / 10);
  }
  const frameTimes = await page.evaluate(() => { window.stopFrames = true; return window.frameTimes.slice(1); });
  const cpuAfter = chromiumCpuSeconds(browser.userDataDir);
  const samplesAfter = await page.evaluate(() => window.amsimLive.ring.written);
  const redrawsAfter = await page.evaluate(() => window.amsimLive.plots.redraws);
  const lost = await page.evaluate(() => window.amsimLive.lostFrames());
  const after = await metrics();
  await cdp.send('HeapProfiler.collectGarbage');
  const afterGc = await metrics();
  await page.screenshot({ path: path.join(artifactDir(), 'measure-live.png') });

  const sorted = [...frameTimes].sort((a, b) => a - b);
  const total = frameTimes.reduce((a, b) => a + b, 0);
  const result = {
    date: new Date().toISOString(),
    machine: `${os.cpus()[0].model}, ${os.cpus().length} cores, ${Math.round(os.totalmem() / 2 ** 30)} GiB`,
    // Other work on the machine competes for the same cores; say how much there was.
    load_average_1m: Math.round(os.loadavg()[0] * 100) / 100,
    chromium: browser.context.browser()?.version() ?? 'chromium',
    seconds,
    stream_hz: hz,
    viewport: `1440x${viewportHeight}`,
    plots_visible: visiblePlots,
    frames: frameTimes.length,
    fps_mean: Math.round((frameTimes.length / total) * 1000 * 10) / 10,
    frame_ms: { p50: quantile(sorted, 0.5), p95: quantile(sorted, 0.95), p99: quantile(sorted, 0.99), max: sorted.at(-1) },
    frames_over_20ms: frameTimes.filter((t) => t > 20).length,
    samples_per_s: Math.round(((samplesAfter - samplesBefore) / seconds) * 10) / 10,
    // How often each visible chart was redrawn (the page draws fewer charts per frame
    // when frames run long, so this falls below the stream rate on a busy machine).
    redraws_per_plot_per_s: Math.round(((redrawsAfter - redrawsBefore) / seconds / visiblePlots) * 10) / 10,
    lost_frames: lost,
    js_heap_mb: {
      start_after_gc: Math.round(before.JSHeapUsedSize / 1e5) / 10,
      every_5s: heapTrace,
      end_after_gc: Math.round(afterGc.JSHeapUsedSize / 1e5) / 10,
    },
    dom_nodes: { start: before.Nodes, end: after.Nodes },
    script_s_per_s: Math.round(((after.ScriptDuration - before.ScriptDuration) / seconds) * 1000) / 1000,
    layout_s_per_s: Math.round(((after.LayoutDuration - before.LayoutDuration) / seconds) * 1000) / 1000,
    task_s_per_s: Math.round(((after.TaskDuration - before.TaskDuration) / seconds) * 1000) / 1000,
    // Cores' worth of CPU that all chromium processes used (1 = one whole core).
    chromium_cpu_cores: Math.round(((cpuAfter - cpuBefore) / seconds) * 1000) / 1000,
    console_errors: errors,
  };
  for (const key of Object.keys(result.frame_ms)) result.frame_ms[key] = Math.round(result.frame_ms[key] * 100) / 100;
  console.log(JSON.stringify(result, null, 2));
} finally {
  await browser.close();
  await server.stop();
}
