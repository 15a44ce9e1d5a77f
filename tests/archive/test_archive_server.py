"""The run archive through the real `amsim serve` and `amsim runs`, on 127.0.0.1.

Restart survival, kill -9 while sessions run and the archive writes, bit-identical replay
of an archived run, CSV export read back by pandas, /metrics parsed as Prometheus text,
and read-only or full data directories (tmpfs mounts; skipped where mounting is not
permitted).
"""

import io
import json
import os
import re
import shutil
import signal
import sqlite3
import struct
import subprocess
import tempfile
import time
import unittest
import urllib.error
import urllib.request

import pandas
from prometheus_client.parser import text_string_to_metric_families

from archive_harness import AMSIM, Server


def scenario(duration, **extra):
    return {"preset": "paper", "duration": duration, **extra}


def without(d, *keys):
    return {k: v for k, v in d.items() if k not in keys}


def wait_archive(server, sid, states, timeout=120):
    """The run's archive status once its state is one of `states`."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        a = server.get(f"/api/sessions/{sid}")["archive"]
        if a["state"] in states:
            return a
        time.sleep(0.1)
    raise AssertionError(f"archive of {sid} not in {states} after {timeout} s: {a}")


def wait_stored(server, sid, at_least, timeout=60):
    """Once the archive holds at least `at_least` samples of the running session `sid`."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        a = server.get(f"/api/sessions/{sid}")["archive"]
        if a["samples_stored"] >= at_least:
            return a
        time.sleep(0.1)
    raise AssertionError(f"the archive of {sid} holds fewer than {at_least} samples after {timeout} s: {a}")


def wait_settled(server, timeout=300):
    """The archive's stats once no gap is open and nothing is queued."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        a = server.get("/api/stats")["archive"]
        if a["gaps_open"] == 0 and a["queue_records"] == 0 and "blocked" not in a:
            return a
        time.sleep(0.2)
    raise AssertionError(f"the archive did not settle in {timeout} s: {a}")


def stored_steps(data_dir, run_id):
    """The steps of a run's stored samples, in order, read from the database itself."""
    db = sqlite3.connect(os.path.join(data_dir, "runs.db"))
    rows = db.execute("SELECT data FROM sample_chunks WHERE run_id = ? ORDER BY first_step", (run_id,)).fetchall()
    db.close()
    # Each chunk: its samples packed 552 bytes apart (step and 68 doubles: the paper
    # vehicle's 8 coordinates, sample_codec.hpp's kBytesPerSample), the blob exactly that
    # long (schema 7; schema 6's blobs were padded to 616 bytes a sample).
    steps = []
    for (blob,) in rows:
        assert len(blob) % 552 == 0, len(blob)
        steps += [struct.unpack_from("<Q", blob, i * 552)[0] for i in range(len(blob) // 552)]
    return steps


def runs_cli(data_dir, *args, check=True):
    r = subprocess.run([AMSIM, "runs", "--data-dir", data_dir, *args], capture_output=True, text=True, timeout=60)
    if check:
        assert r.returncode == 0, (args, r.returncode, r.stderr)
    return r


class ArchiveTestCase(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="amsim-archive-")
        self.addCleanup(shutil.rmtree, self.dir, ignore_errors=True)

    def start(self, *extra, data_dir=None):
        server = Server(data_dir or self.dir, *extra)
        self.addCleanup(lambda: server.proc.poll() is None and server.proc.kill())
        return server


class RestartAndReplay(ArchiveTestCase):
    def test_runs_survive_a_restart_and_replay_bit_for_bit(self):
        s = self.start()
        # A fast run, and a real-time one with live gain and disturbance changes, stopped.
        status, fast = s.post("/api/sessions", {"scenario": scenario(0.3, controller={"type": "smc"}), "mode": "fast"})
        self.assertEqual(status, 201, fast)
        status, live = s.post("/api/sessions", {"scenario": scenario(30), "rate": 1.0, "archive_hz": 0})
        self.assertEqual(status, 201, live)
        time.sleep(0.3)
        status, _ = s.request("PATCH", f"/api/sessions/{live['id']}/gains", {"alpha": 25.0})
        self.assertEqual(status, 200)
        time.sleep(0.2)
        status, _ = s.request("PATCH", f"/api/sessions/{live['id']}/disturbance",
                              [{"type": "constant", "amplitude": [0.5, 0, 0, 0, 0, 0, 0, 0.1]}])
        self.assertEqual(status, 200)
        time.sleep(0.3)
        status, _ = s.post(f"/api/sessions/{live['id']}/stop")
        self.assertEqual(status, 200)
        s.wait_state(fast["id"], {"finished"}, settled=True)
        s.wait_state(live["id"], {"stopped"}, settled=True)
        before = {sid: s.get(f"/api/sessions/{sid}") for sid in (fast["id"], live["id"])}
        before_list = s.get("/api/sessions")["sessions"]
        before_samples = {sid: s.get(f"/api/sessions/{sid}/samples") for sid in before}
        before_commands = {sid: s.get(f"/api/sessions/{sid}/commands") for sid in before}
        self.assertEqual(s.stop(), 0, s.stderr)

        s = self.start()
        after_list = s.get("/api/sessions")["sessions"]
        self.assertEqual([r["id"] for r in after_list], [r["id"] for r in before_list])
        for b, a in zip(before_list, after_list):
            self.assertTrue(a["archived"])
            self.assertEqual(without(a, "archived"), without(b, "archived"))
        for sid, b in before.items():
            a = s.get(f"/api/sessions/{sid}")
            self.assertTrue(a["archived"])
            self.assertEqual(a["archive"]["state"], "complete")
            self.assertEqual(a["archive"]["samples_dropped"], 0)
            # "history" is the memory ring, which an archived run no longer has (the archive
            # keeps what the ring held when the run ended; the live one is freed by then).
            ignored = ("archived", "archive", "subscribers", "history")
            self.assertEqual(without(a, *ignored), without(b, *ignored))
            samples = s.get(f"/api/sessions/{sid}/samples")
            self.assertEqual(samples["source"], "archive")
            self.assertEqual(samples["samples"], before_samples[sid]["samples"])
            self.assertEqual(s.get(f"/api/sessions/{sid}/commands"), before_commands[sid])
        # Archived runs are read-only; controlling one is a clear 409.
        status, err = s.post(f"/api/sessions/{live['id']}/pause")
        self.assertEqual(status, 409)
        self.assertEqual(err["error"]["code"], "session_archived")

        # Replay of the archived real-time run, in fast mode: every archived sample equal.
        status, replay = s.post(f"/api/sessions/{live['id']}/replay", {"mode": "fast"})
        self.assertEqual(status, 201, replay)
        self.assertNotEqual(replay["id"], live["id"])
        self.assertEqual(replay["replay_of"], live["id"])
        done = s.wait_state(replay["id"], {"stopped", "finished", "diverged", "failed"})
        self.assertEqual(done["state"], "stopped")
        self.assertEqual(done["steps"], before[live["id"]]["steps"])
        s.get(f"/api/sessions/{replay['id']}")
        original = s.get(f"/api/sessions/{live['id']}/samples?source=archive")["samples"]
        self.assertGreater(len(original), 5000)  # every step of ~0.8 s at dt = 1e-4
        # The replay's in-memory history is bounded; compare the archived copies too.
        self.assertEqual(s.stop(), 0, s.stderr)
        s = self.start()
        replayed = s.get(f"/api/sessions/{replay['id']}/samples?source=archive")["samples"]
        self.assertEqual(len(replayed), len(original))
        self.assertEqual(json.dumps(replayed), json.dumps(original))
        # Unknown runs and bad bodies are clear errors.
        status, err = s.post("/api/sessions/nope-1/replay", {})
        self.assertEqual(status, 404)
        status, err = s.post(f"/api/sessions/{live['id']}/replay", {"scenario": {}})
        self.assertEqual(status, 400)
        self.assertEqual(err["error"]["path"], "scenario")
        # DELETE removes an archived run for good.
        status, _ = s.request("DELETE", f"/api/sessions/{fast['id']}")
        self.assertEqual(status, 200)
        status, _ = s.request("GET", f"/api/sessions/{fast['id']}")
        self.assertEqual(status, 404)
        self.assertEqual(s.stop(), 0)
        self.assertNotIn(fast["id"], runs_cli(self.dir, "list").stdout)


class KillNine(ArchiveTestCase):
    def test_kill_9_leaves_a_clean_archive_with_interrupted_runs(self):
        s = self.start()
        status, finished = s.post("/api/sessions", {"scenario": scenario(0.2), "mode": "fast"})
        self.assertEqual(status, 201)
        s.wait_state(finished["id"], {"finished"})
        finished_samples = s.get(f"/api/sessions/{finished['id']}/samples")["samples"]
        live_ids = []
        for _ in range(4):
            status, live = s.post("/api/sessions", {"scenario": scenario(60), "archive_hz": 0})
            self.assertEqual(status, 201)
            live_ids.append(live["id"])
        for sid in live_ids:  # several flushes of every live session's samples (one every 0.5 s)
            wait_stored(s, sid, 2000)
        s.proc.kill()  # SIGKILL: no shutdown, no final flush
        s.proc.wait(timeout=10)
        s.proc.stdout.close()
        s.proc.stderr.close()

        db = sqlite3.connect(os.path.join(self.dir, "runs.db"))
        self.assertEqual(db.execute("PRAGMA integrity_check").fetchone()[0], "ok")
        db.close()
        listed = json.loads(runs_cli(self.dir, "list", "--json").stdout)
        self.assertFalse(listed["server_running"])
        states = {r["id"]: r["state"] for r in listed["runs"]}
        self.assertEqual(states[finished["id"]], "finished")
        for sid in live_ids:
            self.assertEqual(states[sid], "interrupted")

        s = self.start()
        self.assertEqual(s.get(f"/api/sessions/{finished['id']}/samples")["samples"], finished_samples)
        for sid in live_ids:
            d = s.get(f"/api/sessions/{sid}")
            self.assertEqual(d["state"], "interrupted")
            self.assertIn("last", d["reason"].replace("archived up to", "last"))
            samples = s.get(f"/api/sessions/{sid}/samples?source=archive")["samples"]
            self.assertGreater(len(samples), 1000)
            # Interrupted at its last stored sample.
            self.assertEqual(samples[-1]["t"], d["t"])
            self.assertEqual(samples[-1]["step"], d["steps"])
            self.assertEqual(d["archive"]["state"], "interrupted")
        self.assertEqual(s.stop(), 0, s.stderr)


class ExportAndCli(ArchiveTestCase):
    def test_csv_export_loads_in_pandas_and_equals_the_stored_samples(self):
        s = self.start()
        status, run = s.post("/api/sessions", {"scenario": scenario(0.25), "mode": "fast", "archive_hz": 0})
        self.assertEqual(status, 201)
        s.wait_state(run["id"], {"finished"})
        self.assertEqual(s.stop(), 0)

        csv_text = runs_cli(self.dir, "export", run["id"], "--format", "csv").stdout
        whole = json.loads(runs_cli(self.dir, "export", run["id"], "--format", "json").stdout)
        stored = whole["samples"]["samples"]
        self.assertEqual(len(stored), 2501)
        self.assertEqual(whole["run"]["id"], run["id"])
        # pandas' default parser may be 1 ulp off; its round-trip parser reads exact doubles.
        frame = pandas.read_csv(io.StringIO(csv_text), float_precision="round_trip")
        fast = pandas.read_csv(io.StringIO(csv_text))
        relative = ((fast - frame).abs() / frame.abs().where(frame != 0, 1.0)).max().max()
        self.assertLess(relative, 1e-11)  # the default parser is within ~1e-12
        self.assertEqual(len(frame), len(stored))
        self.assertEqual(list(frame.columns[:2]), ["t [s]", "step"])
        self.assertEqual(len(frame.columns), 2 + 8 * 8 + 3)
        groups = ["xi", "xi_dot", "xi_ref", "e", "u", "f_hat", "f", "s"]
        # Every cell parses back to exactly the stored double.
        for row, sample in zip(frame.itertuples(index=False), stored):
            values = list(row)
            self.assertEqual(values[0], sample["t"])
            self.assertEqual(values[1], sample["step"])
            flat = [x for g in groups for x in sample[g]] + sample["c_hat"]
            self.assertEqual(values[2:], flat)
        # Units are in the header for every column.
        for name in frame.columns:
            self.assertRegex(name, r"\[[^\]]+\]$|^step$")
        # Written to a file, with a window and decimation.
        out = os.path.join(self.dir, "part.csv")
        runs_cli(self.dir, "export", run["id"], "--from", "0.1", "--to", "0.2", "--every", "10", "-o", out)
        part = pandas.read_csv(out)
        in_window = [x for x in stored if 0.1 <= x["t"] <= 0.2]
        self.assertEqual(len(part), (len(in_window) + 9) // 10)
        self.assertEqual(part["step"].tolist(), [x["step"] for x in in_window[::10]])
        self.assertGreaterEqual(part["t [s]"].min(), 0.1)

    def test_runs_list_show_delete(self):
        s = self.start()
        ids = []
        for ctrl in ("anftsmc", "nftsmc"):
            status, run = s.post("/api/sessions", {"scenario": scenario(0.05, controller={"type": ctrl}), "mode": "fast"})
            self.assertEqual(status, 201)
            ids.append(run["id"])
        for sid in ids:
            s.wait_state(sid, {"finished"})
        # Reading works while the server runs (once the writer's batch is committed).
        deadline = time.monotonic() + 10
        while True:
            listing = runs_cli(self.dir, "list").stdout
            if all(sid in listing for sid in ids) or time.monotonic() > deadline:
                break
            time.sleep(0.1)
        self.assertIn("a server is using it", listing)
        for sid in ids:
            self.assertIn(sid, listing)
        shown = json.loads(runs_cli(self.dir, "show", ids[1]).stdout)
        self.assertEqual(shown["controller"], "nftsmc")
        self.assertIn("command_log", shown)
        self.assertEqual(s.stop(), 0)
        self.assertEqual(runs_cli(self.dir, "delete", ids[0]).stdout.strip(), f"deleted {ids[0]}")
        remaining = json.loads(runs_cli(self.dir, "list", "--json").stdout)["runs"]
        self.assertEqual([r["id"] for r in remaining], [ids[1]])
        missing = runs_cli(self.dir, "show", "nope-9", check=False)
        self.assertEqual(missing.returncode, 4)
        self.assertIn("no run with id 'nope-9'", missing.stderr)
        absent = runs_cli(os.path.join(self.dir, "absent"), "list", check=False)
        self.assertEqual(absent.returncode, 2)
        self.assertIn("no archive in", absent.stderr)


class Metrics(ArchiveTestCase):
    def test_metrics_parse_as_prometheus_text(self):
        s = self.start()
        status, run = s.post("/api/sessions", {"scenario": scenario(0.1), "mode": "fast"})
        status, live = s.post("/api/sessions", {"scenario": scenario(30)})
        s.wait_state(run["id"], {"finished"})

        def scrape():
            req = urllib.request.urlopen(s.base + "/metrics", timeout=10)
            self.assertTrue(req.headers["Content-Type"].startswith("text/plain; version=0.0.4"))
            return {f.name: f for f in text_string_to_metric_families(req.read().decode())}

        def total(families, name):
            return sum(x.value for x in families[name].samples if x.name.endswith("_total"))

        def lateness_count(families):
            return max((x.value for x in families["amsim_lateness_seconds"].samples if x.name.endswith("_bucket")), default=0)

        # The archive's writer and the live session's batches are counted asynchronously:
        # scrape until both have something to show, with a deadline.
        deadline = time.monotonic() + 30
        families = scrape()
        while time.monotonic() < deadline and not (
                "amsim_archive_samples_written" in families and total(families, "amsim_archive_samples_written") > 0
                and "amsim_lateness_seconds" in families and lateness_count(families) > 0):
            time.sleep(0.1)
            families = scrape()
        for name in ("amsim_sessions", "amsim_steps", "amsim_lateness_seconds", "amsim_websocket_clients",
                     "amsim_frames_sent", "amsim_frames_dropped", "amsim_dds_samples", "amsim_archive_queue_samples",
                     "amsim_archive_write_seconds", "amsim_archive_samples_written"):
            self.assertIn(name, families, sorted(families))
        by_state = {smp.labels["state"]: smp.value for smp in families["amsim_sessions"].samples}
        self.assertEqual(by_state["finished"], 1)
        self.assertEqual(by_state["running"], 1)
        written = [x.value for x in families["amsim_archive_samples_written"].samples if x.name.endswith("_total")]
        self.assertGreater(written[0], 0)
        buckets = [x for x in families["amsim_lateness_seconds"].samples if x.name.endswith("_bucket")]
        self.assertEqual(buckets[-1].labels["le"], "+Inf")
        counts = [b.value for b in buckets]
        self.assertEqual(counts, sorted(counts))  # cumulative
        # The archive is bounded unless told otherwise (--archive-max-mb, default 2 GiB).
        self.assertEqual(s.get("/api/stats")["archive"]["max_bytes"], 2048 * 1024 * 1024)
        self.assertGreater(counts[-1], 0)
        self.assertEqual(s.stop(), 0)


def can_mount():
    probe = tempfile.mkdtemp(prefix="amsim-mount-")
    ok = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", probe], capture_output=True).returncode == 0
    if ok:
        subprocess.run(["umount", probe])
    os.rmdir(probe)
    return ok


@unittest.skipUnless(can_mount(), "needs permission to mount a tmpfs (root with CAP_SYS_ADMIN)")
class BadDataDirs(ArchiveTestCase):
    def mount(self, options):
        point = tempfile.mkdtemp(prefix="amsim-fs-")
        subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", point], check=True)
        self.addCleanup(os.rmdir, point)
        self.addCleanup(subprocess.run, ["umount", "-l", point])
        return point

    def serve_fails(self, data_dir):
        r = subprocess.run([AMSIM, "serve", "--listen", "127.0.0.1:0", "--no-dds", "--data-dir", data_dir],
                           capture_output=True, text=True, timeout=30)
        return r

    def test_read_only_data_dir_is_a_clear_error_at_start(self):
        point = self.mount("size=4m,ro")
        r = self.serve_fails(point)
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn(f"cannot write in the data dir {point}", r.stderr)
        self.assertIn("Read-only file system", r.stderr)
        r = self.serve_fails(os.path.join(point, "sub"))
        self.assertEqual(r.returncode, 2)
        self.assertIn("cannot create the data dir", r.stderr)

    def test_full_disk_at_start_is_a_clear_error(self):
        point = self.mount("size=128k")
        with open(os.path.join(point, "filler"), "wb") as f:
            try:
                f.write(b"\0" * (256 * 1024))
            except OSError:
                pass
        r = self.serve_fails(point)
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("no space left on device", r.stderr.lower())

    def test_disk_filling_up_while_running_fails_the_archive_not_the_server(self):
        point = self.mount("size=3m")
        s = self.start(data_dir=point)
        status, before = s.post("/api/sessions", {"scenario": scenario(0.1), "mode": "fast"})
        s.wait_state(before["id"], {"finished"})
        wait_archive(s, before["id"], {"complete"})
        before_samples = s.get(f"/api/sessions/{before['id']}/samples?source=archive")["samples"]
        status, live = s.post("/api/sessions", {"scenario": scenario(3.0)})
        self.assertEqual(status, 201)
        status, run = s.post("/api/sessions", {"scenario": scenario(2.0), "mode": "fast", "archive_hz": 0})
        self.assertEqual(status, 201)
        d = s.wait_state(run["id"], {"finished"})
        self.assertEqual(d["state"], "finished")  # the simulation never noticed the disk
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and d["archive"]["state"] != "failed":
            time.sleep(0.1)
            d = s.get(f"/api/sessions/{run['id']}")
        self.assertEqual(d["archive"]["state"], "failed", d["archive"])
        self.assertIn("full", d["archive"]["error"])
        self.assertGreater(d["archive"]["samples_dropped"], 0)
        self.assertEqual(s.get("/api/health")["status"], "ok")
        metrics = urllib.request.urlopen(s.base + "/metrics", timeout=10).read().decode()
        errors = re.search(r"^amsim_archive_write_errors_total (\S+)$", metrics, re.M)
        self.assertGreater(float(errors.group(1)), 0)
        # New sessions still run (in memory), the live one ran on to its end, what was
        # archived before is intact, and the server stops cleanly.
        status, more = s.post("/api/sessions", {"scenario": scenario(0.05), "mode": "fast"})
        self.assertEqual(status, 201)
        s.wait_state(more["id"], {"finished"})
        self.assertEqual(s.wait_state(live["id"], {"finished"}, timeout=30)["steps"], 30000)
        self.assertEqual(s.get(f"/api/sessions/{before['id']}/samples?source=archive")["samples"], before_samples)
        self.assertEqual(s.stop(), 0, getattr(s, "stderr", ""))
        self.assertIn("archive_write_failed", s.stderr)


THROTTLED = {"AMSIM_TEST_ARCHIVE_QUEUE_SAMPLES": "300"}  # test-only: a queue that overflows


class Faults(ArchiveTestCase):
    """The archive's faults under load: each gets a clear error in the log and on the API,
    live sessions keep running, nothing archived is lost or overwritten, and a restart
    recovers what can be recovered and says what could not."""

    def start_env(self, env, *extra):
        old = {k: os.environ.get(k) for k in env}
        os.environ.update(env)
        try:
            return self.start(*extra)
        finally:
            for k, v in old.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v

    def archived_run(self, s):
        status, run = s.post("/api/sessions", {"scenario": scenario(0.2), "mode": "fast"})
        self.assertEqual(status, 201, run)
        s.wait_state(run["id"], {"finished"})
        wait_archive(s, run["id"], {"complete"})
        return run["id"], s.get(f"/api/sessions/{run['id']}/samples?source=archive")["samples"]

    def test_a_database_locked_by_another_process_holds_writes_back_and_loses_nothing(self):
        s = self.start_env(THROTTLED)
        before, before_samples = self.archived_run(s)
        live = []
        for _ in range(8):
            status, run = s.post("/api/sessions", {"scenario": scenario(12)})
            self.assertEqual(status, 201, run)
            live.append(run["id"])
        # Another process takes the database's write lock and keeps it for 8 s.
        locker = subprocess.Popen(
            ["/usr/bin/python3", "-c",
             "import sqlite3, sys, time\n"
             f"db = sqlite3.connect({os.path.join(self.dir, 'runs.db')!r}, isolation_level=None)\n"
             "db.execute('BEGIN IMMEDIATE'); print('locked', flush=True); time.sleep(8); db.execute('ROLLBACK')\n"],
            stdout=subprocess.PIPE, text=True)
        self.addCleanup(lambda: locker.poll() is None and locker.kill())
        self.assertEqual(locker.stdout.readline().strip(), "locked")
        deadline = time.monotonic() + 20
        while "blocked" not in s.get("/api/stats")["archive"] and time.monotonic() < deadline:
            time.sleep(0.1)
        archive = s.get("/api/stats")["archive"]
        self.assertIn("locked by another process", archive.get("blocked", ""), archive)
        # The sessions run on while the writer waits.
        steps = s.get(f"/api/sessions/{live[0]}")["steps"]
        deadline = time.monotonic() + 10
        while s.get(f"/api/sessions/{live[0]}")["steps"] <= steps and time.monotonic() < deadline:
            time.sleep(0.05)
        self.assertGreater(s.get(f"/api/sessions/{live[0]}")["steps"], steps)
        self.assertEqual(locker.wait(timeout=30), 0)
        for sid in live:
            s.wait_state(sid, {"finished"}, timeout=120)
        archive = wait_settled(s)
        self.assertEqual(archive["gaps_refused"], 0, archive)
        for sid in live:
            a = s.get(f"/api/sessions/{sid}")["archive"]
            self.assertEqual(a["state"], "complete", a)
            self.assertEqual(a["samples_stored"], 1201, a)
            self.assertEqual(stored_steps(self.dir, sid), list(range(0, 120001, 100)))
        self.assertEqual(s.get(f"/api/sessions/{before}/samples?source=archive")["samples"], before_samples)
        self.assertEqual(s.stop(), 0, s.stderr)
        self.assertIn("archive_database_locked", s.stderr)
        self.assertIn("archive_database_unlocked", s.stderr)

    def test_a_corrupt_archive_is_refused_at_start_and_left_as_it_was(self):
        path = os.path.join(self.dir, "runs.db")
        garbage = bytes((i * 7919) % 251 for i in range(200_000))
        with open(path, "wb") as f:
            f.write(garbage)
        r = subprocess.run([AMSIM, "serve", "--listen", "127.0.0.1:0", "--no-dds", "--data-dir", self.dir],
                           capture_output=True, text=True, timeout=30)
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn(f"cannot open the archive {path}", r.stderr)
        self.assertIn("not a database", r.stderr)
        with open(path, "rb") as f:
            self.assertEqual(f.read(), garbage)  # never overwritten

    def test_a_truncated_archive_is_moved_aside_and_what_reads_back_is_recovered(self):
        s = self.start()
        runs = {}
        for i in range(6):
            status, run = s.post("/api/sessions", {"scenario": scenario(1.0), "mode": "fast", "archive_hz": 0})
            self.assertEqual(status, 201, run)
            s.wait_state(run["id"], {"finished"})
            wait_archive(s, run["id"], {"complete"})
            runs[run["id"]] = s.get(f"/api/sessions/{run['id']}/samples?source=archive")["samples"]
        self.assertEqual(s.stop(), 0)
        path = os.path.join(self.dir, "runs.db")
        db = sqlite3.connect(path)  # everything into the main file, so that truncating it loses data
        db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        db.close()
        self.assertFalse(os.path.exists(path + "-wal"))
        size = os.path.getsize(path)
        os.truncate(path, size * 6 // 10)
        with open(path, "rb") as f:
            damaged = f.read()

        s = self.start()
        recovery = s.get("/api/stats")["archive"]["recovery"]
        self.assertTrue(recovery["problem"], recovery)
        with open(recovery["damaged_file"], "rb") as f:
            self.assertEqual(f.read(), damaged)  # moved aside, never written
        self.assertEqual(recovery["runs_recovered"] + len(recovery["runs_lost"]), len(runs), recovery)
        self.assertGreater(recovery["runs_recovered"] , 0, recovery)
        self.assertGreater(recovery["chunks_lost"] + len(recovery["runs_lost"]), 0, recovery)
        wait_settled(s)
        for sid, samples in runs.items():
            status, d = s.request("GET", f"/api/sessions/{sid}")
            if sid in recovery["runs_lost"]:
                self.assertEqual(status, 404, d)
                continue
            # Lost chunks became gaps, re-simulated and checked against their neighbours.
            self.assertEqual(d["archive"]["state"], "complete", d["archive"])
            self.assertEqual(s.get(f"/api/sessions/{sid}/samples?source=archive")["samples"], samples)
        self.assertEqual(s.stop(), 0)
        self.assertIn("archive_damaged", s.stderr)
        self.assertIn("archive_recovered", s.stderr)
        print(f"\ntruncated archive: {recovery['runs_recovered']} runs recovered, "
              f"{len(recovery['runs_lost'])} lost, {recovery['chunks_lost']} chunks re-simulated")

    def loaded_server(self, until):
        """A throttled server with one archived run and 40 live 30 s runs, once its archive
        stats' `until` counter (samples_dropped, gaps_open) is above 0."""
        s = self.start_env(THROTTLED)
        before, before_samples = self.archived_run(s)
        live = []
        for _ in range(40):
            status, run = s.post("/api/sessions", {"scenario": scenario(30)})
            self.assertEqual(status, 201, run)
            live.append(run["id"])
        deadline = time.monotonic() + 30
        while s.get("/api/stats")["archive"][until] == 0 and time.monotonic() < deadline:
            time.sleep(0.1)
        self.assertGreater(s.get("/api/stats")["archive"][until], 0)
        return s, before, before_samples, live

    def test_sigterm_under_load_ends_every_run_and_a_restart_fills_the_gaps(self):
        # Until the throttled queue has refused samples (gaps).
        s, before, before_samples, live = self.loaded_server("samples_dropped")
        self.assertEqual(s.stop(signal.SIGTERM, timeout=60), 0, s.stderr)
        self.assertIn("stopped", s.stderr)
        self.assertNotIn("archive_write_failed", s.stderr)

        s = self.start()
        archive = wait_settled(s)
        self.assertEqual(archive["gaps_refused"], 0, archive)
        for sid in live:
            d = s.get(f"/api/sessions/{sid}")
            self.assertEqual(d["state"], "stopped", d.get("reason"))
            self.assertEqual(d["archive"]["state"], "complete", d["archive"])
            self.assertEqual(stored_steps(self.dir, sid), list(range(0, d["steps"] + 1, 100)), sid)
        self.assertEqual(s.get(f"/api/sessions/{before}/samples?source=archive")["samples"], before_samples)
        self.assertEqual(s.stop(), 0)
        # A clean restart: the SIGTERM ended every run, so none was found interrupted.
        self.assertRegex(s.stderr, r"archive_opened .*interrupted_runs=0")

    def test_kill_9_under_load_and_a_restart_fills_what_it_can_and_says_what_it_cannot(self):
        s, before, before_samples, live = self.loaded_server("gaps_open")  # until gaps are stored
        time.sleep(1.0)
        s.proc.kill()
        s.proc.wait(timeout=10)
        s.proc.stdout.close()
        s.proc.stderr.close()

        s = self.start()
        archive = wait_settled(s)
        filled = refused = 0
        for sid in live:
            d = s.get(f"/api/sessions/{sid}")
            self.assertEqual(d["state"], "interrupted")
            a = d["archive"]
            self.assertNotEqual(a["state"], "complete", a)  # an interrupted run never reads complete
            steps = stored_steps(self.dir, sid)
            if a["state"] == "incomplete":
                # Only a gap after the last stored sample cannot be checked, and says so.
                for g in a["gaps"]:
                    self.assertIn("interrupted", g["error"])
                    self.assertTrue(not steps or g["first_step"] > d["steps"], (g, d["steps"]))
                refused += 1
            else:
                self.assertEqual(a["state"], "interrupted", a)
                filled += 1 if a.get("backfilled", 0) else 0
            # Whatever was stored up to where it was interrupted is there, every sample.
            self.assertEqual(steps, list(range(0, d["steps"] + 1, 100)) if steps else [], sid)
        self.assertGreater(filled + refused, 0)
        self.assertEqual(archive["gaps_refused"], refused and archive["gaps_refused"])
        self.assertEqual(s.get(f"/api/sessions/{before}/samples?source=archive")["samples"], before_samples)
        self.assertEqual(s.stop(), 0)
        print(f"\nkill -9 under load: {filled} interrupted runs backfilled, {refused} with a gap at their end refused")

    def test_a_gap_whose_edges_do_not_replay_is_refused_and_says_why(self):
        s = self.start_env(dict(THROTTLED, AMSIM_ARCHIVE_BACKFILL="off"))
        last_step = 30000  # 3 s at dt = 1e-4 s

        def in_gap(gaps, step):
            return any(g["first_step"] <= step <= g["last_step"] for g in gaps)

        def stored_edge(gaps):
            """A stored sample next to a gap: before it, or after it when the gap starts the run."""
            for g in gaps:
                for step in (g["first_step"] - 100, g["last_step"] + 100):
                    if 0 <= step <= last_step and not in_gap(gaps, step):
                        return step
            return None

        # Without a backfill, runs with gaps stay incomplete, their gaps listed. Whether the
        # throttled queue refuses a run's first chunks, its last or all of them depends on the
        # machine's speed, so rounds of 20 runs are started until one has a gap with a stored
        # neighbour (a bounded number of rounds).
        incomplete = {}
        for _ in range(8):
            ids = []
            for _ in range(20):
                status, run = s.post("/api/sessions", {"scenario": scenario(3)})
                self.assertEqual(status, 201, run)
                ids.append(run["id"])
            for sid in ids:
                s.wait_state(sid, {"finished"}, timeout=60)
            for sid in ids:
                a = wait_archive(s, sid, {"complete", "incomplete"})
                if a["state"] == "incomplete":
                    incomplete[sid] = a["gaps"]
            if any(stored_edge(gaps) is not None for gaps in incomplete.values()):
                break
        self.assertGreater(len(incomplete), 1, "the throttled queue made no gaps")
        self.assertEqual(s.stop(), 0)
        # Damage that stored sample (one bit of its u[0]).
        victim, edge = next((sid, stored_edge(gaps)) for sid, gaps in incomplete.items() if stored_edge(gaps) is not None)
        db = sqlite3.connect(os.path.join(self.dir, "runs.db"))
        first_step, data = db.execute(
            "SELECT first_step, data FROM sample_chunks WHERE run_id = ? AND first_step <= ? AND last_step >= ?",
            (victim, edge, edge)).fetchone()
        data = bytearray(data)
        # Samples are packed 552 bytes apart; step, t, xi, xi_dot, xi_ref, e, then u[0].
        offset = (edge - first_step) // 100 * 552 + 8 + 8 * (1 + 4 * 8)
        data[offset] ^= 1
        db.execute("UPDATE sample_chunks SET data = ? WHERE run_id = ? AND first_step = ?",
                   (bytes(data), victim, first_step))
        db.commit()
        db.close()

        s = self.start()  # the backfill on: it fills the gaps left by the previous process
        archive = wait_settled(s)
        self.assertGreaterEqual(archive["gaps_refused"], 1)
        a = s.get(f"/api/sessions/{victim}")["archive"]
        self.assertEqual(a["state"], "incomplete", a)
        errors = [g.get("error", "") for g in a["gaps"]]
        self.assertTrue(any(f"sample at step {edge} differs from the stored one" in e for e in errors), errors)
        for sid in incomplete:
            if sid != victim:
                a = s.get(f"/api/sessions/{sid}")["archive"]
                self.assertEqual(a["state"], "complete", a)
                self.assertGreater(a["backfilled"], 0)
                self.assertEqual(stored_steps(self.dir, sid), list(range(0, 30001, 100)))
        self.assertEqual(s.stop(), 0)
        self.assertIn("archive_backfill_refused", s.stderr)
        self.assertIn(victim, s.stderr)


if __name__ == "__main__":
    unittest.main()
