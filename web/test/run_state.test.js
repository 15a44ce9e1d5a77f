import { test } from 'node:test';
import assert from 'node:assert/strict';
import {
  archiveStatusText, canReplay, csvQuery, hasEnded, isArchived, isReadOnly, readOnlyNote, recordedSamplesQuery, stateText,
} from '../js/run_state.js';

test('ended states include interrupted; live ones do not', () => {
  for (const state of ['finished', 'stopped', 'diverged', 'failed', 'interrupted']) assert.equal(hasEnded({ state }), true, state);
  for (const state of ['running', 'paused', undefined]) assert.equal(hasEnded({ state }), false, String(state));
  assert.equal(hasEnded(undefined), false);
});

test('archived or ended runs are read only and replayable; live ones are neither', () => {
  assert.equal(isArchived({ archived: true, state: 'finished' }), true);
  assert.equal(isArchived({ archived: false, state: 'finished' }), false);
  assert.equal(isReadOnly({ archived: false, state: 'running' }), false);
  assert.equal(isReadOnly({ archived: false, state: 'stopped' }), true);
  assert.equal(isReadOnly({ archived: true, state: 'interrupted' }), true);
  assert.equal(canReplay({ state: 'paused' }), false);
  assert.equal(canReplay({ archived: true, state: 'interrupted' }), true);
});

test('the read-only note says what kind of run it is and how to run it again', () => {
  assert.equal(readOnlyNote({ archived: true, state: 'finished' }), 'archived run - read only; Replay to run it again');
  assert.equal(readOnlyNote({ archived: false, state: 'stopped' }), 'session stopped - read only; Replay to run it again');
});

test('state text carries the reason when there is one', () => {
  assert.equal(stateText({ state: 'finished' }), 'finished');
  assert.equal(stateText({ state: 'interrupted', reason: 'the server stopped' }), 'interrupted: the server stopped');
});

test('archive status lists state, samples, their step spacing, drops and an error', () => {
  assert.equal(archiveStatusText({ state: 'complete', samples_stored: 3001, samples_dropped: 0, every_steps: 10 }),
    'archive complete · 3001 samples (every 10 steps) · 0 dropped');
  assert.equal(archiveStatusText({ state: 'failed', samples_stored: 5, samples_dropped: 2, every_steps: 1, error: 'disk full' }),
    'archive failed · 5 samples · 2 dropped · error: disk full');
  assert.equal(archiveStatusText(undefined), 'not archived');
});

test('a whole archived run is fetched from the archive, thinned to the point budget', () => {
  const run = { archived: true, archive: { state: 'complete', samples_stored: 60001, every_steps: 10 }, history: { every_steps: 100, retained: 6001 } };
  const query = recordedSamplesQuery(run, 6000);
  assert.deepEqual(query, { source: 'archive', every: 11, format: 'json' });
  assert.ok(Math.ceil(60001 / query.every) <= 6000);
  // Small enough: every archived sample.
  assert.equal(recordedSamplesQuery({ ...run, archive: { ...run.archive, samples_stored: 3001 } }, 6000).every, 1);
  // An interrupted run's archive holds it up to the crash: same source.
  assert.equal(recordedSamplesQuery({ ...run, archive: { ...run.archive, state: 'interrupted' } }, 6000).source, 'archive');
});

test('without a whole archive the history-rate samples are thinned by their count', () => {
  // Ended in memory, archive still writing: the memory ring's count.
  const ended = { archived: false, state: 'finished', archive: { state: 'recording', samples_stored: 900, every_steps: 10 }, history: { every_steps: 100, retained: 9000 } };
  assert.deepEqual(recordedSamplesQuery(ended, 6000), { every: 2, format: 'json' });
  // Archived but the archive failed: its count scaled from the archive's to the history's rate.
  const failed = { archived: true, archive: { state: 'failed', samples_stored: 100000, every_steps: 10 }, history: { every_steps: 100, retained: 1 } };
  assert.deepEqual(recordedSamplesQuery(failed, 6000), { every: 2, format: 'json' });
  // No archive and nothing retained: every sample there is.
  assert.deepEqual(recordedSamplesQuery({ state: 'stopped' }, 6000), { every: 1, format: 'json' });
});

test('CSV export uses every archived sample once the archive holds the run', () => {
  assert.deepEqual(csvQuery({ archive: { state: 'complete' } }), { format: 'csv', source: 'archive' });
  assert.deepEqual(csvQuery({ archive: { state: 'interrupted' } }), { format: 'csv', source: 'archive' });
  assert.deepEqual(csvQuery({ archive: { state: 'recording' } }), { format: 'csv' });
  assert.deepEqual(csvQuery({}), { format: 'csv' });
});
