// Shared by the browser test and the dashboard measurement: a real `amsim serve` on an
// ephemeral loopback port serving web/, and Debian's chromium driven by playwright-core.

import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { startServe } from '../support/server_process.mjs';

export const repoRoot = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../..');
export const webRoot = path.join(repoRoot, 'web');
const chromiumPath = process.env.AMSIM_CHROMIUM ?? '/usr/bin/chromium';

export function amsimBinary() {
  const candidates = [process.env.AMSIM_BIN, path.join(repoRoot, 'build/amsim'), path.join(repoRoot, 'build-server/amsim'), path.join(repoRoot, 'build/server/amsim')].filter(Boolean);
  const found = candidates.find((p) => fs.existsSync(p));
  if (!found) throw new Error(`no amsim binary (set AMSIM_BIN); looked at ${candidates.join(', ')}`);
  return found;
}

// Starts `amsim serve` and resolves once it prints its address. `listen` defaults to an
// ephemeral port; pass the previous address to restart on the same port. `dataDir`: the
// run archive to use and keep (the caller removes it), so a restart finds the earlier
// runs; without it each start gets a fresh one, removed when the server exits.
export async function startServer({ listen = '127.0.0.1:0', extraArgs = [], dataDir: keptDataDir } = {}) {
  const s = await startServe({
    amsim: amsimBinary(), listen, args: ['--web-root', webRoot, ...extraArgs],
    dataDir: keptDataDir ?? 'temp', tempPrefix: 'amsim-browser-data-',
  });
  return {
    child: s.proc,
    address: s.address,
    base: s.base,
    dataDir: s.dataDir,
    output: s.output,
    // SIGTERM, then SIGKILL if it has not exited after 5 s; resolves with the exit code.
    stop: () => s.stop({ graceMs: 5000 }),
  };
}

export async function launchBrowser({ viewport = { width: 1440, height: 1000 }, extraArgs = [] } = {}) {
  if (!fs.existsSync(chromiumPath)) throw new Error(`chromium not found at ${chromiumPath} (scripts/bootstrap installs it)`);
  const modulePath = path.join(webRoot, 'node_modules/playwright-core/index.mjs');
  if (!fs.existsSync(modulePath)) throw new Error('web/node_modules/playwright-core is missing: run scripts/bootstrap (npm ci in web/)');
  const { chromium } = await import(modulePath);
  const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'amsim-chromium-'));
  const context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: chromiumPath,
    headless: true,
    viewport,
    acceptDownloads: true,
    args: [
      '--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update',
      '--disable-sync', '--no-first-run',
      // WebGL for the 3D view through the CPU renderer (there is no GPU here).
      '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
      ...extraArgs,
    ],
  });
  return {
    context,
    userDataDir,
    close: async () => {
      await context.close();
      fs.rmSync(userDataDir, { recursive: true, force: true });
    },
  };
}

// Collects console errors and uncaught exceptions of a page. Browsers also log every
// non-2xx fetch as an error; `allowStatus` lists statuses a test provokes on purpose.
export function watchConsole(page) {
  const problems = [];
  const allowed = new Set();
  page.on('console', (message) => {
    if (message.type() !== 'error') return;
    const text = message.text();
    const status = /status of (\d{3})/.exec(text);
    if (status && allowed.has(Number(status[1]))) return;
    problems.push(`console error: ${text}`);
  });
  page.on('pageerror', (error) => problems.push(`uncaught: ${error.message}`));
  return { problems, allowStatus: (code) => allowed.add(code) };
}

// A test file's teardown: the browser, then the server, whose exit code must be clean
// (sessions left running only slow the shutdown).
export async function closeBrowserAndServer(browser, server) {
  if (browser) await browser.close();
  if (server) {
    const code = await server.stop();
    if (code !== 0) throw new Error(`amsim serve exit code ${code}; output:\n${server.output()}`);
  }
}

// GET a JSON document, asserting 200.
export async function getJson(url) {
  const response = await fetch(url);
  if (response.status !== 200) throw new Error(`GET ${url}: ${response.status} ${await response.text()}`);
  return response.json();
}

// A fresh tab of `browser`, closed when the test `t` ends even if an assertion failed, so
// a failing test leaves no page streaming into the next one; with its console watched.
export async function openPage(browser, t) {
  const page = await browser.context.newPage();
  t.after(async () => {
    if (!page.isClosed()) await page.close();
  });
  return { page, consoleWatch: watchConsole(page) };
}

export function artifactDir() {
  const dir = process.env.AMSIM_ARTIFACTS ?? path.join(repoRoot, 'build/browser-artifacts');
  fs.mkdirSync(dir, { recursive: true });
  return dir;
}

// CPU seconds (user + system) used so far by the chromium of this profile and all its
// child processes (renderer, GPU, utility): what the page costs, whatever else the
// machine is doing.
export function chromiumCpuSeconds(userDataDir) {
  const ticksPerSecond = 100; // USER_HZ on Linux
  const processes = [];
  for (const pid of fs.readdirSync('/proc').filter((name) => /^\d+$/.test(name))) {
    try {
      const stat = fs.readFileSync(`/proc/${pid}/stat`, 'utf8');
      const fields = stat.slice(stat.lastIndexOf(') ') + 2).split(' ');
      const cmdline = fs.readFileSync(`/proc/${pid}/cmdline`, 'utf8');
      processes.push({ pid: Number(pid), ppid: Number(fields[1]), ticks: Number(fields[11]) + Number(fields[12]), ours: cmdline.includes(userDataDir) });
    } catch {
      // the process ended while we looked
    }
  }
  const members = new Set(processes.filter((p) => p.ours).map((p) => p.pid));
  for (let grew = true; grew;) {
    grew = false;
    for (const p of processes) {
      if (!members.has(p.pid) && members.has(p.ppid)) {
        members.add(p.pid);
        grew = true;
      }
    }
  }
  return processes.filter((p) => members.has(p.pid)).reduce((sum, p) => sum + p.ticks, 0) / ticksPerSecond;
}
