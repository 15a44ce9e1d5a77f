// A fixed-capacity columnar ring buffer of numbers. Every value is written twice (at i and
// i + capacity) so the newest n rows of any column are one contiguous Float64Array view:
// plotting a window needs no copying and nothing is allocated per sample.

export class ColumnRing {
  constructor(channelCount, capacity) {
    if (!(Number.isInteger(channelCount) && channelCount > 0)) throw new RangeError('channelCount must be a positive integer');
    if (!(Number.isInteger(capacity) && capacity > 0)) throw new RangeError('capacity must be a positive integer');
    this.channelCount = channelCount;
    this.capacity = capacity;
    this.columns = Array.from({ length: channelCount }, () => new Float64Array(2 * capacity));
    this.written = 0; // rows ever pushed; the buffer holds min(written, capacity)
  }

  get length() {
    return Math.min(this.written, this.capacity);
  }

  clear() {
    this.written = 0;
  }

  // Starts a row and returns its slot; fill it with set(slot, channel, value) and finish
  // with commit(). Split so a frame can be copied field by field without a temporary row.
  beginRow() {
    return this.written % this.capacity;
  }

  set(slot, channel, value) {
    const column = this.columns[channel];
    column[slot] = value;
    column[slot + this.capacity] = value;
  }

  commit() {
    this.written += 1;
  }

  pushRow(values) {
    const slot = this.beginRow();
    for (let c = 0; c < this.channelCount; c++) this.set(slot, c, values[c]);
    this.commit();
  }

  // Value of `channel` at logical row i (0 = oldest held row).
  at(channel, i) {
    const n = this.length;
    if (i < 0 || i >= n) return undefined;
    return this.columns[channel][this.firstOffset() + i];
  }

  last(channel) {
    return this.length === 0 ? undefined : this.at(channel, this.length - 1);
  }

  // Offset in the doubled storage of the oldest held row.
  firstOffset() {
    const end = (this.written % this.capacity) + this.capacity;
    return end - this.length;
  }

  // Contiguous view of logical rows [from, to) of one column (no copy).
  view(channel, from = 0, to = this.length) {
    const n = this.length;
    const a = Math.max(0, Math.min(from, n));
    const b = Math.max(a, Math.min(to, n));
    const base = this.firstOffset();
    return this.columns[channel].subarray(base + a, base + b);
  }

  // First logical row whose value in `channel` is >= value; the column must be
  // non-decreasing (the time column is).
  lowerBound(channel, value) {
    let lo = 0;
    let hi = this.length;
    const column = this.columns[channel];
    const base = this.firstOffset();
    while (lo < hi) {
      const mid = (lo + hi) >>> 1;
      if (column[base + mid] < value) lo = mid + 1;
      else hi = mid;
    }
    return lo;
  }
}
