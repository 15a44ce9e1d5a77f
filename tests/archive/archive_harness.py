"""`amsim serve` for the archive's tests: a real server process on an ephemeral 127.0.0.1
port with a given data dir, and the HTTP calls the tests make of it."""

import json
import os
import re
import signal
import subprocess
import time
import urllib.error
import urllib.request

AMSIM = os.environ.get("AMSIM_BINARY", os.path.join(os.path.dirname(__file__), "../../build/amsim"))


class Server:
    """`amsim serve --no-dds --workers 2` on `data_dir`, with `extra` flags. With `log_path`,
    its log goes to that file (a long run writes more than a pipe holds); else to a pipe that
    stop() reads into `stderr`."""

    def __init__(self, data_dir, *extra, env=None, log_path=None, timeout=20):
        self.data_dir = data_dir
        self.log_path = log_path
        self.timeout = timeout
        self.log = open(log_path, "w") if log_path else None
        self.proc = subprocess.Popen(
            [AMSIM, "serve", "--listen", "127.0.0.1:0", "--no-dds", "--workers", "2", "--data-dir", data_dir, *extra],
            stdout=subprocess.PIPE, stderr=self.log or subprocess.PIPE, text=True, env=env)
        line = self.proc.stdout.readline()
        match = re.search(r"listening on 127\.0\.0\.1:(\d+)", line)
        if not match:
            self.proc.kill()
            log = open(log_path).read() if log_path else self.proc.stderr.read()
            raise AssertionError(f"server did not start: {line!r} {log}")
        self.base = f"http://127.0.0.1:{match.group(1)}"

    def request(self, method, path, body=None):
        data = None if body is None else json.dumps(body).encode()
        req = urllib.request.Request(self.base + path, data=data, method=method)
        try:
            with urllib.request.urlopen(req, timeout=self.timeout) as r:
                raw = r.read().decode()
                return r.status, (json.loads(raw) if r.headers.get_content_type() == "application/json" else raw)
        except urllib.error.HTTPError as e:
            return e.code, json.loads(e.read().decode())

    def get(self, path):
        status, body = self.request("GET", path)
        assert status == 200, (path, status, body)
        return body

    def post(self, path, body=None):
        return self.request("POST", path, body)

    def wait_for(self, what, condition, timeout):
        """condition()'s first true value within `timeout` s."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            value = condition()
            if value:
                return value
            time.sleep(0.25)
        raise AssertionError(f"not within {timeout} s: {what}")

    def wait_state(self, sid, states, timeout=60, settled=False):
        """Waits for one of `states`; with `settled`, also for the counts to be final."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            d = self.get(f"/api/sessions/{sid}")
            if d["state"] in states and (not settled or d.get("settled") is True):
                return d
            time.sleep(0.05)
        raise AssertionError(f"session {sid} not in {states} after {timeout} s: {d['state']}")

    def stop(self, sig=signal.SIGTERM, timeout=20):
        self.proc.send_signal(sig)
        try:
            code = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            raise
        if self.log:
            self.log.close()
            with open(self.log_path) as f:
                self.stderr = f.read()
        else:
            self.stderr = self.proc.stderr.read()
            self.proc.stderr.close()
        self.proc.stdout.close()
        return code
