// Recorded samples (GET /api/sessions/{id}/samples?format=json) as columns for plotting.

import { COORDINATES } from './channels.js';

// The sample objects of a samples reply: an array of frames, or {samples: [...]}.
export function sampleList(reply) {
  if (Array.isArray(reply)) return reply;
  if (reply && Array.isArray(reply.samples)) return reply.samples;
  return [];
}

// {t: Float64Array, fields: {xi: [Float64Array x8], ...}} for the named vector fields.
export function samplesToColumns(samples, fieldNames) {
  const n = samples.length;
  const t = new Float64Array(n);
  const fields = Object.fromEntries(fieldNames.map((f) => [f, COORDINATES.map(() => new Float64Array(n))]));
  for (let i = 0; i < n; i++) {
    const s = samples[i];
    t[i] = s.t;
    for (const f of fieldNames) {
      const values = s[f] ?? [];
      const out = fields[f];
      for (let k = 0; k < COORDINATES.length; k++) out[k][i] = typeof values[k] === 'number' ? values[k] : NaN;
    }
  }
  return { t, fields };
}
