import { test } from 'node:test';
import assert from 'node:assert/strict';
import { appendTemplate, formatDisturbance, parseDisturbanceText } from '../js/disturbance.js';
import { armPose, drawingGeometry, rotationZYX } from '../js/kinematics.js';
import { backoffDelay } from '../js/stream.js';
import { sampleList, samplesToColumns } from '../js/samples.js';

test('disturbance text parses to terms with clear errors', () => {
  assert.deepEqual(parseDisturbanceText(''), { value: [] });
  assert.deepEqual(parseDisturbanceText('[{"type":"constant","amplitude":1}]').value, [{ type: 'constant', amplitude: 1 }]);
  assert.match(parseDisturbanceText('[{').error, /not valid JSON/);
  assert.match(parseDisturbanceText('{"type":"constant"}').error, /array of terms/);
  assert.match(parseDisturbanceText('[{"amplitude":1}]').error, /term 0 needs a "type"/);
  const text = appendTemplate('[]', 'step');
  assert.equal(parseDisturbanceText(text).value[0].type, 'step');
  assert.equal(parseDisturbanceText(appendTemplate(text, 'gust')).value.length, 2);
  assert.equal(appendTemplate(text, 'none'), '[]');
  assert.equal(formatDisturbance([]), '[]');
});

const close = (a, b) => a.forEach((v, i) => assert.ok(Math.abs(v - b[i]) < 1e-12, `${a} vs ${b}`));

test('Z-Y-X rotation: yaw alone turns x_B towards y_W', () => {
  const R = rotationZYX(0, 0, Math.PI / 2);
  close([R[0][0], R[1][0], R[2][0]], [0, 1, 0]);
  const pitch = rotationZYX(0, Math.PI / 2, 0);
  close([pitch[0][0], pitch[1][0], pitch[2][0]], [0, 0, -1]);
});

test('arm hangs along -z_B at q = 0 and swings about y_B', () => {
  const geometry = { lengths: [1, 2], axes: [[0, 1, 0], [0, 1, 0]], mount: [0, 0, 0] };
  const hanging = armPose([1, 2, 3, 0, 0, 0, 0, 0], geometry);
  close(hanging.joint1, [1, 2, 3]);
  close(hanging.joint2, [1, 2, 2]);
  close(hanging.tip, [1, 2, 0]);
  const swung = armPose([0, 0, 0, 0, 0, 0, Math.PI / 2, 0], geometry);
  // Rotating -z about +y by 90 degrees gives -x.
  close(swung.joint2, [-1, 0, 0]);
  close(swung.tip, [-3, 0, 0]);
  const bent = armPose([0, 0, 0, 0, 0, 0, 0, Math.PI / 2], geometry);
  close(bent.tip, [-2, 0, -1]);
});

test('tiny links are scaled up for drawing and the factor reported', () => {
  const g = drawingGeometry({ links: [{ length: 0.015 }, { length: 0.015 }] }, 0.3);
  assert.ok(Math.abs(g.scale - 10) < 1e-12);
  close(g.lengths, [0.15, 0.15]);
  close(g.trueLengths, [0.015, 0.015]);
  assert.equal(drawingGeometry({ links: [{ length: 0.5 }, { length: 0.5 }] }).scale, 1);
});

test('reconnect backoff doubles up to 5 s', () => {
  assert.deepEqual([1, 2, 3, 4, 5, 9].map(backoffDelay), [500, 1000, 2000, 4000, 5000, 5000]);
});

test('recorded samples become columns', () => {
  const reply = { samples: [{ t: 0, xi: [1, 2, 3, 4, 5, 6, 7, 8] }, { t: 0.5, xi: [2, 0, 0, 0, 0, 0, 0, null] }] };
  const { t, fields } = samplesToColumns(sampleList(reply), ['xi']);
  assert.deepEqual(Array.from(t), [0, 0.5]);
  assert.deepEqual(Array.from(fields.xi[0]), [1, 2]);
  assert.ok(Number.isNaN(fields.xi[7][1]));
  assert.deepEqual(sampleList([{ t: 1 }]), [{ t: 1 }]);
  assert.deepEqual(sampleList(null), []);
});
