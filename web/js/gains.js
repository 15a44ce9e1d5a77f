// The gains part of the forms: the server's gain tables (GET /api/controllers) normalised,
// text inputs parsed into gain values, and the partial gains object a form sends.

import { COORDINATES } from './channels.js';

// GET /api/controllers as [{type, label, gains: [{name, symbol, description, rule,
// per_coordinate, default}]}]. Accepts an array of controllers, an object keyed by type,
// or either wrapped in {"controllers": ...}.
export function normaliseControllers(response) {
  let body = response;
  if (body && !Array.isArray(body) && typeof body === 'object' && body.controllers) body = body.controllers;
  const entries = Array.isArray(body)
    ? body.map((c) => [c.type ?? c.name, c])
    : Object.entries(body ?? {});
  return entries.map(([type, entry]) => {
    const gains = Array.isArray(entry) ? entry : entry.gains ?? [];
    return {
      type: String(type),
      label: (!Array.isArray(entry) && (entry.label || entry.title || entry.description)) || String(type),
      gains: gains.map((g) => ({
        name: g.name,
        symbol: g.symbol ?? g.name,
        description: g.description ?? '',
        rule: g.rule ?? '',
        per_coordinate: Boolean(g.per_coordinate),
        default: g.default,
      })),
    };
  });
}

// A gain value as the text a person edits: one number when all entries are equal.
export function formatGainValue(value) {
  if (Array.isArray(value)) {
    if (value.length > 0 && value.every((v) => v === value[0])) return String(value[0]);
    return value.join(', ');
  }
  return value === undefined || value === null ? '' : String(value);
}

// Parses a gain input. A per-coordinate gain takes one number (all coordinates) or one per
// coordinate in `names` (the vehicle's, 6 + n; the paper's 8 by default), separated by
// commas or spaces. Returns {value} or {error}.
export function parseGainInput(text, perCoordinate, names = COORDINATES) {
  const parts = String(text).trim().split(/[\s,;]+/).filter((p) => p.length > 0);
  if (parts.length === 0) return { error: 'empty' };
  const numbers = parts.map(Number);
  const bad = parts.find((p, i) => !Number.isFinite(numbers[i]));
  if (bad !== undefined) return { error: `"${bad}" is not a number` };
  if (!perCoordinate) {
    if (numbers.length !== 1) return { error: 'expects one number' };
    return { value: numbers[0] };
  }
  if (numbers.length === 1) return { value: numbers[0] };
  if (numbers.length !== names.length) {
    return { error: `expects 1 or ${names.length} numbers (${names.join(', ')}), got ${numbers.length}` };
  }
  return { value: numbers };
}

function sameGain(a, b, count) {
  const arrayA = Array.isArray(a) ? a : null;
  const arrayB = Array.isArray(b) ? b : null;
  if (arrayA || arrayB) {
    const xs = arrayA ?? new Array(count).fill(a);
    const ys = arrayB ?? new Array(count).fill(b);
    return xs.length === ys.length && xs.every((v, i) => v === ys[i]);
  }
  return a === b;
}

// From the form's texts ({name: text}) and the values they started from ({name: value}),
// the partial gains object to send: only gains whose value changed. Errors per gain name.
// `names`: the vehicle's coordinates (parseGainInput).
export function gainPatch(fields, texts, baseline, names = COORDINATES) {
  const patch = {};
  const errors = {};
  for (const field of fields) {
    const text = texts[field.name];
    if (text === undefined) continue;
    const parsed = parseGainInput(text, field.per_coordinate, names);
    if (parsed.error) {
      errors[field.name] = parsed.error;
      continue;
    }
    const start = baseline ? baseline[field.name] : undefined;
    if (start === undefined || !sameGain(parsed.value, start, names.length)) patch[field.name] = parsed.value;
  }
  return { patch, errors };
}
