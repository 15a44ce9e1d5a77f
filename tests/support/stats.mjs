// Order statistics for the tests' and benchmarks' reports, one definition for all of them:
// the nearest-rank quantile (the smallest value with at least q of the values at or below
// it), so a p99 is a value that was measured, never an interpolation.

export function quantile(values, q) {
  if (!values.length) return null;
  const sorted = Float64Array.from(values).sort();
  return sorted[Math.min(sorted.length - 1, Math.max(0, Math.ceil(q * sorted.length) - 1))];
}

export const median = (values) => quantile(values, 0.5);

// By a loop: Math.max(...values) passes every value as an argument and overflows the call
// stack at a few hundred thousand values (1,000 clients x 60 Hz x 10 s).
export function maxOf(values) {
  let m = -Infinity;
  for (const v of values) if (v > m) m = v;
  return values.length ? m : null;
}

export function minOf(values) {
  let m = Infinity;
  for (const v of values) if (v < m) m = v;
  return values.length ? m : null;
}
