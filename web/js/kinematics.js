// Pose of the drawn vehicle from one sample, with the model's conventions (docs/model.md):
// R = Rz(psi) Ry(theta) Rx(phi); joints rotate about their axes (y_B by default) and the
// arm hangs along -z_B at q = 0. Plain arrays so it can be unit-tested without three.js.

// Row-major 3x3 rotation from Z-Y-X Euler angles.
export function rotationZYX(phi, theta, psi) {
  const [cf, sf, ct, st, cp, sp] = [Math.cos(phi), Math.sin(phi), Math.cos(theta), Math.sin(theta), Math.cos(psi), Math.sin(psi)];
  return [
    [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
    [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
    [-st, ct * sf, ct * cf],
  ];
}

// Rotation by angle about a unit axis (Rodrigues).
export function axisAngle(axis, angle) {
  const n = Math.hypot(axis[0], axis[1], axis[2]) || 1;
  const [x, y, z] = [axis[0] / n, axis[1] / n, axis[2] / n];
  const c = Math.cos(angle);
  const s = Math.sin(angle);
  const k = 1 - c;
  return [
    [c + x * x * k, x * y * k - z * s, x * z * k + y * s],
    [y * x * k + z * s, c + y * y * k, y * z * k - x * s],
    [z * x * k - y * s, z * y * k + x * s, c + z * z * k],
  ];
}

export function multiply(a, b) {
  return a.map((row) => [0, 1, 2].map((j) => row[0] * b[0][j] + row[1] * b[1][j] + row[2] * b[2][j]));
}

export function apply(r, v) {
  return r.map((row) => row[0] * v[0] + row[1] * v[1] + row[2] * v[2]);
}

// World positions of joint 1, joint 2 and the arm's tip, and the body rotation, for
// generalized coordinates xi = [x, y, z, phi, theta, psi, q1, q2]. `geometry` has
// lengths [l1, l2] (already scaled for drawing), mount (body frame) and axes [a1, a2].
export function armPose(xi, geometry) {
  const p = [xi[0], xi[1], xi[2]];
  const R = rotationZYX(xi[3], xi[4], xi[5]);
  const R1 = multiply(R, axisAngle(geometry.axes[0], xi[6]));
  const R2 = multiply(R1, axisAngle(geometry.axes[1], xi[7]));
  const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
  const joint1 = add(p, apply(R, geometry.mount));
  const joint2 = add(joint1, apply(R1, [0, 0, -geometry.lengths[0]]));
  const tip = add(joint2, apply(R2, [0, 0, -geometry.lengths[1]]));
  return { position: p, R, joint1, joint2, tip };
}

// Drawing geometry from a scenario's model: a ~0.6 m wide frame makes a 3 cm arm
// invisible, so the arm is scaled up to at least `minArm` metres and the factor reported.
export function drawingGeometry(model, minArm = 0.3) {
  const links = model?.links ?? [];
  const lengths = [0, 1].map((i) => (Number.isFinite(links[i]?.length) ? links[i].length : 0.015));
  const total = lengths[0] + lengths[1];
  const scale = total > 0 && total < minArm ? minArm / total : 1;
  const axes = (model?.joint_axes ?? [[0, 1, 0], [0, 1, 0]]).map((a) => (Array.isArray(a) && a.length === 3 ? a : [0, 1, 0]));
  const mount = Array.isArray(model?.mount_offset) && model.mount_offset.length === 3 ? model.mount_offset : [0, 0, 0];
  return { lengths: lengths.map((l) => l * scale), trueLengths: lengths, scale, axes, mount: mount.map((m) => m * scale) };
}

// ---- Any vehicle, from its description (docs/api.md, "Vehicle description") ----

// A description's row-major 9 numbers as rows.
export function matrixOf(rowMajor) {
  return [rowMajor.slice(0, 3), rowMajor.slice(3, 6), rowMajor.slice(6, 9)];
}

const add3 = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
const scale3 = (v, s) => [v[0] * s, v[1] * s, v[2] * s];

// The world pose {position, R} of every body of `vehicle` at xi (6 + n values), in body
// order: the root at (x, y, z) turned by Rz(psi) Ry(theta) Rx(phi); each other body at its
// parent's pose moved by its origin, then turned about (revolute) or moved along
// (prismatic) its axis by its coordinate. `armScale` stretches the arm about the root's
// frame (every non-root origin translation and prismatic travel), for drawing a small arm
// under a big frame; 1 is the true vehicle.
export function vehiclePoses(vehicle, xi, armScale = 1) {
  const poses = [];
  for (const body of vehicle.bodies) {
    if (body.parent < 0) {
      poses.push({ position: [xi[0], xi[1], xi[2]], R: rotationZYX(xi[3], xi[4], xi[5]) });
      continue;
    }
    const up = poses[body.parent];
    const R0 = multiply(up.R, matrixOf(body.origin.rotation));
    const p0 = add3(up.position, apply(up.R, scale3(body.origin.translation, armScale)));
    const q = xi[body.coordinate];
    if (body.joint === 'prismatic') {
      const n = Math.hypot(...body.axis);
      poses.push({ position: add3(p0, apply(R0, scale3(body.axis, (armScale * q) / n))), R: R0 });
    } else {
      poses.push({ position: p0, R: multiply(R0, axisAngle(body.axis, q)) });
    }
  }
  return poses;
}

// A pose given in a body's frame (a shape's or a merged frame's translation and row-major
// rotation) in the world, from that body's world pose; `scale` stretches the translation
// (the arm's drawing scale for a non-root body, else 1).
export function placeInBody(bodyPose, translation, rotation, scale = 1) {
  return {
    position: add3(bodyPose.position, apply(bodyPose.R, scale3(translation, scale))),
    R: multiply(bodyPose.R, matrixOf(rotation)),
  };
}

// The drawing scale of a body's attachments: the arm's for every body but the root.
export const bodyScale = (body, armScale) => (body === 0 ? 1 : armScale);

// The line segments [from, to] between joints: each body's parent's frame origin to its
// own, and each merged frame's body origin to the frame (a gripper, a camera mount).
export function jointSegments(vehicle, poses, armScale = 1) {
  const segments = vehicle.bodies.slice(1).map((body, k) => [poses[body.parent].position, poses[k + 1].position]);
  for (const frame of vehicle.frames ?? []) {
    const at = placeInBody(poses[frame.body], frame.translation, frame.rotation, bodyScale(frame.body, armScale));
    segments.push([poses[frame.body].position, at.position]);
  }
  return segments;
}

// Radius of a sphere about a shape's centre that holds it.
export function boundingRadius(shape) {
  if (shape.kind === 'box') return 0.5 * Math.hypot(...shape.size);
  if (shape.kind === 'cylinder') return Math.hypot(shape.radius, 0.5 * shape.length);
  return shape.radius;
}

// How far the arm reaches from the root's frame origin at xi = 0: its bodies' and merged
// frames' origins and its shapes (bounding spheres); 0 for a vehicle without an arm.
export function armReach(vehicle) {
  const poses = vehiclePoses(vehicle, new Array(vehicle.coordinates.length).fill(0));
  const norm = (p) => Math.hypot(p[0], p[1], p[2]);
  let reach = 0;
  for (let k = 1; k < poses.length; k++) reach = Math.max(reach, norm(poses[k].position));
  for (const frame of vehicle.frames ?? []) {
    if (frame.body > 0) reach = Math.max(reach, norm(placeInBody(poses[frame.body], frame.translation, frame.rotation).position));
  }
  for (const shape of vehicle.shapes ?? []) {
    if (shape.body > 0) reach = Math.max(reach, norm(placeInBody(poses[shape.body], shape.translation, shape.rotation).position) + boundingRadius(shape));
  }
  return reach;
}

// The arm's drawing scale, as drawingGeometry's for the paper's arm: an arm reaching less
// than `minArm` metres is drawn stretched to reach that far; others at their true size.
export function vehicleArmScale(vehicle, minArm = 0.3) {
  const reach = armReach(vehicle);
  return reach > 0 && reach < minArm ? minArm / reach : 1;
}
