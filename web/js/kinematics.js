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
