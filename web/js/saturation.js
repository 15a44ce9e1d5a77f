// Actuator saturation for the input plot: the scenario's limits as one number per
// coordinate (Infinity where an input has none), and the stretches of time during which
// some input sits at its limit (the engine clips to the limit exactly, so |u| >= limit
// marks them).

// `actuators.limits` of a scenario: null (none), one number, or one value per coordinate
// with null for none; `count` is the vehicle's coordinate count (the paper's 8 by default).
export function actuatorLimits(scenario, count = 8) {
  const limits = scenario?.actuators?.limits;
  if (limits === null || limits === undefined) return new Array(count).fill(Infinity);
  if (typeof limits === 'number') return new Array(count).fill(limits);
  return Array.from({ length: count }, (_, i) => (typeof limits[i] === 'number' ? limits[i] : Infinity));
}

export function hasLimits(limits) {
  return limits.some((l) => Number.isFinite(l));
}

// [[t_start, t_end], ...]: the runs of consecutive samples at which any input is at its
// limit. `times` and each of `inputs` (one column per coordinate) are index-aligned arrays.
export function saturatedIntervals(times, inputs, limits) {
  const out = [];
  let start = null;
  let last = null;
  for (let k = 0; k < times.length; k += 1) {
    let saturated = false;
    for (let i = 0; i < limits.length && !saturated; i += 1) {
      const u = inputs[i]?.[k];
      saturated = Number.isFinite(limits[i]) && u !== null && u !== undefined && Math.abs(u) >= limits[i];
    }
    if (saturated) {
      if (start === null) start = times[k];
      last = times[k];
    } else if (start !== null) {
      out.push([start, last]);
      start = null;
    }
  }
  if (start !== null) out.push([start, last]);
  return out;
}
