#!/usr/bin/env python3
"""A computed-torque PD controller for an amsim session with controller.type = "external".

    python3 examples/computed_torque_pd.py --server ws://127.0.0.1:8080 --session ID

Each control request carries the state, the reference and the nominal model at the current
state (M0, C0_xidot, G0), so the law is three lines:

    u = M0 (xi_ref_ddot - Kd e_dot - Kp e) + C0_xidot + G0

Needs only Debian's python3-websockets. Exits 0 when the session ends.
"""
import argparse
import asyncio
import json
import sys

import websockets

# 1/s^2 and 1/s: critically damped 200 rad/s error dynamics per coordinate (at the paper's
# 10 kHz control rate). A PD law has no answer to the unknown disturbance but stiffness, so
# the light second joint keeps an error of a few degrees; the sliding-mode laws remove it.
KP = [40000.0] * 8
KD = [400.0] * 8


def control(req):
    """u = M0 (xi_ref_ddot - KD e_dot - KP e) + C0_xidot + G0"""
    a = [req["xi_ref_ddot"][i] - KD[i] * req["e_dot"][i] - KP[i] * req["e"][i] for i in range(8)]
    return [sum(req["M0"][i][j] * a[j] for j in range(8)) + req["C0_xidot"][i] + req["G0"][i]
            for i in range(8)]


async def run(server, session):
    async with websockets.connect(f"{server}/api/sessions/{session}/control", max_size=None) as ws:
        async for text in ws:
            msg = json.loads(text)
            if msg["type"] == "control_request":
                await ws.send(json.dumps({"op": "control", "seq": msg["seq"], "u": control(msg)}))
            elif msg["type"] == "state" and msg["state"] not in ("running", "paused"):
                print(f"session {session} is {msg['state']}", file=sys.stderr)
                return 0
            elif msg["type"] == "error":
                print(f"error: {msg['error']['message']}", file=sys.stderr)
                return 1
    return 1  # the server closed the socket before the session ended


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--server", default="ws://127.0.0.1:8080")
    parser.add_argument("--session", required=True)
    args = parser.parse_args()
    sys.exit(asyncio.run(run(args.server.replace("http://", "ws://"), args.session)))


if __name__ == "__main__":
    main()
