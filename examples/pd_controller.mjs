// A PD controller with gravity compensation for an amsim session with
// controller.type = "external", over the controller socket (Node >= 18 and the `ws` package):
//
//   node examples/pd_controller.mjs ws://127.0.0.1:8080 SESSION_ID [--binary]
//
// u = G0 + M0 (xi_ref_ddot - KD e_dot - KP e)  (computed torque without C0_xidot). With
// --binary the requests come as binary frames holding only the fields the law reads, read
// with a DataView, and the commands go back as binary frames (docs/external-control.md).
// Exits 0 when the session ends.
import WebSocket from 'ws';

const args = process.argv.slice(2);
const binary = args.includes('--binary');
const [server = 'ws://127.0.0.1:8080', session] = args.filter((a) => a !== '--binary');
if (!session) {
  console.error('usage: node pd_controller.mjs SERVER SESSION_ID [--binary]');
  process.exit(2);
}
const KP = 40000, KD = 400;  // 200 rad/s error dynamics at the paper's 10 kHz
const FIELDS = ['xi_ref_ddot', 'e', 'e_dot', 'M0', 'G0'];  // in the request's order
const SIZES = { xi_ref_ddot: 8, e: 8, e_dot: 8, M0: 64, G0: 8 };

// A binary request (24-byte header, then float64 little-endian) as the JSON request's shape.
function decodeRequest(buf) {
  const view = new DataView(buf.buffer, buf.byteOffset, buf.byteLength);  // any alignment
  const magic = buf.toString('latin1', 0, 4);
  const count = view.getUint16(6, true);
  if (magic !== 'AMRQ' || view.getUint16(4, true) !== 1 || buf.byteLength !== 24 + 8 * count)
    throw new Error(`not a version-1 binary control request (${buf.byteLength} bytes)`);
  const m = { link: view.getUint32(12, true), seq: view.getBigUint64(16, true) };
  let at = 24;
  for (const name of FIELDS) {
    m[name] = Array.from({ length: SIZES[name] }, (_, i) => view.getFloat64(at + 8 * i, true));
    at += 8 * SIZES[name];
  }
  m.M0 = Array.from({ length: 8 }, (_, i) => m.M0.slice(8 * i, 8 * i + 8));  // row-major
  return m;
}

function encodeCommand(link, seq, u) {
  const view = new DataView(new ArrayBuffer(88));
  [0x41, 0x4d, 0x43, 0x4d].forEach((c, i) => view.setUint8(i, c));  // "AMCM"
  view.setUint16(4, 1, true);   // version
  view.setUint16(6, 8, true);   // count
  view.setUint32(8, 1, true);   // mask: u
  view.setUint32(12, link, true);
  view.setBigUint64(16, seq, true);
  u.forEach((x, i) => view.setFloat64(24 + 8 * i, x, true));
  return view.buffer;
}

const law = (m) => {
  const a = m.xi_ref_ddot.map((acc, i) => acc - KD * m.e_dot[i] - KP * m.e[i]);
  return m.M0.map((row, i) => row.reduce((sum, mij, j) => sum + mij * a[j], 0) + m.G0[i]);
};

const query = binary ? `?encoding=binary&fields=${FIELDS.join(',')}` : '';
const ws = new WebSocket(`${server.replace(/^http/, 'ws')}/api/sessions/${session}/control${query}`);
ws.on('message', (data, isBinary) => {
  if (isBinary) {
    const m = decodeRequest(data);
    ws.send(encodeCommand(m.link, m.seq, law(m)));
    return;
  }
  const m = JSON.parse(data.toString());
  if (m.type === 'control_request') {
    ws.send(JSON.stringify({ op: 'control', seq: m.seq, u: law(m) }));
  } else if (m.type === 'state' && m.state !== 'running' && m.state !== 'paused') {
    console.error(`session ${session} is ${m.state}`);
    ws.close();
    process.exitCode = 0;
  } else if (m.type === 'error') {
    console.error(`error: ${m.error.message}`);
    process.exitCode = 1;
  }
});
ws.on('close', () => { if (process.exitCode === undefined) process.exitCode = 1; });
