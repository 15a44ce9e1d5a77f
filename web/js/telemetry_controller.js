// The live half of the live view, for a running or paused session: its telemetry socket,
// which reconnects while the session can still send something, and its session resource,
// polled once a second. Sample frames go into the ring; events, lost-frame counts and what
// the polling learns go to the view through a few hooks, so this file touches no DOM
// except the header badge.

import { api } from './api.js';
import { PAPER_LAYOUT } from './channels.js';
import { classifyMessage, sampleProblem, storeSample } from './frames.js';
import { formatNumber } from './format.js';
import { sampleList } from './samples.js';
import { ReconnectingStream } from './stream.js';
import { showStatus } from './server_status.js';
import { hasEnded, isArchived } from './run_state.js';
import { appliedTime, marksPlots } from './commands.js';

const REFRESH_MS = 1000;
// A page opened mid-run starts with this much of the server's retained history.
const BACKFILL_SECONDS = 60;

export class TelemetryController {
  // view: {log(text), samplesArrived(), showLostFrames(count), showStateBadge(state),
  // showState(session), showMetrics(metrics), showReadOnly(session), markApplied(t, kind),
  // switchToArchived()}. commands: the CommandFeed that applied commands are reported to.
  // layout: the ring's channels (channels.js channelLayout of the session's vehicle).
  constructor({ id, session, ring, requestedHz, view, commands, layout = PAPER_LAYOUT }) {
    this.id = id;
    this.session = session;
    this.ring = ring;
    this.layout = layout;
    this.view = view;
    this.commands = commands;
    // The stream rate: ?hz= in the page address, else the session's own default.
    this.hz = Number(requestedHz) > 0 ? Number(requestedHz) : session.stream_hz ?? 30;
    this.lostFrames = 0;
    this.closed = false;
    this.endedShown = false;
    this.refreshTimer = null;
    this.stream = new ReconnectingStream(api.streamUrl(id, this.hz), {
      onMessage: (text) => this.receive(text),
      onStatus: (state, text) => showStatus(state, text),
      shouldReconnect: () => this.shouldReconnect(),
    });
  }

  get streaming() {
    return !this.stream.stopped;
  }

  // What happened before the page opened (or while it was away): the newest minute of the
  // server's retained history, thinned to the stream rate, then the live stream on top.
  async start() {
    await backfill(this.ring, this.id, this.session, this.hz, this.layout).catch((e) => this.view.log(`history unavailable: ${e.message}`));
    this.view.samplesArrived();
    this.stream.start();
  }

  // Metrics, state and lateness from the session resource. It goes on after the run ended:
  // that is how the page learns that a restarted server forgot the run (404) or holds it in
  // its archive (switch to the archived view).
  startPolling() {
    // The timer first: a 404 in the first refresh clears it.
    this.refreshTimer = setInterval(() => this.refreshSession(), REFRESH_MS);
    this.refreshSession();
  }

  // The session is gone: no more socket or polling, the page stays as it is.
  stopStreaming() {
    this.stream.stop();
    clearInterval(this.refreshTimer);
  }

  // The view is being replaced: nothing of this one may be touched any more.
  close() {
    this.closed = true;
    this.stopStreaming();
  }

  receive(text) {
    const message = classifyMessage(text, this.layout);
    if (message.kind === 'sample') {
      if (storeSample(this.ring, message.frame, this.layout)) this.view.samplesArrived();
    } else if (message.kind === 'event') this.applyEvent(message.event);
    else this.view.log(`ignored a message: ${message.reason}`);
  }

  applyEvent(event) {
    const { view } = this;
    if (event.type === 'lost') {
      // The server reports this client's running total.
      this.lostFrames = typeof event.lost === 'number' ? event.lost : this.lostFrames;
      view.showLostFrames(this.lostFrames);
      return;
    }
    if (event.type === 'state' && typeof event.state === 'string') {
      view.showStateBadge(event.state);
      view.log(`state → ${event.state} at t = ${formatNumber(event.t)}${event.reason ? `: ${event.reason}` : ''}`);
      if (event.metrics) view.showMetrics(event.metrics);
      if (hasEnded(event)) this.refreshSession();
      return;
    }
    if (event.type === 'command' && event.command) {
      const c = event.command;
      const t = appliedTime(event);
      if (c.status === 'applied' && marksPlots(c)) view.markApplied(t, c.kind);
      this.commands.report(c);
      view.log(`${c.kind} #${c.seq} ${c.status} at t = ${formatNumber(t)}`);
      return;
    }
    view.log(`${event.type}${event.message || event.reason ? `: ${event.message ?? event.reason}` : ''}`);
  }

  // Asked by the stream before each reconnect: only a session that can still send anything
  // is worth one.
  async shouldReconnect() {
    const { id, view } = this;
    try {
      const current = await api.session(id, 3000);
      if (isArchived(current)) {
        // A restarted server that kept the data dir still has the run, in its archive.
        view.log(`session ${id} is now an archived run (${current.state})`);
        view.switchToArchived();
        return false;
      }
      if (hasEnded(current)) {
        showStatus('ok', `stream: ended (session ${current.state})`);
        return false;
      }
      return true;
    } catch (e) {
      if (e.status === 404) {
        showStatus('bad', `session ${id} no longer exists (server restarted?)`);
        view.log(`session ${id} is gone from the server: ${e.message}`);
        return false;
      }
      return true;
    }
  }

  async refreshSession() {
    if (this.closed) return;
    const { id, view } = this;
    try {
      this.session = await api.session(id);
      if (this.closed) return;
      if (isArchived(this.session)) {
        view.switchToArchived();
        return;
      }
      view.showState(this.session);
      if (this.session.metrics) view.showMetrics(this.session.metrics);
      // The stream decides for itself when to stop (it asks before each reconnect): a
      // server shutting down ends its sessions first, and the page must still say that the
      // server went away rather than only that the session ended.
      if (hasEnded(this.session) && !this.endedShown) {
        this.endedShown = true;
        view.showReadOnly(this.session);
      }
    } catch (e) {
      if (e.status === 404) {
        view.showStateBadge('gone');
        showStatus('bad', `session ${id} no longer exists (server restarted?)`);
        this.stopStreaming();
      }
    }
  }
}

async function backfill(ring, id, session, hz, layout) {
  const everySteps = session.history?.every_steps;
  const dt = session.dt;
  if (!(everySteps > 0 && dt > 0 && session.t > 0)) return;
  const historyHz = 1 / (everySteps * dt);
  const every = Math.max(1, Math.round(historyHz / hz));
  const from = Math.max(0, session.t - BACKFILL_SECONDS);
  const reply = await api.samples(id, { from, every, format: 'json' });
  for (const sample of sampleList(reply)) {
    if (!sampleProblem(sample, layout)) storeSample(ring, sample, layout);
  }
}
