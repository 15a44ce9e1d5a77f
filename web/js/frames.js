// Turns WebSocket messages into either a stored sample row or an event object. Messages
// that are not well-formed are counted and skipped, never thrown at the render loop.
// `layout` (channels.js channelLayout) is the session's: its vehicle's coordinate count.

import { ADAPTIVE_GAINS, PAPER_LAYOUT, TIME_CHANNEL, VECTOR_FIELDS } from './channels.js';

// Parses one message's text. Returns {kind: 'sample', frame}, {kind: 'event', event} or
// {kind: 'invalid', reason}.
export function classifyMessage(text, layout = PAPER_LAYOUT) {
  let message;
  try {
    message = JSON.parse(text);
  } catch {
    return { kind: 'invalid', reason: 'not JSON' };
  }
  if (message === null || typeof message !== 'object' || Array.isArray(message)) {
    return { kind: 'invalid', reason: 'not a JSON object' };
  }
  if (typeof message.type !== 'string') return { kind: 'invalid', reason: 'no "type"' };
  if (message.type !== 'sample') return { kind: 'event', event: message };
  const problem = sampleProblem(message, layout);
  if (problem) return { kind: 'invalid', reason: problem };
  return { kind: 'sample', frame: message };
}

// Why a sample frame cannot be stored, or null when it can.
export function sampleProblem(frame, layout = PAPER_LAYOUT) {
  if (typeof frame.t !== 'number' || !Number.isFinite(frame.t)) return '"t" is not a finite number';
  const count = layout.coordinates;
  for (const field of VECTOR_FIELDS) {
    const v = frame[field];
    if (!Array.isArray(v) || v.length !== count) return `"${field}" is not an array of ${count} (the vehicle's coordinates)`;
  }
  const c = frame.c_hat;
  if (c !== undefined && (!Array.isArray(c) || c.length !== ADAPTIVE_GAINS.length)) {
    return `"c_hat" is not an array of ${ADAPTIVE_GAINS.length}`;
  }
  return null;
}

// null (the server's JSON for NaN) is stored as NaN so plots show a gap.
function numberOrNaN(v) {
  return typeof v === 'number' ? v : NaN;
}

// Copies a validated sample frame into the ring as one row. Frames that do not advance
// time (duplicates after a reconnect) are skipped; returns whether the row was stored.
export function storeSample(ring, frame, layout = PAPER_LAYOUT) {
  const previous = ring.last(TIME_CHANNEL);
  if (previous !== undefined && !(frame.t > previous)) return false;
  const slot = ring.beginRow();
  ring.set(slot, TIME_CHANNEL, frame.t);
  const count = layout.coordinates;
  for (const field of VECTOR_FIELDS) {
    const values = frame[field];
    const first = layout.channelOf(field, 0);
    for (let k = 0; k < count; k++) ring.set(slot, first + k, numberOrNaN(values[k]));
  }
  const c = frame.c_hat;
  const cHat = layout.channelOf('c_hat', 0);
  for (let k = 0; k < ADAPTIVE_GAINS.length; k++) ring.set(slot, cHat + k, c ? numberOrNaN(c[k]) : 0);
  ring.commit();
  return true;
}
