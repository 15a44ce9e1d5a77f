import { test, mock } from 'node:test';
import assert from 'node:assert/strict';
import { StudyFeed } from '../js/study_feed.js';

// A stand-in for the browser's WebSocket: records what is sent, lets the test open,
// message and close it.
class FakeSocket {
  static made = [];
  constructor(url) {
    this.url = url;
    this.sent = [];
    this.closed = false;
    FakeSocket.made.push(this);
  }
  send(text) { this.sent.push(JSON.parse(text)); }
  close() { this.closed = true; this.onclose?.(); }
  open() { this.onopen?.(); }
  receive(message) { this.onmessage?.({ data: JSON.stringify(message) }); }
}

function feedWithLog() {
  FakeSocket.made = [];
  globalThis.WebSocket = FakeSocket;
  const log = [];
  const feed = new StudyFeed('ws://host/api/ws', {
    onStudy: (event) => log.push(['study', event.study, event.runs_done]),
    onDeleted: (id) => log.push(['deleted', id]),
    onLive: (live) => log.push(['live', live]),
  });
  return { feed, log };
}

test('subscribes to every study and is live once the server agrees', () => {
  const { feed, log } = feedWithLog();
  feed.start();
  const socket = FakeSocket.made[0];
  assert.equal(socket.url, 'ws://host/api/ws');
  socket.open();
  assert.deepEqual(socket.sent, [{ op: 'study_subscribe', id: 'studies', study: '*' }]);
  assert.equal(feed.live, false, 'not before the reply');
  socket.receive({ type: 'reply', id: 'studies', op: 'study_subscribe', result: { study: '*', subscribed: true } });
  assert.equal(feed.live, true);
  socket.receive({ type: 'study', study: 's1', state: 'running', runs_done: 3, runs_total: 9 });
  socket.receive({ type: 'study_deleted', study: 's0' });
  socket.receive({ type: 'sample', session: 'x' });
  socket.onmessage({ data: 'not json' });
  assert.deepEqual(log, [['live', true], ['study', 's1', 3], ['deleted', 's0']]);
  feed.stop();
  assert.equal(socket.closed, true);
  assert.deepEqual(log.at(-1), ['live', false]);
});

test('a server without studies answers an error: the feed stays off (the page polls)', () => {
  const { feed, log } = feedWithLog();
  feed.start();
  const socket = FakeSocket.made[0];
  socket.open();
  socket.receive({ type: 'error', id: 'studies', status: 400, error: { code: 'unknown_op', message: 'unknown op' } });
  assert.equal(feed.live, false);
  assert.deepEqual(log, []);
  feed.stop();
});

test('a dropped socket turns polling on and is reopened with backoff', () => {
  mock.timers.enable({ apis: ['setTimeout'] });
  try {
    const { feed, log } = feedWithLog();
    feed.start();
    const first = FakeSocket.made[0];
    first.open();
    first.receive({ type: 'reply', id: 'studies', result: { subscribed: true } });
    first.onclose();
    assert.deepEqual(log, [['live', true], ['live', false]]);
    assert.equal(FakeSocket.made.length, 1);
    mock.timers.tick(499);
    assert.equal(FakeSocket.made.length, 1, 'not before the first backoff (0.5 s)');
    mock.timers.tick(1);
    assert.equal(FakeSocket.made.length, 2);
    FakeSocket.made[1].onclose();
    mock.timers.tick(999);
    assert.equal(FakeSocket.made.length, 2, 'the second wait doubles');
    mock.timers.tick(1);
    assert.equal(FakeSocket.made.length, 3);
    const third = FakeSocket.made[2];
    third.open();
    assert.deepEqual(third.sent, [{ op: 'study_subscribe', id: 'studies', study: '*' }], 'subscribes again');
    third.receive({ type: 'reply', id: 'studies', result: { subscribed: true } });
    assert.deepEqual(log.at(-1), ['live', true]);
    feed.stop();
    mock.timers.tick(10000);
    assert.equal(FakeSocket.made.length, 3, 'stopped: no reconnect');
  } finally {
    mock.timers.reset();
  }
});
