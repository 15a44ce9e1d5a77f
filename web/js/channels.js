// The telemetry frame's layout as flat channels, shared by the ring buffer, the plots,
// the 3D view and the CSV/compare code so every part agrees on column numbers.

export const COORDINATES = ['x', 'y', 'z', 'phi', 'theta', 'psi', 'q1', 'q2'];
export const COORDINATE_UNITS = ['m', 'm', 'm', 'rad', 'rad', 'rad', 'rad', 'rad'];

// Per-coordinate vector fields of a sample frame, in the order they are stored.
export const VECTOR_FIELDS = ['xi', 'xi_dot', 'xi_ref', 'e', 'u', 'f_hat', 'f', 's'];
export const ADAPTIVE_GAINS = ['c1', 'c2', 'c3'];

export const TIME_CHANNEL = 0;
export const CHANNEL_COUNT = 1 + VECTOR_FIELDS.length * COORDINATES.length + ADAPTIVE_GAINS.length;

// Column of field `field` (one of VECTOR_FIELDS, or 'c_hat') at coordinate `index`.
export function channelOf(field, index) {
  if (field === 't') return TIME_CHANNEL;
  if (field === 'c_hat') {
    if (index < 0 || index >= ADAPTIVE_GAINS.length) throw new RangeError(`c_hat has no index ${index}`);
    return 1 + VECTOR_FIELDS.length * COORDINATES.length + index;
  }
  const f = VECTOR_FIELDS.indexOf(field);
  if (f < 0) throw new RangeError(`unknown frame field ${field}`);
  if (index < 0 || index >= COORDINATES.length) throw new RangeError(`${field} has no index ${index}`);
  return 1 + f * COORDINATES.length + index;
}
