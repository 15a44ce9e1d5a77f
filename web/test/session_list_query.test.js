import { test } from 'node:test';
import assert from 'node:assert/strict';
import { createPager, debounce, listParams, pageText, PAGE_SIZE } from '../js/session_list_query.js';

test('list parameters leave out empty filters and trim the search', () => {
  assert.deepEqual(listParams(), { limit: String(PAGE_SIZE) });
  assert.deepEqual(listParams({ cursor: 'ab', state: 'finished', controller: 'smc', archived: 'true', search: '  Odd ' }, 20),
    { limit: '20', cursor: 'ab', state: 'finished', controller: 'smc', archived: 'true', q: 'Odd' });
  assert.deepEqual(listParams({ archived: 'maybe', search: '   ' }), { limit: String(PAGE_SIZE) });
  assert.equal(new URLSearchParams(listParams({ search: 'a&b' })).toString(), `limit=${PAGE_SIZE}&q=a%26b`);
});

test('the pager goes forward by next_cursor and back to cursors seen', () => {
  const pager = createPager();
  assert.equal(pager.cursor, null);
  assert.equal(pager.hasPrevious, false);
  pager.next('c1');
  pager.next('c2');
  assert.equal(pager.index, 2);
  assert.equal(pager.cursor, 'c2');
  pager.previous();
  assert.equal(pager.cursor, 'c1');
  pager.next(null);  // the last page has no next
  assert.equal(pager.cursor, 'c1');
  pager.reset();
  assert.equal(pager.index, 0);
  pager.previous();
  assert.equal(pager.cursor, null);
});

test('page text says where the page is in the total', () => {
  assert.equal(pageText(0, 50, 1234), 'page 1 · 1–50 of 1234');
  assert.equal(pageText(24, 34, 1234), 'page 25 · 1201–1234 of 1234');
  assert.equal(pageText(0, 0, 0), 'no sessions');
  assert.equal(pageText(3, 0, 10), 'page 4 · none of 10');
});

test('debounce calls once after the quiet time', async () => {
  const calls = [];
  const f = debounce((v) => calls.push(v), 30);
  f(1); f(2); f(3);
  await new Promise((r) => setTimeout(r, 80));
  assert.deepEqual(calls, [3]);
});
