// The read-only half of the live view, for a run that has ended or that only the archive
// still holds: it cannot change, so its samples and command log are loaded once and nothing
// streams or polls. The view is made read only first (note, Replay, whole-run export).

import { api } from './api.js';
import { PAPER_LAYOUT } from './channels.js';
import { sampleProblem, storeSample } from './frames.js';
import { formatNumber } from './format.js';
import { sampleList } from './samples.js';
import { showStatus } from './server_status.js';
import { isArchived, recordedSamplesQuery } from './run_state.js';
import { appliedTime, marksPlots } from './commands.js';

// Samples loaded at once: a few per pixel to zoom into, well under the ring's capacity.
const RECORDED_POINTS = 6000;

// view: {log(text), samplesArrived(), traceRecorded(), showMetrics(metrics),
// showNoMetrics(text), showReadOnly(session), markApplied(t, kind)}. `layout`: the ring's
// channels (channels.js channelLayout of the session's vehicle).
export async function loadRecordedRun({ id, session, ring, view, layout = PAPER_LAYOUT }) {
  view.showReadOnly(session);
  if (session.metrics) view.showMetrics(session.metrics);
  else view.showNoMetrics(session.state === 'interrupted' ? 'no metrics: the run was interrupted before it could compute them' : 'no metrics recorded');
  const what = isArchived(session) ? 'archived run' : `session ${session.state}`;
  showStatus('warn', `${what}: loading samples`);
  try {
    const loaded = await loadSamples(ring, id, session, layout);
    view.samplesArrived();
    view.traceRecorded();
    showStatus('ok', `${what}: ${loaded} samples (read only)`);
    view.log(`loaded ${loaded} recorded samples`);
  } catch (e) {
    showStatus('bad', `samples unavailable: ${e.message}`);
    view.log(`samples unavailable: ${e.describe ? e.describe() : e.message}`);
  }
  await showCommandLog(id, view).catch((e) => view.log(`command log unavailable: ${e.message}`));
}

// The run's samples, fetched once and thinned to what the ring and the charts hold;
// returns how many were stored.
async function loadSamples(ring, id, session, layout) {
  const reply = await api.samples(id, recordedSamplesQuery(session, RECORDED_POINTS));
  let stored = 0;
  for (const sample of sampleList(reply)) {
    if (!sampleProblem(sample, layout) && storeSample(ring, sample, layout)) stored += 1;
  }
  return stored;
}

// The run's command log: its gain and disturbance changes as plot markers, every command
// in the events.
async function showCommandLog(id, { log, markApplied }) {
  const reply = await api.commands(id);
  const entries = Array.isArray(reply) ? reply : reply?.commands ?? [];
  for (const c of entries) {
    if (marksPlots(c)) markApplied(appliedTime(c), c.kind);
    log(`${c.kind}${c.seq !== undefined ? ` #${c.seq}` : ''}${c.status ? ` ${c.status}` : ''} at t = ${formatNumber(appliedTime(c))}`);
  }
}
