// The telemetry frame's layout as flat channels, shared by the ring buffer, the plots,
// the 3D view and the CSV/compare code so every part agrees on column numbers. A vehicle
// has 6 + n coordinates (docs/api.md, "Vehicle description"); the layout is a function of
// that count, and for the paper's 8 it is the layout every recorded run was stored in.

// The paper's vehicle: what a session without a `vehicle` description has.
export const COORDINATES = ['x', 'y', 'z', 'phi', 'theta', 'psi', 'q1', 'q2'];
export const COORDINATE_UNITS = ['m', 'm', 'm', 'rad', 'rad', 'rad', 'rad', 'rad'];

// Per-coordinate vector fields of a sample frame, in the order they are stored.
export const VECTOR_FIELDS = ['xi', 'xi_dot', 'xi_ref', 'e', 'u', 'f_hat', 'f', 's'];
export const ADAPTIVE_GAINS = ['c1', 'c2', 'c3'];

export const TIME_CHANNEL = 0;

// The six base coordinates and up to 14 arm joints (sim::kMaxCoordinates).
export const MIN_COORDINATES = 6;
export const MAX_COORDINATES = 20;

// Channels for `count` coordinates: time, then each vector field's `count` values, then
// the adaptive gains. {coordinates, channelCount, channelOf(field, index)}.
export function channelLayout(count) {
  if (!Number.isInteger(count) || count < MIN_COORDINATES || count > MAX_COORDINATES) {
    throw new RangeError(`a vehicle has ${MIN_COORDINATES} to ${MAX_COORDINATES} coordinates, not ${count}`);
  }
  const cHatFirst = 1 + VECTOR_FIELDS.length * count;
  return Object.freeze({
    coordinates: count,
    channelCount: cHatFirst + ADAPTIVE_GAINS.length,
    // Column of field `field` (one of VECTOR_FIELDS, 't' or 'c_hat') at coordinate `index`.
    channelOf(field, index) {
      if (field === 't') return TIME_CHANNEL;
      if (field === 'c_hat') {
        if (!(index >= 0 && index < ADAPTIVE_GAINS.length)) throw new RangeError(`c_hat has no index ${index}`);
        return cHatFirst + index;
      }
      const f = VECTOR_FIELDS.indexOf(field);
      if (f < 0) throw new RangeError(`unknown frame field ${field}`);
      if (!(index >= 0 && index < count)) throw new RangeError(`${field} has no index ${index}`);
      return 1 + f * count + index;
    },
  });
}

// The paper vehicle's layout (8 coordinates).
export const PAPER_LAYOUT = channelLayout(COORDINATES.length);
export const CHANNEL_COUNT = PAPER_LAYOUT.channelCount;
export const channelOf = PAPER_LAYOUT.channelOf;
