// What a session description says about the run's life: whether it has ended, whether
// only the archive holds it (read only), and how to fetch its recorded samples. Pure, so
// the sessions list, the live view and the node tests share one reading of it.

import { samplesEvery } from './decimate.js';

// States after which a run never changes again. `interrupted` is the archive's word for a
// run that was live when its server died: it ended too, just without a final state.
export const ENDED_STATES = new Set(['finished', 'stopped', 'diverged', 'failed', 'interrupted']);

export function hasEnded(session) {
  return ENDED_STATES.has(session?.state);
}

// Only the archive holds it: no stream, no controls (the server answers 409).
export function isArchived(session) {
  return session?.archived === true;
}

// A view of a run that cannot change any more: load its samples once, offer no tuning.
export function isReadOnly(session) {
  return isArchived(session) || hasEnded(session);
}

// Replaying reruns a run's scenario and command log; a run still going has no end to replay.
export function canReplay(session) {
  return isReadOnly(session);
}

// "finished", or "interrupted: the server stopped while ..." when the server gave a reason.
export function stateText(session) {
  const state = session?.state ?? '';
  return session?.reason ? `${state}: ${session.reason}` : state;
}

export function readOnlyNote(session) {
  const what = isArchived(session) ? 'archived run' : `session ${session?.state ?? 'ended'}`;
  return `${what} - read only; Replay to run it again`;
}

// "archive complete · 3001 samples (every 10 steps) · 0 dropped", plus the archive's error.
export function archiveStatusText(archive) {
  if (!archive || typeof archive !== 'object') return 'not archived';
  const parts = [`archive ${archive.state ?? 'unknown'}`];
  if (typeof archive.samples_stored === 'number') {
    const every = archive.every_steps > 1 ? ` (every ${archive.every_steps} steps)` : '';
    parts.push(`${archive.samples_stored} samples${every}`);
  }
  if (typeof archive.samples_dropped === 'number') parts.push(`${archive.samples_dropped} dropped`);
  if (archive.error) parts.push(`error: ${archive.error}`);
  return parts.join(' · ');
}

// Query for GET /samples that brings a whole ended run back as at most maxPoints samples.
// The archive keeps a run at archive_hz (usually finer than the in-memory history), so
// when it holds the run whole or up to its interruption, thin that; otherwise (archive
// still writing, failed, or off) thin the history-rate samples, counted from the memory
// ring or, for an archived run, estimated from the archive's count and the two rates.
export function recordedSamplesQuery(session, maxPoints) {
  const archive = session?.archive;
  const stored = typeof archive?.samples_stored === 'number' ? archive.samples_stored : 0;
  if (stored > 0 && (archive.state === 'complete' || archive.state === 'interrupted')) {
    return { source: 'archive', every: samplesEvery(stored, maxPoints), format: 'json' };
  }
  let count = session?.history?.retained ?? 0;
  if (isArchived(session) && stored > 0) {
    const archiveSteps = archive.every_steps > 0 ? archive.every_steps : 1;
    const historySteps = session.history?.every_steps > 0 ? session.history.every_steps : archiveSteps;
    count = Math.ceil((stored * archiveSteps) / historySteps);
  }
  return { every: samplesEvery(Math.max(1, count), maxPoints), format: 'json' };
}

// Where the CSV export of a run comes from: every archived sample once the archive holds
// the run, else what the server retains in memory.
export function csvQuery(session) {
  const state = session?.archive?.state;
  return state === 'complete' || state === 'interrupted' ? { format: 'csv', source: 'archive' } : { format: 'csv' };
}
