// The 3D view: the vehicle posed from the newest sample, the reference position as a
// marker and a trail of past positions. World frame z up, like the model. A session with a
// vehicle description is drawn from it (vehicle_drawing.js); without one, the paper's
// quadrotor and two-link arm are drawn as the dashboard always drew them.

import * as THREE from 'three';
import { formatNumber } from './format.js';
import { PAPER_LAYOUT, TIME_CHANNEL } from './channels.js';
import { armPose, drawingGeometry } from './kinematics.js';
import { DescribedVehicleDrawing } from './vehicle_drawing.js';

const TRAIL_POINTS = 2000;

// null without WebGL, else {software}: whether it is a CPU renderer (SwiftShader,
// llvmpipe), where antialiasing costs more than it is worth.
export function webglSupport() {
  try {
    const canvas = document.createElement('canvas');
    const gl = canvas.getContext('webgl2') || canvas.getContext('webgl');
    if (!gl) return null;
    const info = gl.getExtension('WEBGL_debug_renderer_info');
    const renderer = info ? String(gl.getParameter(info.UNMASKED_RENDERER_WEBGL)) : '';
    gl.getExtension('WEBGL_lose_context')?.loseContext();
    return { software: /swiftshader|llvmpipe|software/i.test(renderer) };
  } catch {
    return null;
  }
}

function rotationMatrix4(R) {
  const m = new THREE.Matrix4();
  m.set(R[0][0], R[0][1], R[0][2], 0, R[1][0], R[1][1], R[1][2], 0, R[2][0], R[2][1], R[2][2], 0, 0, 0, 0, 1);
  return m;
}

// A link as a cylinder from `a` to `b`.
function placeLink(mesh, a, b) {
  const start = new THREE.Vector3(...a);
  const end = new THREE.Vector3(...b);
  const length = start.distanceTo(end);
  mesh.position.copy(start).add(end).multiplyScalar(0.5);
  mesh.scale.set(1, Math.max(length, 1e-6), 1);
  mesh.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), end.sub(start).normalize());
}

// The paper's vehicle from its scenario's model parameters: a quadrotor frame with rotors
// and the two links as cylinders between joint 1, joint 2 and the tip.
class PaperVehicleDrawing {
  constructor(scene, model) {
    this.geometry = drawingGeometry(model);
    this.body = buildBody();
    scene.add(this.body);
    const linkMaterial = new THREE.MeshStandardMaterial({ color: 0xd62728 });
    const linkShape = new THREE.CylinderGeometry(0.015, 0.015, 1, 12);
    this.links = [new THREE.Mesh(linkShape, linkMaterial), new THREE.Mesh(linkShape, new THREE.MeshStandardMaterial({ color: 0xff7f0e }))];
    for (const link of this.links) scene.add(link);
  }

  // Poses the drawing at xi (8 coordinates); returns the body's position.
  pose(xi) {
    const pose = armPose(xi, this.geometry);
    const m = rotationMatrix4(pose.R);
    m.setPosition(...pose.position);
    this.body.matrix.copy(m);
    this.body.matrixWorldNeedsUpdate = true;
    placeLink(this.links[0], pose.joint1, pose.joint2);
    placeLink(this.links[1], pose.joint2, pose.tip);
    return pose.position;
  }

  scaleNote() {
    const g = this.geometry;
    return g.scale > 1 ? `arm drawn ×${formatNumber(g.scale, 3)} (links ${g.trueLengths.map((l) => `${l * 1000} mm`).join(', ')})` : '';
  }
}

function buildBody() {
  const group = new THREE.Group();
  const frame = new THREE.MeshStandardMaterial({ color: 0x333a48 });
  group.add(new THREE.Mesh(new THREE.BoxGeometry(0.14, 0.14, 0.05), frame));
  const arm = new THREE.BoxGeometry(0.6, 0.025, 0.02);
  const a = new THREE.Mesh(arm, frame);
  a.rotation.z = Math.PI / 4;
  const b = new THREE.Mesh(arm, frame);
  b.rotation.z = -Math.PI / 4;
  group.add(a, b);
  const rotorMaterial = new THREE.MeshStandardMaterial({ color: 0x7aa2ff, transparent: true, opacity: 0.6 });
  const rotor = new THREE.CylinderGeometry(0.09, 0.09, 0.008, 24);
  for (const [x, y] of [[1, 1], [1, -1], [-1, 1], [-1, -1]]) {
    const disc = new THREE.Mesh(rotor, rotorMaterial);
    disc.rotation.x = Math.PI / 2; // cylinder axis y -> body z
    disc.position.set(0.212 * x, 0.212 * y, 0.03);
    group.add(disc);
  }
  // Nose marker on +x_B so yaw is visible.
  const nose = new THREE.Mesh(new THREE.ConeGeometry(0.03, 0.08, 12), new THREE.MeshStandardMaterial({ color: 0xd62728 }));
  nose.rotation.z = -Math.PI / 2;
  nose.position.set(0.11, 0, 0);
  group.add(nose);
  group.matrixAutoUpdate = false;
  return group;
}

export class VehicleView {
  // model: the scenario's model parameters (the paper's drawing); vehicle: the session's
  // description or null; layout: the ring's channels (channels.js channelLayout).
  constructor(container, ring, model, { software = false, vehicle = null, layout = PAPER_LAYOUT } = {}) {
    this.container = container;
    this.ring = ring;
    this.xiChannels = Array.from({ length: layout.coordinates }, (_, k) => layout.channelOf('xi', k));
    this.refChannels = [0, 1, 2].map((k) => layout.channelOf('xi_ref', k));
    this.lastT = NaN;
    this.trailCount = 0;

    const width = container.clientWidth || 380;
    const height = container.clientHeight || 300;
    this.renderer = new THREE.WebGLRenderer({ antialias: !software });
    this.renderer.setPixelRatio(software ? 1 : Math.min(devicePixelRatio, 2));
    this.renderer.setSize(width, height);
    container.prepend(this.renderer.domElement);

    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xeef1f6);
    this.camera = new THREE.PerspectiveCamera(45, width / height, 0.01, 200);
    this.camera.up.set(0, 0, 1);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x667788, 2.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.5);
    sun.position.set(3, -4, 6);
    this.scene.add(sun);
    const grid = new THREE.GridHelper(10, 20, 0x99a3b3, 0xc9d0db);
    grid.rotation.x = Math.PI / 2; // GridHelper lies in x-z; ours is the x-y ground
    this.scene.add(grid);
    this.scene.add(new THREE.AxesHelper(0.5));

    this.drawing = vehicle ? new DescribedVehicleDrawing(this.scene, vehicle) : new PaperVehicleDrawing(this.scene, model);
    // Drawn over everything: when tracking is good the reference sits inside the body.
    this.reference = new THREE.Mesh(new THREE.SphereGeometry(0.06, 16, 12), new THREE.MeshBasicMaterial({ color: 0x2ca02c, transparent: true, opacity: 0.6, depthTest: false }));
    this.reference.renderOrder = 1;
    this.scene.add(this.reference);

    this.trailPositions = new Float32Array(TRAIL_POINTS * 3);
    const trailGeometry = new THREE.BufferGeometry();
    trailGeometry.setAttribute('position', new THREE.BufferAttribute(this.trailPositions, 3));
    trailGeometry.setDrawRange(0, 0);
    this.trail = new THREE.Line(trailGeometry, new THREE.LineBasicMaterial({ color: 0x2458d3 }));
    this.trail.frustumCulled = false;
    this.scene.add(this.trail);

    this.resizeObserver = new ResizeObserver(() => this.resize());
    this.resizeObserver.observe(container);
  }

  resize() {
    const width = this.container.clientWidth;
    const height = this.container.clientHeight;
    if (!width || !height) return;
    this.renderer.setSize(width, height);
    this.camera.aspect = width / height;
    this.camera.updateProjectionMatrix();
  }

  resetTrail() {
    this.trailCount = 0;
    this.trail.geometry.setDrawRange(0, 0);
  }

  // What the note under the view says about the drawing's scale ('' at true size).
  scaleNote() {
    return this.drawing.scaleNote();
  }

  // Poses everything from the newest sample; draws only when there is a new one.
  render() {
    const n = this.ring.length;
    if (n === 0) return;
    const t = this.ring.last(TIME_CHANNEL);
    if (t === this.lastT) return;
    this.lastT = t;
    const position = this.drawing.pose(this.xiChannels.map((c) => this.ring.last(c)));
    this.reference.position.set(...this.refChannels.map((c) => this.ring.last(c)));
    this.appendTrail(position);
    // Chase camera: behind and above the vehicle, looking at it.
    this.camera.position.set(position[0] - 1.1, position[1] - 1.3, position[2] + 0.7);
    this.camera.lookAt(position[0], position[1], position[2]);
    this.renderer.render(this.scene, this.camera);
  }

  // A recorded run (read-only view): the trail of the whole run, at most TRAIL_POINTS
  // evenly spaced samples, then the pose of its last sample.
  traceRecorded() {
    this.resetTrail();
    const n = this.ring.length;
    if (n === 0) return;
    const stride = Math.max(1, Math.ceil(n / (TRAIL_POINTS - 1)));
    // The trail is the root's path: x, y, z themselves.
    for (let i = 0; i < n - 1; i += stride) this.appendTrail(this.xiChannels.slice(0, 3).map((c) => this.ring.at(c, i)));
    this.lastT = NaN;  // so that render() draws the last sample and appends its position
    this.render();
  }

  appendTrail(p) {
    if (this.trailCount === TRAIL_POINTS) {
      // Full: drop the oldest half in one move rather than shifting every frame.
      this.trailPositions.copyWithin(0, (TRAIL_POINTS / 2) * 3);
      this.trailCount = TRAIL_POINTS / 2;
    }
    this.trailPositions.set(p, this.trailCount * 3);
    this.trailCount += 1;
    this.trail.geometry.attributes.position.needsUpdate = true;
    this.trail.geometry.setDrawRange(0, this.trailCount);
  }

  destroy() {
    this.resizeObserver.disconnect();
    this.renderer.dispose();
  }
}
