"""The archive under overload: no sample is ever lost.

A real `amsim serve` on 127.0.0.1 with 2 workers is kept beyond its capacity for about a
minute with real-time sessions (10 s paper runs, 1,001 archived samples each), and its
archive queue is throttled far below what they produce (AMSIM_TEST_ARCHIVE_QUEUE_SAMPLES,
a test-only variable), so that chunks are refused and become gaps on any machine. Every
finished run must then end "complete" in the archive, every one of its samples present,
and bit-identical to a replay of it (POST /api/sessions/{id}/replay in fast mode): the runs
of one scenario without commands are one run, so each is compared with its scenario's
replay; runs whose gains were changed while live are each replayed on their own.

Figures (sessions, gaps, backfilled samples, CPU used) are printed for docs/performance.md.
"""

import os
import shutil
import sqlite3
import struct
import tempfile
import time
import unittest

from archive_harness import Server

LOAD_SECONDS = float(os.environ.get("AMSIM_OVERLOAD_SECONDS", "60"))
SAMPLE_BYTES = 552
DURATION = 10.0
SAMPLES_PER_RUN = 1001  # 10 s at the default 100 Hz, sample 0 included
VARIANTS = [{"type": "anftsmc"}, {"type": "nftsmc"}, {"type": "smc"}]


def cpu_seconds(pid):
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class Overload(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="amsim-overload-", dir="/var/tmp")
        self.addCleanup(shutil.rmtree, self.dir, ignore_errors=True)

    def test_an_overloaded_server_loses_no_sample(self):
        env = dict(os.environ, AMSIM_TEST_ARCHIVE_QUEUE_SAMPLES="600")
        # The log goes to a file: a minute of sessions writes more than a pipe holds.
        s = Server(self.dir, "--max-sessions", "5000", env=env, log_path=os.path.join(self.dir, "server.log"), timeout=60)
        self.addCleanup(lambda: s.proc.poll() is None and s.proc.kill())
        cpu0, t0 = cpu_seconds(s.proc.pid), time.monotonic()

        # Keep the server beyond its capacity: top up the running sessions to a target that
        # grows until the sessions fall behind real time (lateness), whatever the machine.
        runs = {}  # id -> variant index, or None for a run with a live gain change
        patched = []
        target, n = 100, 0
        peak_live, last_raise = 0, time.monotonic()
        while time.monotonic() - t0 < LOAD_SECONDS:
            stats = s.get("/api/stats")
            live = stats["sessions"]["by_state"]["running"]
            peak_live = max(peak_live, live)
            if stats["lateness"]["p99"] < 0.5 and time.monotonic() - last_raise > 3 and target < 1000:
                target += 50
                last_raise = time.monotonic()
            for _ in range(min(40, max(0, target - live))):
                variant = n % len(VARIANTS)
                gain_change = n % 24 == 0  # an anftsmc run (variant 0), whose gains include alpha
                status, run = s.request("POST", "/api/sessions", {
                    "scenario": {"preset": "paper", "duration": DURATION, "controller": VARIANTS[variant]}})
                self.assertEqual(status, 201, run)  # accepted, all of them
                n += 1
                if gain_change:
                    patched.append(run["id"])
                    runs[run["id"]] = None
                else:
                    runs[run["id"]] = variant
            for sid in patched[-3:]:  # live gain changes, logged, at whatever step they land
                status, body = s.request("PATCH", f"/api/sessions/{sid}/gains", {"alpha": 20.0 + n % 7})
                self.assertIn(status, (200, 409), body)  # 409: it has ended
            time.sleep(0.25)
        load_stats = s.get("/api/stats")
        cpu_load = cpu_seconds(s.proc.pid) - cpu0
        wall_load = time.monotonic() - t0

        s.wait_for("every session ended", lambda: all(
            s.get("/api/stats")["sessions"]["by_state"][k] == 0 for k in ("running", "paused")), timeout=300)
        wall_ended = time.monotonic() - t0

        # One fast replay per scenario, and one per run with a gain change.
        references = {}
        for variant in range(len(VARIANTS)):
            original = next(sid for sid, v in runs.items() if v == variant)
            status, replay = s.request("POST", f"/api/sessions/{original}/replay", {"mode": "fast"})
            self.assertEqual(status, 201, replay)
            references[variant] = replay["id"]
        for sid in patched:
            status, replay = s.request("POST", f"/api/sessions/{sid}/replay", {"mode": "fast"})
            self.assertEqual(status, 201, replay)
            references[sid] = replay["id"]
        s.wait_for("the replays ended", lambda: s.get("/api/stats")["sessions"]["by_state"]["running"] == 0, 120)

        # The backfill fills every gap; none is refused.
        def settled():
            a = s.get("/api/stats")["archive"]
            return a if a["gaps_open"] == 0 and a["queue_records"] == 0 else None
        archive = s.wait_for("every gap filled", settled, timeout=400)
        wall_backfilled = time.monotonic() - t0
        if archive["gaps_refused"]:
            reasons = [(sid, g) for sid in list(runs) + list(references.values()) for g in s.get(f"/api/sessions/{sid}")["archive"].get("gaps", [])]
            self.fail(f"{archive['gaps_refused']} gaps refused: {reasons[:5]}")
        self.assertGreater(archive["samples_backfilled"], 0, "the throttled queue made no gap: the test tested nothing")
        self.assertEqual(archive["errors"], 0, archive)
        # The writer keeps no entry for the runs that have ended (memory does not grow with
        # every session served).
        self.assertEqual(archive["runs_tracked"], 0, archive)

        # Every run is complete through the API, with all of its samples.
        backfilled_runs = 0
        for sid in list(runs) + list(references.values()):
            d = s.get(f"/api/sessions/{sid}")
            self.assertEqual(d["state"], "finished", (sid, d["state"], d.get("reason")))
            a = d["archive"]
            self.assertEqual(a["state"], "complete", (sid, a))
            self.assertEqual(a["samples_stored"], SAMPLES_PER_RUN, (sid, a))
            self.assertNotIn("gaps", a)
            backfilled_runs += 1 if a.get("backfilled", 0) > 0 else 0
        self.assertEqual(self.stop(s), 0)

        # Bit for bit, straight from the database: every run's samples equal its replay's.
        db = sqlite3.connect(os.path.join(self.dir, "runs.db"))
        self.assertEqual(db.execute("PRAGMA integrity_check").fetchone()[0], "ok")

        def blob(run_id):
            # Each chunk's samples are packed 552 bytes apart (step and 68 doubles), the blob
            # exactly that long (sample_codec.hpp's kBytesPerSample, schema 7); chunks split
            # runs differently, so what is compared is the samples' bytes end to end.
            data = b""
            for (chunk,) in db.execute("SELECT data FROM sample_chunks WHERE run_id = ? ORDER BY first_step",
                                       (run_id,)):
                data += chunk[:len(chunk) // SAMPLE_BYTES * 552]
            self.assertEqual(len(data), SAMPLES_PER_RUN * 552, run_id)
            steps = [struct.unpack_from("<Q", data, i * 552)[0] for i in range(SAMPLES_PER_RUN)]
            self.assertEqual(steps, [100 * i for i in range(SAMPLES_PER_RUN)], run_id)
            return data

        reference_blobs = {key: blob(rid) for key, rid in references.items()}
        for sid, variant in runs.items():
            expected = reference_blobs[sid if variant is None else variant]
            self.assertTrue(blob(sid) == expected, f"run {sid} differs from its replay")
        self.assertEqual(db.execute("SELECT COUNT(*) FROM sample_gaps").fetchone()[0], 0)
        db.close()

        print(f"\noverload: {n} real-time sessions accepted ({len(patched)} with a gain change), "
              f"peak {peak_live} running, target {target}; load {wall_load:.0f} s, server CPU "
              f"{cpu_load / wall_load:.2f} cores; lateness p99 {load_stats['lateness']['p99']:.2f} s; "
              f"all ended after {wall_ended:.0f} s, all gaps filled after {wall_backfilled:.0f} s; "
              f"{backfilled_runs} runs backfilled, {archive['samples_backfilled']} samples backfilled, "
              f"{archive['samples_written']} written, queue cap 600", flush=True)

    def stop(self, s):
        code = s.stop(timeout=120)
        self.assertNotIn("archive_backfill_refused", s.stderr)
        self.assertNotIn("archive_write_failed", s.stderr)
        return code


if __name__ == "__main__":
    unittest.main()
