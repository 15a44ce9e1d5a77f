// The disturbance as edited in a form: a JSON array of terms (docs/scenario.md), checked
// for syntax here; the server checks the rest and names the offending field.

export const DISTURBANCE_TEMPLATES = {
  none: [],
  constant: { type: 'constant', amplitude: [0.5, 0.5, 0.5, 0, 0, 0, 0, 0] },
  sinusoid: { type: 'sinusoid', amplitude: 1, omega: 0.5, phase: 0 },
  step: { type: 'step', amplitude: [1, 0, 0, 0, 0, 0, 0, 0], start: 2, end: 4 },
  gust: { type: 'gust', amplitude: [0.5, 0.5, 0.5, 0, 0, 0, 0, 0], correlation_time: 0.5, seed: 1 },
};

// Parses the editor text into an array of terms. Returns {value} or {error}.
export function parseDisturbanceText(text) {
  const trimmed = String(text).trim();
  if (trimmed === '') return { value: [] };
  let value;
  try {
    value = JSON.parse(trimmed);
  } catch (e) {
    return { error: `not valid JSON: ${e.message}` };
  }
  if (value && !Array.isArray(value) && typeof value === 'object' && Array.isArray(value.terms)) value = value.terms;
  if (!Array.isArray(value)) return { error: 'expects a JSON array of terms, e.g. [{"type": "constant", "amplitude": 1}]' };
  const untyped = value.findIndex((term) => !term || typeof term !== 'object' || typeof term.type !== 'string');
  if (untyped >= 0) return { error: `term ${untyped} needs a "type" (constant, sinusoid, step, gust)` };
  return { value };
}

// Text of an array of terms with one term per line, compact enough for a small textarea.
export function formatDisturbance(terms) {
  if (!Array.isArray(terms) || terms.length === 0) return '[]';
  return `[\n${terms.map((t) => `  ${JSON.stringify(t)}`).join(',\n')}\n]`;
}

// The editor text with one more term appended (or emptied for 'none').
export function appendTemplate(text, name) {
  const template = DISTURBANCE_TEMPLATES[name];
  if (!template) throw new RangeError(`no disturbance template ${name}`);
  if (Array.isArray(template)) return formatDisturbance(template);
  const parsed = parseDisturbanceText(text);
  const terms = parsed.value ?? [];
  return formatDisturbance([...terms, template]);
}
