// Thinning of time series for drawing: a plot never needs more points than about two per
// pixel, and the server can thin recorded samples for us with `every`.

// Stride that keeps at most maxPoints of count points (1 keeps everything).
export function strideFor(count, maxPoints) {
  if (!(maxPoints >= 1)) throw new RangeError('maxPoints must be >= 1');
  return count <= maxPoints ? 1 : Math.ceil(count / maxPoints);
}

// Columns (typed arrays of equal length) thinned to at most maxPoints rows by a common
// stride; the last row is always kept so the newest value is on screen. Returns the
// inputs themselves when nothing needs dropping. `scratch` (optional) is an array of
// Float64Arrays reused between calls to avoid allocating every frame.
export function decimateColumns(columns, maxPoints, scratch) {
  const count = columns.length ? columns[0].length : 0;
  if (count <= maxPoints) return columns;
  // Rows 0, s, 2s, ... plus the last: at most maxPoints in all with this stride.
  const stride = maxPoints >= 2 ? Math.ceil((count - 1) / (maxPoints - 1)) : count;
  const kept = Math.floor((count - 1) / stride) + 2;
  return columns.map((column, c) => {
    let out = scratch && scratch[c];
    if (!out || out.buffer.byteLength < kept * 8) {
      out = new Float64Array(Math.max(kept, 1024));
      if (scratch) scratch[c] = out;
    }
    let j = 0;
    for (let i = 0; i < count; i += stride) out[j++] = column[i];
    if ((count - 1) % stride !== 0) out[j++] = column[count - 1];
    return out.subarray(0, j);
  });
}

// `every` for GET /samples so a run of `steps` recorded samples comes back as about
// maxPoints points.
export function samplesEvery(steps, maxPoints) {
  return strideFor(Math.max(1, Math.floor(steps)), maxPoints);
}
