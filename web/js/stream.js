// One session's telemetry socket that reconnects by itself: backoff doubling from 0.5 s
// to 5 s, and a status callback the page shows so people know when data is stale.

export function backoffDelay(attempt) {
  return Math.min(5000, 500 * 2 ** Math.max(0, attempt - 1));
}

export class ReconnectingStream {
  // handlers: onMessage(text), onStatus(state, text), onOpen(socket)? (e.g. to subscribe),
  // shouldReconnect()? -> Promise<bool> (asked before each retry; false ends the stream,
  // e.g. the session is gone; without it, it always reconnects).
  constructor(url, handlers) {
    this.url = url;
    this.handlers = handlers;
    this.socket = null;
    this.attempt = 0;
    this.stopped = false;
    this.timer = null;
  }

  start() {
    this.stopped = false;
    this.open();
  }

  stop() {
    this.stopped = true;
    clearTimeout(this.timer);
    if (this.socket) this.socket.close();
  }

  open() {
    this.handlers.onStatus('warn', this.attempt ? `stream: reconnecting (attempt ${this.attempt})` : 'stream: connecting');
    let socket;
    try {
      socket = new WebSocket(this.url);
    } catch {
      this.scheduleRetry();  // a URL the browser refuses outright: retried like a drop
      return;
    }
    this.socket = socket;
    socket.onopen = () => {
      this.attempt = 0;
      this.handlers.onStatus('ok', 'stream: live');
      this.handlers.onOpen?.(socket);
    };
    socket.onmessage = (event) => {
      if (typeof event.data === 'string') this.handlers.onMessage(event.data);
    };
    // Errors always precede a close; the close handler does the work.
    socket.onerror = () => {};
    socket.onclose = () => {
      if (this.socket !== socket || this.stopped) return;
      this.socket = null;
      this.scheduleRetry();
    };
  }

  async scheduleRetry() {
    this.attempt += 1;
    const delay = backoffDelay(this.attempt);
    this.handlers.onStatus('bad', `stream: disconnected, retrying in ${(delay / 1000).toFixed(1)} s`);
    this.timer = setTimeout(async () => {
      if (this.stopped) return;
      if (!this.handlers.shouldReconnect) {
        this.open();
        return;
      }
      let again = true;
      try {
        again = await this.handlers.shouldReconnect();
      } catch {
        again = true; // server unreachable: keep trying
      }
      if (this.stopped) return;
      if (again) this.open();
      else this.stopped = true;
    }, delay);
  }
}
