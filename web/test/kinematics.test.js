import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { armPose, armReach, boundingRadius, drawingGeometry, jointSegments, placeInBody, vehicleArmScale, vehiclePoses } from '../js/kinematics.js';

// Written by the server's description of the closed-form vehicle (tests/test_vehicle_description.cpp
// checks that this file is exactly what it serves).
const paper = JSON.parse(readFileSync(new URL('./fixtures/paper_vehicle.json', import.meta.url), 'utf8'));

const I9 = [1, 0, 0, 0, 1, 0, 0, 0, 1];

function close(actual, expected, tolerance = 1e-12, what = '') {
  const a = actual.flat(2);
  const e = expected.flat(2);
  assert.equal(a.length, e.length, what);
  a.forEach((v, i) => assert.ok(Math.abs(v - e[i]) <= tolerance, `${what}[${i}]: ${v} vs ${e[i]}`));
}

function coordinates(count) {
  return Array.from({ length: count }, (_, k) => ({ name: `c${k}`, unit: k < 3 ? 'm' : 'rad' }));
}

// A root and one body on a revolute joint about z, its origin 1 m along x_B and turned a
// quarter about x.
const revoluteChain = {
  coordinates: coordinates(7),
  bodies: [
    { name: 'base', parent: -1, joint: 'free', coordinate: -1, axis: [0, 0, 0], origin: { translation: [0, 0, 0], rotation: I9 } },
    { name: 'arm', parent: 0, joint: 'revolute', coordinate: 6, axis: [0, 0, 2], origin: { translation: [1, 0, 0], rotation: [1, 0, 0, 0, 0, -1, 0, 1, 0] } },
  ],
  frames: [],
  shapes: [],
};

test('a revolute two-body chain: poses worked by hand', () => {
  // Base yawed a quarter turn: x_B = +y. Joint frame: Rz(90) Rx(90); the joint turns it a
  // further quarter about its own z.
  const poses = vehiclePoses(revoluteChain, [1, 2, 3, 0, 0, Math.PI / 2, Math.PI / 2]);
  close(poses[0].position, [1, 2, 3]);
  close(poses[0].R, [[0, -1, 0], [1, 0, 0], [0, 0, 1]]);
  close(poses[1].position, [1, 3, 3]);
  // The joint frame Rz(90) Rx(90) has axes x = (0,1,0), y = (0,0,1), z = (1,0,0); a
  // quarter turn about its z takes x to its y and y to minus its x.
  close(poses[1].R, [[0, 0, 1], [0, -1, 0], [1, 0, 0]]);
});

test('a prismatic two-body chain slides along its axis in its joint frame', () => {
  const slide = structuredClone(revoluteChain);
  slide.bodies[1].joint = 'prismatic';
  slide.bodies[1].axis = [0, 3, 0];
  // The joint frame's y is the base's z (Rx(90)); the base is level.
  const poses = vehiclePoses(slide, [0, 0, 0, 0, 0, 0, 0.5]);
  close(poses[1].position, [1, 0, 0.5]);
  close(poses[1].R, [[1, 0, 0], [0, 0, -1], [0, 1, 0]]);
  // Stretched for drawing: origin and travel both.
  close(vehiclePoses(slide, [0, 0, 0, 0, 0, 0, 0.5], 2)[1].position, [2, 0, 1]);
});

test('shapes and frames are placed at their body\'s pose composed with their own', () => {
  const poses = vehiclePoses(revoluteChain, [0, 0, 0, 0, 0, Math.PI / 2, 0]);
  // Body 1: at (0, 1, 0), R = Rz(90) Rx(90). A shape 0.5 along its z lands at +0.5 * (R e_z).
  const placed = placeInBody(poses[1], [0, 0, 0.5], I9);
  close(placed.position, [0.5, 1, 0]);
  close(placed.R, poses[1].R);
  const withFrame = { ...revoluteChain, frames: [{ name: 'tool', body: 1, translation: [0, 0, 0.5], rotation: I9 }] };
  const segments = jointSegments(withFrame, poses);
  close(segments, [[[0, 0, 0], [0, 1, 0]], [[0, 1, 0], [0.5, 1, 0]]]);
});

// The paper vehicle's description poses its arm exactly as armPose does from its model.
test('the paper vehicle\'s description poses its bodies as armPose does', () => {
  const geometry = drawingGeometry({ links: [{ length: 0.015 }, { length: 0.015 }] }, 0);
  let seed = 7;
  const random = () => {
    seed = (seed * 16807) % 2147483647;
    return (seed / 2147483647) * 4 - 2;
  };
  for (let trial = 0; trial < 20; trial++) {
    const xi = Array.from({ length: 8 }, random);
    const expected = armPose(xi, geometry);
    const poses = vehiclePoses(paper, xi);
    close(poses[0].position, expected.position);
    close(poses[0].R, expected.R);
    close(poses[1].position, expected.joint1);
    close(poses[2].position, expected.joint2);
    // The tip: the end of link 2's cylinder, a shape of body 2.
    const link2 = paper.shapes[2];
    const tip = placeInBody(poses[2], [0, 0, 2 * link2.translation[2]], link2.rotation);
    close(tip.position, expected.tip);
  }
});

test('a short arm is stretched for drawing as drawingGeometry stretches it', () => {
  // Link 2's cylinder reaches 3 cm, and its 4 mm radius a little further.
  const reach = armReach(paper);
  close([reach], [0.0225 + boundingRadius(paper.shapes[2])]);
  const scale = vehicleArmScale(paper);
  close([scale], [0.3 / reach]);
  const geometry = drawingGeometry({ links: [{ length: 0.015 * scale }, { length: 0.015 * scale }] }, 0);
  const xi = [0.3, -0.2, 1, 0.1, -0.2, 0.7, 0.9, -1.3];
  const expected = armPose(xi, geometry);
  const poses = vehiclePoses(paper, xi, scale);
  close(poses[1].position, expected.joint1);
  close(poses[2].position, expected.joint2);
  assert.equal(vehicleArmScale(revoluteChain), 1, 'a 1 m arm is drawn as it is');
});

test('bounding radii of the three kinds', () => {
  close([boundingRadius({ kind: 'box', size: [2, 3, 6] })], [3.5]);
  close([boundingRadius({ kind: 'cylinder', radius: 3, length: 8 })], [5]);
  close([boundingRadius({ kind: 'sphere', radius: 0.2 })], [0.2]);
});
