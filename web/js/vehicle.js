// A session's vehicle description (docs/api.md, "Vehicle description"): where it is in a
// session's or a scenario's JSON, its coordinates (the paper's 8 without one), and the
// checks that tell which field of it is wrong before anything draws from it.

import { COORDINATES, COORDINATE_UNITS, MAX_COORDINATES, MIN_COORDINATES } from './channels.js';

export const PAPER_COORDINATES = Object.freeze(COORDINATES.map((name, k) => Object.freeze({ name, unit: COORDINATE_UNITS[k] })));

// The description in a session (its own `vehicle`, or its scenario's) or in a scenario;
// null when there is none.
export function vehicleOf(source) {
  const v = source?.vehicle ?? source?.scenario?.vehicle;
  return v === undefined || v === null ? null : v;
}

const isNumber = (v) => typeof v === 'number' && Number.isFinite(v);
const isVector = (v, n) => Array.isArray(v) && v.length === n && v.every(isNumber);

function coordinatesProblem(coordinates) {
  if (!Array.isArray(coordinates)) return 'vehicle.coordinates is not an array';
  if (coordinates.length < MIN_COORDINATES || coordinates.length > MAX_COORDINATES) {
    return `vehicle.coordinates has ${coordinates.length} entries, not ${MIN_COORDINATES} to ${MAX_COORDINATES}`;
  }
  for (let k = 0; k < coordinates.length; k++) {
    const c = coordinates[k];
    if (!c || typeof c.name !== 'string' || c.name === '') return `vehicle.coordinates.${k}.name is not a non-empty string`;
    if (typeof c.unit !== 'string') return `vehicle.coordinates.${k}.unit is not a string`;
  }
  const names = coordinates.map((c) => c.name);
  const twice = names.find((name, k) => names.indexOf(name) !== k);
  if (twice !== undefined) return `vehicle.coordinates names "${twice}" twice`;
  return null;
}

function poseProblem(where, translation, rotation) {
  if (!isVector(translation, 3)) return `${where}.translation is not 3 numbers`;
  if (!isVector(rotation, 9)) return `${where}.rotation is not 9 numbers (row-major)`;
  return null;
}

function bodiesProblem(bodies, coordinateCount) {
  if (!Array.isArray(bodies) || bodies.length === 0) return 'vehicle.bodies is not a non-empty array';
  const used = new Set();
  for (let k = 0; k < bodies.length; k++) {
    const b = bodies[k];
    const where = `vehicle.bodies.${k}`;
    if (!b || typeof b !== 'object') return `${where} is not an object`;
    if (k === 0) {
      if (b.parent !== -1) return `${where}.parent is not -1 (body 0 is the root)`;
      if (b.joint !== 'free') return `${where}.joint is not "free" (body 0 is the root)`;
    } else {
      if (!Number.isInteger(b.parent) || b.parent < 0 || b.parent >= k) return `${where}.parent is not the index of an earlier body`;
      if (b.joint !== 'revolute' && b.joint !== 'prismatic') return `${where}.joint is not "revolute" or "prismatic"`;
      if (!Number.isInteger(b.coordinate) || b.coordinate < 6 || b.coordinate >= coordinateCount) {
        return `${where}.coordinate is not an arm coordinate's index (6 to ${coordinateCount - 1})`;
      }
      if (used.has(b.coordinate)) return `${where}.coordinate ${b.coordinate} moves another body too`;
      used.add(b.coordinate);
      if (!isVector(b.axis, 3) || Math.hypot(...b.axis) === 0) return `${where}.axis is not a non-zero 3-vector`;
    }
    const origin = b.origin;
    if (!origin || typeof origin !== 'object') return `${where}.origin is not an object`;
    const problem = poseProblem(`${where}.origin`, origin.translation, origin.rotation);
    if (problem) return problem;
  }
  if (used.size !== coordinateCount - 6) return `vehicle.bodies move ${used.size} arm coordinates, vehicle.coordinates has ${coordinateCount - 6}`;
  return null;
}

const SHAPE_SIZES = {
  box: (s) => isVector(s.size, 3) && s.size.every((v) => v > 0),
  cylinder: (s) => isNumber(s.radius) && s.radius > 0 && isNumber(s.length) && s.length > 0,
  sphere: (s) => isNumber(s.radius) && s.radius > 0,
};

function attachedProblem(list, what, bodyCount) {
  if (list === undefined) return null;
  if (!Array.isArray(list)) return `vehicle.${what} is not an array`;
  for (let k = 0; k < list.length; k++) {
    const s = list[k];
    const where = `vehicle.${what}.${k}`;
    if (!s || typeof s !== 'object') return `${where} is not an object`;
    if (!Number.isInteger(s.body) || s.body < 0 || s.body >= bodyCount) return `${where}.body is not a body's index`;
    const problem = poseProblem(where, s.translation, s.rotation);
    if (problem) return problem;
    if (what !== 'shapes') continue;
    const sized = SHAPE_SIZES[s.kind];
    if (!sized) return `${where}.kind is not "box", "cylinder" or "sphere"`;
    if (!sized(s)) return `${where} has no positive ${s.kind === 'box' ? 'size' : s.kind === 'cylinder' ? 'radius and length' : 'radius'}`;
    if (s.rgba !== undefined && !(isVector(s.rgba, 4) && s.rgba.every((v) => v >= 0 && v <= 1))) return `${where}.rgba is not 4 numbers in [0, 1]`;
  }
  return null;
}

// Why `vehicle` cannot be used, naming the field ("vehicle.bodies.2.parent ..."), or null.
export function vehicleProblem(vehicle) {
  if (!vehicle || typeof vehicle !== 'object' || Array.isArray(vehicle)) return 'vehicle is not an object';
  return coordinatesProblem(vehicle.coordinates) ??
    bodiesProblem(vehicle.bodies, vehicle.coordinates.length) ??
    attachedProblem(vehicle.frames, 'frames', vehicle.bodies.length) ??
    attachedProblem(vehicle.shapes, 'shapes', vehicle.bodies.length);
}

// The coordinates [{name, unit}] of a session or scenario: its vehicle's, or the paper's 8.
// Throws an Error naming the field when the description is malformed.
export function coordinatesOf(source) {
  const vehicle = vehicleOf(source);
  if (!vehicle) return PAPER_COORDINATES;
  const problem = vehicleProblem(vehicle);
  if (problem) throw new Error(`the session's vehicle description is malformed: ${problem}`);
  return vehicle.coordinates.map(({ name, unit }) => ({ name, unit }));
}

// The coordinates' names, never throwing: the paper's when the description is malformed
// (for labels that must not break a page, such as a session list).
export function coordinateNamesOf(source) {
  try {
    return coordinatesOf(source).map((c) => c.name);
  } catch {
    return COORDINATES;
  }
}
