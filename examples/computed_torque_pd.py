#!/usr/bin/env python3
"""A computed-torque PD controller for an amsim session with controller.type = "external".

    python3 examples/computed_torque_pd.py --server ws://127.0.0.1:8080 --session ID [--encoding binary]

Each control request carries the state, the reference and the nominal model at the current
state (M0, C0_xidot, G0), so the law is three lines:

    u = M0 (xi_ref_ddot - Kd e_dot - Kp e) + C0_xidot + G0

With --encoding binary the requests are binary frames holding only the fields this law
reads (read with struct; numpy.frombuffer works as well) and the commands go back as binary
frames (docs/external-control.md, "Binary encoding"). Needs only Debian's
python3-websockets. Exits 0 when the session ends.
"""
import argparse
import asyncio
import json
import struct
import sys

import websockets

# 1/s^2 and 1/s: critically damped 200 rad/s error dynamics per coordinate (at the paper's
# 10 kHz control rate). A PD law has no answer to the unknown disturbance but stiffness: on
# the paper preset the base ends within 1e-4 m or rad of its reference and q1 within 0.01
# rad, but the light second joint (nominal inertia 1.2e-5 kg m^2) is pushed off by the
# disturbance f = sin(1 + 0.5 t) N m to e = f / (M0_q2 KP), about 2 rad: q2's RMS error is
# 1.9 rad over the first second and 1.55 rad over 10 s (measured in issue 25). The
# observer-based sliding-mode law holds it far better (ANFTSMC+NDO: 0.72 rad over 10 s).
KP = [40000.0] * 8
KD = [400.0] * 8

# Every request field in the request's order (bit i of the binary header's mask is
# REQUEST_FIELDS[i]), its size in float64, and the ones this law reads (kept in that order).
REQUEST_FIELDS = ["t", "Ts", "xi", "xi_dot", "xi_ref", "xi_ref_dot", "xi_ref_ddot", "e", "e_dot", "M0",
                  "C0_xidot", "G0"]
SIZES = {name: 64 if name == "M0" else 1 if name in ("t", "Ts") else 8 for name in REQUEST_FIELDS}
FIELDS = ["xi_ref_ddot", "e", "e_dot", "M0", "C0_xidot", "G0"]
MASK = sum(1 << REQUEST_FIELDS.index(name) for name in FIELDS)
HEADER = struct.Struct("<4sHHIIQ")  # magic, version, count, mask, link, seq: 24 bytes


def control(req):
    """u = M0 (xi_ref_ddot - KD e_dot - KP e) + C0_xidot + G0"""
    a = [req["xi_ref_ddot"][i] - KD[i] * req["e_dot"][i] - KP[i] * req["e"][i] for i in range(8)]
    return [sum(req["M0"][i][j] * a[j] for j in range(8)) + req["C0_xidot"][i] + req["G0"][i]
            for i in range(8)]


def decode_binary_request(frame):
    """A binary control request as the dict the JSON one parses to (M0 as 8 rows)."""
    magic, version, count, mask, link, seq = HEADER.unpack_from(frame, 0)
    if magic != b"AMRQ" or version != 1 or len(frame) != HEADER.size + 8 * count or mask != MASK:
        raise ValueError(f"not the version-1 binary control request asked for ({len(frame)} bytes, "
                         f"magic {magic!r}, mask {mask:#x})")
    values = struct.unpack_from(f"<{count}d", frame, HEADER.size)
    req, at = {"seq": seq, "link": link}, 0
    for name in FIELDS:  # the mask's fields, in the request's order
        req[name], at = values[at:at + SIZES[name]], at + SIZES[name]
    req["M0"] = [req["M0"][8 * i:8 * i + 8] for i in range(8)]  # row-major
    return req


def encode_binary_command(link, seq, u):
    return HEADER.pack(b"AMCM", 1, 8, 1, link, seq) + struct.pack("<8d", *u)


async def run(server, session, encoding):
    url = f"{server}/api/sessions/{session}/control"
    if encoding == "binary":
        url += "?encoding=binary&fields=" + ",".join(FIELDS)
    async with websockets.connect(url, max_size=None) as ws:
        async for message in ws:
            if isinstance(message, bytes):  # a binary control request
                req = decode_binary_request(message)
                await ws.send(encode_binary_command(req["link"], req["seq"], control(req)))
                continue
            msg = json.loads(message)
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
    parser.add_argument("--encoding", choices=["json", "binary"], default="json",
                        help="the requests' and commands' encoding (default json)")
    args = parser.parse_args()
    sys.exit(asyncio.run(run(args.server.replace("http://", "ws://"), args.session, args.encoding)))


if __name__ == "__main__":
    main()
