// What the sessions list asks GET /api/sessions for: the page's query parameters from the
// filters, and the cursors of the pages visited so far (the server pages by keyset, so
// "previous" means going back to a cursor already seen). No DOM: node tests use it.

export const PAGE_SIZE = 50;
export const LISTED_STATES = ['running', 'paused', 'finished', 'stopped', 'diverged', 'failed', 'interrupted'];

// {limit, cursor?, state?, controller?, archived?, q?}: empty filters are left out (the
// server refuses empty values), the search text is trimmed.
export function listParams({ cursor = null, state = '', controller = '', archived = '', search = '' } = {}, limit = PAGE_SIZE) {
  const params = { limit: String(limit) };
  if (cursor) params.cursor = cursor;
  if (state) params.state = state;
  if (controller) params.controller = controller;
  if (archived === 'true' || archived === 'false') params.archived = archived;
  const q = search.trim();
  if (q) params.q = q;
  return params;
}

// The pages visited, newest first: page 0 has no cursor, page n the next_cursor of page n-1.
export function createPager() {
  let cursors = [null];
  return {
    get index() { return cursors.length - 1; },
    get cursor() { return cursors[cursors.length - 1]; },
    get hasPrevious() { return cursors.length > 1; },
    next(nextCursor) { if (nextCursor) cursors.push(nextCursor); },
    previous() { if (cursors.length > 1) cursors.pop(); },
    reset() { cursors = [null]; },
  };
}

// "page 2 · 51–100 of 1234": where a page is, from its index, its length and the total.
export function pageText(index, shown, total, limit = PAGE_SIZE) {
  if (!total) return 'no sessions';
  const first = index * limit + 1;
  const last = index * limit + shown;
  return shown ? `page ${index + 1} · ${first}–${last} of ${total}` : `page ${index + 1} · none of ${total}`;
}

// Calls `fn` once `ms` have passed without another call (the search box).
export function debounce(fn, ms) {
  let timer = null;
  return (...args) => {
    clearTimeout(timer);
    timer = setTimeout(() => fn(...args), ms);
  };
}
