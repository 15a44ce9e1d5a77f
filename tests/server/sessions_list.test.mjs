// GET /api/sessions paging and filters against a real server whose archive holds a few
// hundred runs: with --max-sessions 40, ended sessions leave memory and are listed from the
// archive, while the 40 in memory are archived too and must be listed once. Checks the
// unpaged legacy shape, walking every page by cursor while sessions are created, offset
// paging, each filter against the unpaged list filtered here, and bad parameters.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, api, createSession, waitFor } from './harness.mjs';

const RUNS = 300;
const MAX_IN_MEMORY = 40;
const CONTROLLERS = ['smc', 'anftsmc', 'nftsmc'];
let server;

// A short run (100 steps at the preset's dt) that ends at once; its scenario name and controller vary with `i`.
const shortRun = (i) => ({
  scenario: { preset: 'paper', name: `${i % 2 ? 'Odd' : 'Even'}-case-${i}`, duration: 0.01, controller: { type: CONTROLLERS[i % CONTROLLERS.length] } },
  mode: 'fast',
});

async function createMany(from, count, concurrency = 6) {
  let next = from;
  const ids = [];
  async function worker() {
    while (next < from + count) {
      const i = next++;
      ids.push((await createSession(server, shortRun(i))).id);
    }
  }
  await Promise.all(Array.from({ length: concurrency }, worker));
  return ids;
}

const list = async (query = '') => {
  const r = await api(server, 'GET', `/api/sessions${query}`);
  assert.equal(r.status, 200, `GET /api/sessions${query}: ${JSON.stringify(r.body)}`);
  return r.body;
};

// Every page of a query, following next_cursor; `between` runs before each next page.
async function walk(query, between = async () => {}) {
  const pages = [];
  let page = await list(`?${query}`);
  pages.push(page);
  while (page.next_cursor !== null) {
    assert.equal(typeof page.next_cursor, 'string');
    await between();
    page = await list(`?${query}&cursor=${encodeURIComponent(page.next_cursor)}`);
    pages.push(page);
    assert.ok(pages.length < 1000, 'the walk ends');
  }
  return pages;
}

const newestFirst = (a, b) => b.created_at - a.created_at || (a.id < b.id ? 1 : a.id > b.id ? -1 : 0);

before(async () => {
  server = await startServer(['--max-sessions', String(MAX_IN_MEMORY)]);
  // Probe which controllers the server has, so the runs vary over real ones.
  const known = JSON.stringify((await api(server, 'GET', '/api/controllers')).body);
  for (let i = CONTROLLERS.length - 1; i >= 0; --i) if (!known.includes(`"${CONTROLLERS[i]}"`)) CONTROLLERS.splice(i, 1);
  assert.ok(CONTROLLERS.length >= 2, `controllers: ${known}`);
  await createMany(0, RUNS);
  // Every run ends at once (finished, or diverged: the state is not the point here).
  await waitFor(async () => (await list('?state=running,paused&limit=1')).total === 0, 60000, 'every run to end');
});
after(async () => { await server.stop(); });

test('the unpaged listing keeps its shape: every run once, oldest first, total, next_cursor null', async () => {
  const all = await list();
  assert.ok(Array.isArray(all.sessions));
  assert.equal(all.sessions.length, RUNS);
  assert.equal(all.total, RUNS);
  assert.equal(all.next_cursor, null);
  assert.equal(new Set(all.sessions.map((s) => s.id)).size, RUNS, 'no run listed twice');
  for (let i = 1; i < all.sessions.length; ++i)
    assert.ok(all.sessions[i - 1].created_at <= all.sessions[i].created_at, 'oldest first');
  const archived = all.sessions.filter((s) => s.archived === true).length;
  assert.equal(archived, RUNS - MAX_IN_MEMORY, 'the evicted runs come from the archive');
  for (const s of all.sessions) for (const key of ['id', 'state', 'controller', 'scenario_name', 'mode', 't', 'created_at']) assert.ok(key in s, key);
});

test('cursor paging walks every run once, newest first, while new sessions are created', async () => {
  const before = (await list()).sessions.map((s) => s.id);
  let created = RUNS;
  const added = [];
  const pages = await walk('limit=17', async () => { added.push(...(await createMany(created, 2, 2))); created += 2; });
  const seen = pages.flatMap((p) => p.sessions);
  for (const p of pages.slice(0, -1)) assert.equal(p.sessions.length, 17);
  assert.ok(pages.at(-1).sessions.length >= 1 && pages.at(-1).sessions.length <= 17);
  assert.equal(pages[0].total, before.length);
  const ids = seen.map((s) => s.id);
  assert.equal(new Set(ids).size, ids.length, 'no duplicates');
  assert.deepEqual([...ids].sort(), [...before].sort(), 'no gaps, and nothing created during the walk');
  assert.deepEqual(seen, [...seen].sort(newestFirst), 'newest first by (created_at, id)');
  assert.ok(added.length > 0);
  // A walk now sees the new ones too, in oldest-first order when asked.
  const oldest = (await walk('limit=200&order=oldest')).flatMap((p) => p.sessions.map((s) => s.id));
  assert.equal(oldest.length, before.length + added.length);
  assert.deepEqual(oldest, (await list()).sessions.map((s) => s.id), 'order=oldest pages concatenate to the unpaged list');
});

test('offset paging matches cursor paging', async () => {
  const pages = await walk('limit=25');
  const second = await list('?limit=25&offset=25');
  assert.deepEqual(second.sessions.map((s) => s.id), pages[1].sessions.map((s) => s.id));
  // Deep enough that the archive skips most of the offset itself (40 sessions are live).
  for (const index of [3, 7]) {
    const deep = await list(`?limit=25&offset=${25 * index}`);
    assert.deepEqual(deep.sessions.map((s) => s.id), pages[index].sessions.map((s) => s.id), `offset ${25 * index}`);
    assert.equal(deep.next_cursor === null, index === pages.length - 1);
  }
  const past = await list('?limit=25&offset=100000');
  assert.deepEqual(past.sessions, []);
  assert.equal(past.next_cursor, null);
  assert.equal(past.total, pages[0].total);
  // offset after a cursor skips within what follows it
  const afterCursor = await list(`?limit=5&offset=5&cursor=${pages[0].next_cursor}`);
  assert.deepEqual(afterCursor.sessions.map((s) => s.id), pages[1].sessions.slice(5, 10).map((s) => s.id));
});

test('each filter picks what the full list, filtered here, holds', async () => {
  const all = (await list()).sessions;
  const oneId = all[Math.floor(all.length / 2)].id;
  const cases = [
    ['state=finished', (s) => s.state === 'finished'],
    ['state=diverged,finished', (s) => s.state === 'diverged' || s.state === 'finished'],
    [`controller=${CONTROLLERS[1]}`, (s) => s.controller === CONTROLLERS[1]],
    ['scenario=Odd-case-7', (s) => s.scenario_name === 'Odd-case-7'],
    ['archived=true', (s) => s.archived === true],
    ['archived=false', (s) => s.archived === false],
    ['q=ODD-CASE-1', (s) => s.scenario_name.toLowerCase().includes('odd-case-1')],
    [`q=${encodeURIComponent(oneId.toUpperCase())}`, (s) => s.id.includes(oneId)],
    [`archived=true&controller=${CONTROLLERS[0]}&q=even`, (s) => s.archived && s.controller === CONTROLLERS[0] && s.scenario_name.startsWith('Even')],
  ];
  for (const [query, pick] of cases) {
    const expected = all.filter(pick).sort(newestFirst).map((s) => s.id);
    assert.ok(expected.length > 0, `${query} matches something`);
    const pages = await walk(`${query}&limit=30`);
    assert.equal(pages[0].total, expected.length, `${query}: total`);
    assert.deepEqual(pages.flatMap((p) => p.sessions.map((s) => s.id)), expected, `${query}: pages`);
    const unpaged = await list(`?${query}`);
    assert.equal(unpaged.next_cursor, null);
    assert.deepEqual(unpaged.sessions.map((s) => s.id), [...expected].reverse(), `${query}: unpaged, oldest first`);
  }
  const none = await list('?state=interrupted&limit=10');
  assert.deepEqual(none, { sessions: [], total: 0, next_cursor: null });
});

test('a bad parameter is a 400 naming it', async () => {
  const cases = [
    ['limit=0', 'query.limit'], ['limit=1001', 'query.limit'], ['limit=ten', 'query.limit'], ['limit=-5', 'query.limit'],
    ['offset=-1', 'query.offset'], ['offset=1.5', 'query.offset'], ['cursor=zz', 'query.cursor'], ['cursor=', 'query.cursor'],
    ['order=up', 'query.order'], ['state=bogus', 'query.state'], ['state=finished,', 'query.state'],
    ['archived=yes', 'query.archived'], ['controller=', 'query.controller'], ['scenario=', 'query.scenario'],
    ['page=2', 'query.page'],
  ];
  for (const [query, path] of cases) {
    const r = await api(server, 'GET', `/api/sessions?${query}`);
    assert.equal(r.status, 400, `${query}: ${JSON.stringify(r.body)}`);
    assert.equal(r.body.error.path, path, `${query}: ${JSON.stringify(r.body)}`);
    assert.match(r.body.error.code, /^(invalid|unknown)_query$/);
  }
  assert.equal((await api(server, 'GET', '/api/health')).status, 200, 'the server is still up');
});
