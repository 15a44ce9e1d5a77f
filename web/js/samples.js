// Recorded samples (GET /api/sessions/{id}/samples?format=json) as columns for plotting.

import { COORDINATES } from './channels.js';

// The sample objects of a samples reply: an array of frames, or {samples: [...]}.
export function sampleList(reply) {
  if (Array.isArray(reply)) return reply;
  if (reply && Array.isArray(reply.samples)) return reply.samples;
  return [];
}

// {t: Float64Array, fields: {xi: [Float64Array x count], ...}} for the named vector fields;
// `count` is the vehicle's coordinate count (the paper's 8 by default).
export function samplesToColumns(samples, fieldNames, count = COORDINATES.length) {
  const n = samples.length;
  const t = new Float64Array(n);
  const fields = Object.fromEntries(fieldNames.map((f) => [f, Array.from({ length: count }, () => new Float64Array(n))]));
  for (let i = 0; i < n; i++) {
    const s = samples[i];
    t[i] = s.t;
    for (const f of fieldNames) {
      const values = s[f] ?? [];
      const out = fields[f];
      for (let k = 0; k < count; k++) out[k][i] = typeof values[k] === 'number' ? values[k] : NaN;
    }
  }
  return { t, fields };
}
