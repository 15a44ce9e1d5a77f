// Study progress as it happens: the control socket /api/ws subscribed to every study
// (`study_subscribe` with "*"), reconnecting with the telemetry stream's backoff (it is a
// ReconnectingStream). While the socket is down the page polls instead (onLive(false)
// tells it to), so progress never stops showing just because a proxy dropped the socket.

import { ReconnectingStream } from './stream.js';

export class StudyFeed {
  // handlers: onStudy(event) for each {"type": "study", ...}, onDeleted(id), onLive(bool).
  constructor(url, handlers) {
    this.handlers = handlers;
    this.live = false;
    this.stream = new ReconnectingStream(url, {
      onOpen: (socket) => socket.send(JSON.stringify({ op: 'study_subscribe', id: 'studies', study: '*' })),
      onMessage: (text) => this.message(text),
      // Connecting, dropped or retrying: not live until the server agrees again.
      onStatus: (state) => { if (state !== 'ok') this.setLive(false); },
    });
  }

  start() { this.stream.start(); }

  stop() {
    this.stream.stop();
    this.setLive(false);
  }

  setLive(live) {
    if (this.live === live) return;
    this.live = live;
    this.handlers.onLive?.(live);
  }

  message(text) {
    let message;
    try {
      message = JSON.parse(text);
    } catch {
      return;
    }
    // Live only once the server has agreed: an older server without studies answers with
    // an error, and the page keeps polling.
    if (message.type === 'reply' && message.id === 'studies') this.setLive(true);
    else if (message.type === 'study') this.handlers.onStudy?.(message);
    else if (message.type === 'study_deleted') this.handlers.onDeleted?.(String(message.study));
  }
}
