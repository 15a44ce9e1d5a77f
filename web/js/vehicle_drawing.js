// A vehicle drawn from its description (docs/api.md, "Vehicle description"): every shape
// (box, cylinder, sphere) at its body's pose composed with its own, a line per
// joint-to-joint segment, and axes on the root so its heading shows. Posed by forward
// kinematics over the description's bodies (kinematics.js vehiclePoses); an arm much
// smaller than its frame is drawn stretched (vehicleArmScale), as the paper's arm is.

import * as THREE from 'three';
import { formatNumber } from './format.js';
import { bodyScale, boundingRadius, jointSegments, vehicleArmScale, vehiclePoses } from './kinematics.js';

const ROOT_COLOR = 0x333a48;
const ARM_COLORS = [0xd62728, 0xff7f0e];

// Rows of a 3x3 rotation and a translation as a THREE.Matrix4.
function poseMatrix(R, p) {
  const m = new THREE.Matrix4();
  m.set(R[0][0], R[0][1], R[0][2], p[0], R[1][0], R[1][1], R[1][2], p[1], R[2][0], R[2][1], R[2][2], p[2], 0, 0, 0, 1);
  return m;
}

function shapeGeometry(shape) {
  if (shape.kind === 'box') return new THREE.BoxGeometry(...shape.size);
  if (shape.kind === 'sphere') return new THREE.SphereGeometry(shape.radius, 16, 12);
  // URDF's cylinder runs along its z; three.js's along y.
  return new THREE.CylinderGeometry(shape.radius, shape.radius, shape.length, 16).rotateX(Math.PI / 2);
}

function shapeMaterial(shape) {
  if (Array.isArray(shape.rgba)) {
    const [r, g, b, a] = shape.rgba;
    return new THREE.MeshStandardMaterial({ color: new THREE.Color(r, g, b), transparent: a < 1, opacity: a });
  }
  return new THREE.MeshStandardMaterial({ color: shape.body === 0 ? ROOT_COLOR : ARM_COLORS[(shape.body - 1) % ARM_COLORS.length] });
}

export class DescribedVehicleDrawing {
  constructor(scene, vehicle) {
    this.vehicle = vehicle;
    this.armScale = vehicleArmScale(vehicle);
    this.shapes = (vehicle.shapes ?? []).map((shape) => {
      const mesh = new THREE.Mesh(shapeGeometry(shape), shapeMaterial(shape));
      mesh.matrixAutoUpdate = false;
      scene.add(mesh);
      // The shape in its body's frame, the arm's stretched for drawing: constant.
      const s = bodyScale(shape.body, this.armScale);
      const R = [shape.rotation.slice(0, 3), shape.rotation.slice(3, 6), shape.rotation.slice(6, 9)];
      const local = poseMatrix(R, shape.translation.map((v) => v * s)).multiply(new THREE.Matrix4().makeScale(s, s, s));
      return { mesh, body: shape.body, local };
    });
    const segments = vehicle.bodies.length - 1 + (vehicle.frames ?? []).length;
    this.linePositions = new Float32Array(Math.max(1, segments) * 6);
    const lineGeometry = new THREE.BufferGeometry();
    lineGeometry.setAttribute('position', new THREE.BufferAttribute(this.linePositions, 3));
    lineGeometry.setDrawRange(0, segments * 2);
    this.lines = new THREE.LineSegments(lineGeometry, new THREE.LineBasicMaterial({ color: 0x111111 }));
    this.lines.frustumCulled = false;
    scene.add(this.lines);
    // Axes on the root (x red): a box frame is symmetric, its heading is not.
    const rootSize = Math.max(0.15, ...(vehicle.shapes ?? []).filter((s) => s.body === 0).map(boundingRadius));
    this.rootAxes = new THREE.AxesHelper(0.8 * rootSize);
    this.rootAxes.matrixAutoUpdate = false;
    scene.add(this.rootAxes);
  }

  // Poses everything at xi (the vehicle's 6 + n coordinates); returns the root's position.
  pose(xi) {
    const poses = vehiclePoses(this.vehicle, xi, this.armScale);
    const bodyMatrices = poses.map((p) => poseMatrix(p.R, p.position));
    for (const { mesh, body, local } of this.shapes) {
      mesh.matrix.multiplyMatrices(bodyMatrices[body], local);
      mesh.matrixWorldNeedsUpdate = true;
    }
    jointSegments(this.vehicle, poses, this.armScale).forEach(([a, b], i) => {
      this.linePositions.set(a, 6 * i);
      this.linePositions.set(b, 6 * i + 3);
    });
    this.lines.geometry.attributes.position.needsUpdate = true;
    this.rootAxes.matrix.copy(bodyMatrices[0]);
    this.rootAxes.matrixWorldNeedsUpdate = true;
    return poses[0].position;
  }

  // What the view's note says about the drawing's scale ('' at true size).
  scaleNote() {
    return this.armScale > 1 ? `arm drawn ×${formatNumber(this.armScale, 3)}` : '';
  }
}
