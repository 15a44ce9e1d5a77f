// A PD controller with gravity compensation for an amsim session with
// controller.type = "external", over the controller socket (Node >= 18 and the `ws` package):
//
//   node examples/pd_controller.mjs ws://127.0.0.1:8080 SESSION_ID
//
// u = G0 + M0 (xi_ref_ddot - KD e_dot - KP e)  (computed torque without C0_xidot). Exits 0
// when the session ends.
import WebSocket from 'ws';

const [server = 'ws://127.0.0.1:8080', session] = process.argv.slice(2);
if (!session) {
  console.error('usage: node pd_controller.mjs SERVER SESSION_ID');
  process.exit(2);
}
const KP = 40000, KD = 400;  // 200 rad/s error dynamics at the paper's 10 kHz
const ws = new WebSocket(`${server.replace(/^http/, 'ws')}/api/sessions/${session}/control`);
ws.on('message', (data) => {
  const m = JSON.parse(data.toString());
  if (m.type === 'control_request') {
    const a = m.xi_ref_ddot.map((acc, i) => acc - KD * m.e_dot[i] - KP * m.e[i]);
    const u = m.M0.map((row, i) => row.reduce((sum, mij, j) => sum + mij * a[j], 0) + m.G0[i]);
    ws.send(JSON.stringify({ op: 'control', seq: m.seq, u }));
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
