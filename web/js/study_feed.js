// Study progress as it happens: the control socket /api/ws subscribed to every study
// (`study_subscribe` with "*"), reconnecting with the telemetry stream's backoff. While the
// socket is down the page polls instead (onLive(false) tells it to), so progress never
// stops showing just because a proxy dropped the socket.

import { backoffDelay } from './stream.js';

export class StudyFeed {
  // handlers: onStudy(event) for each {"type": "study", ...}, onDeleted(id), onLive(bool).
  constructor(url, handlers) {
    this.url = url;
    this.handlers = handlers;
    this.socket = null;
    this.attempt = 0;
    this.stopped = false;
    this.timer = null;
    this.live = false;
  }

  start() {
    this.stopped = false;
    this.open();
  }

  stop() {
    this.stopped = true;
    clearTimeout(this.timer);
    if (this.socket) this.socket.close();
    this.setLive(false);
  }

  setLive(live) {
    if (this.live === live) return;
    this.live = live;
    this.handlers.onLive?.(live);
  }

  open() {
    let socket;
    try {
      socket = new WebSocket(this.url);
    } catch {
      this.retry();
      return;
    }
    this.socket = socket;
    socket.onopen = () => {
      socket.send(JSON.stringify({ op: 'study_subscribe', id: 'studies', study: '*' }));
    };
    socket.onmessage = (event) => {
      if (typeof event.data !== 'string') return;
      let message;
      try {
        message = JSON.parse(event.data);
      } catch {
        return;
      }
      if (message.type === 'reply' && message.id === 'studies') {
        // Live only once the server has agreed: an older server without studies answers
        // with an error, and the page keeps polling.
        this.attempt = 0;
        this.setLive(true);
      } else if (message.type === 'study') this.handlers.onStudy?.(message);
      else if (message.type === 'study_deleted') this.handlers.onDeleted?.(String(message.study));
    };
    socket.onerror = () => {};
    socket.onclose = () => {
      if (this.socket !== socket) return;
      this.socket = null;
      this.setLive(false);
      if (!this.stopped) this.retry();
    };
  }

  retry() {
    this.attempt += 1;
    this.timer = setTimeout(() => {
      if (!this.stopped) this.open();
    }, backoffDelay(this.attempt));
  }
}
