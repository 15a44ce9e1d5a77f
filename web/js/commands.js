// Reading the server's command log entries ({"seq", "kind", "requested_t", "status", "t",
// "step", ...}, docs/api.md). An entry reaches the page bare (GET .../commands), wrapped as
// {"id", "command"} (the PATCH .../gains and .../disturbance replies) and as a `command`
// event on the stream ({"type": "command", "session", "command"}).

// The sim time a command takes or took effect at: its entry's `t` (the frame at `t` is the
// first computed with the change). `requested_t` is only when it was asked for. A wrapper's
// own `t`, where it has one (a state event), is another time, so a nested entry wins.
export function appliedTime(message) {
  if (!message || typeof message !== 'object') return undefined;
  const entry = message.command && typeof message.command === 'object' ? message.command : message;
  return typeof entry.t === 'number' ? entry.t : undefined;
}

// Changes to the controlled system (gains, disturbance) are drawn on the plots; pause,
// resume and stop are not, the state line shows those.
export function marksPlots(entry) {
  return entry?.kind === 'gains' || entry?.kind === 'disturbance';
}

// The command entries the stream has reported, by seq, and who waits for the next ones: a
// tuning reply and the stream's event for the same change arrive in either order, so the
// tuning panel looks here first and else listens.
export class CommandFeed {
  constructor() {
    this.reported = new Map();
    this.listeners = new Set();
  }

  report(entry) {
    this.reported.set(entry.seq, entry);
    this.listeners.forEach((listener) => listener(entry));
  }

  reportedEntry(seq) {
    return this.reported.get(seq);
  }

  // Returns the unsubscribe function.
  subscribe(listener) {
    this.listeners.add(listener);
    return () => this.listeners.delete(listener);
  }
}
