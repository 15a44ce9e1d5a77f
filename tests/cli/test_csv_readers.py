"""Every CSV amsim writes, read with `pandas.read_csv(path)` and no arguments (as a new user
would, and as R's read.csv, DuckDB and spreadsheets read a file: the first line is the
header): `amsim run --out`, a study's results.csv from `amsim study` and `amsim study merge`,
`GET /api/studies/{id}/results?format=csv`, `GET /api/sessions/{id}/samples?format=csv` and
`amsim runs export`. Each frame is compared with the file's own rows read by the csv module,
so a lost header, a lost row or a shifted column fails. Also: the study's identity is its
spec.json (results without one are refused), and a results.csv in the earlier format (a
`# amsim study <hash>` line above the header) still resumes."""
import csv
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import unittest
import urllib.request

import pandas

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "../archive"))
from archive_harness import Server  # noqa: E402  (a real `amsim serve` on 127.0.0.1)

AMSIM = os.environ.get("AMSIM_BINARY", os.path.join(os.path.dirname(__file__), "../../build/amsim"))

SPEC = {
    "base": {"preset": "paper", "duration": 0.05},
    "controllers": ["anftsmc", "smc"],
    "grid": {"uncertainty.M_scale": [0.8, 1.0]},
    "random": {"initial.xi[2]": {"dist": "uniform", "low": -0.05, "high": 0.05}},
    "samples": 2,
    "seed": 11,
}
RUNS = 2 * 2 * 2


def amsim(*args, timeout=300):
    r = subprocess.run([AMSIM, *args], capture_output=True, text=True, timeout=timeout)
    return r


def write_json(folder, name, doc):
    path = os.path.join(folder, name)
    with open(path, "w") as f:
        json.dump(doc, f)
    return path


class CsvTestCase(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="amsim-csv-")
        self.addCleanup(shutil.rmtree, self.dir, ignore_errors=True)

    def assertReadsWithDefaults(self, path, first_column, rows):
        """pandas.read_csv(path) with its defaults: the file's header row as the columns,
        `rows` rows, every cell equal to the csv module's reading of the same file."""
        frame = pandas.read_csv(path)
        with open(path, newline="") as f:
            table = list(csv.reader(f))
        header, body = table[0], table[1:]
        self.assertEqual(list(frame.columns), header, path)
        self.assertEqual(frame.columns[0], first_column, path)
        self.assertFalse(any(str(c).startswith("#") or str(c).startswith("Unnamed") for c in frame.columns), path)
        self.assertEqual(len(frame), rows, path)
        self.assertEqual(len(body), rows, path)
        for i, row in enumerate(body):
            for name, cell in zip(header, row):
                value = frame[name].iloc[i]
                if cell == "":
                    self.assertTrue(pandas.isna(value), (path, i, name, value))
                    continue
                try:
                    expected = float(cell)
                except ValueError:
                    self.assertEqual(str(value), cell, (path, i, name))
                    continue
                # pandas' default float parser may be a few ulp off the exact double.
                self.assertTrue(math.isclose(float(value), expected, rel_tol=1e-12, abs_tol=0), (path, i, name, value, cell))
        return frame


class CommandLineCsv(CsvTestCase):
    def test_run_out_samples(self):
        path = os.path.join(self.dir, "samples.csv")
        r = amsim("run", "--scenario", "paper", "--set", "duration=0.02", "--out", path, "--json")
        self.assertEqual(r.returncode, 0, r.stderr)
        steps = json.loads(r.stdout)["steps"]
        frame = self.assertReadsWithDefaults(path, "t [s]", steps + 1)
        self.assertEqual(list(frame["step"]), list(range(steps + 1)))

    def test_study_and_merge_results(self):
        spec = write_json(self.dir, "spec.json", SPEC)
        whole = os.path.join(self.dir, "whole")
        r = amsim("study", spec, "--out", whole, "--jobs", "2")
        self.assertEqual(r.returncode, 0, r.stderr)
        frame = self.assertReadsWithDefaults(os.path.join(whole, "results.csv"), "index", RUNS)
        self.assertEqual(list(frame["index"]), list(range(RUNS)))
        self.assertEqual(set(frame["status"]), {"finished"})
        # summary.json's first group (anftsmc at the first grid point) is runs 0 and 1.
        with open(os.path.join(whole, "summary.json")) as f:
            summary = json.load(f)
        self.assertTrue(math.isclose(summary["groups"][0]["rms"]["x"]["mean"], frame["rms.x"][:2].mean(), rel_tol=1e-12))
        shards = []
        for i in range(2):
            d = os.path.join(self.dir, f"shard-{i}")
            r = amsim("study", spec, "--out", d, "--shard", f"{i}/2", "--jobs", "1")
            self.assertEqual(r.returncode, 0, r.stderr)
            shard = self.assertReadsWithDefaults(os.path.join(d, "results.csv"), "index", RUNS // 2)
            self.assertEqual(list(shard["index"]), list(range(i, RUNS, 2)))
            shards.append(d)
        merged = os.path.join(self.dir, "merged")
        r = amsim("study", "merge", "--out", merged, *shards)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertReadsWithDefaults(os.path.join(merged, "results.csv"), "index", RUNS)
        with open(os.path.join(merged, "results.csv"), "rb") as a, open(os.path.join(whole, "results.csv"), "rb") as b:
            self.assertEqual(a.read(), b.read())

    def test_identity_is_spec_json_and_earlier_results_resume(self):
        spec = write_json(self.dir, "spec.json", SPEC)
        out = os.path.join(self.dir, "out")
        r = amsim("study", spec, "--out", out, "--jobs", "2")
        self.assertEqual(r.returncode, 0, r.stderr)
        results = os.path.join(out, "results.csv")
        with open(results) as f:
            text = f.read()
        with open(os.path.join(out, "summary.json")) as f:
            spec_hash = json.load(f)["spec_hash"]

        # A results.csv as earlier versions wrote it (the hash line above the header), with
        # its last three rows lost: resuming keeps the others and writes the new format.
        lines = text.splitlines(keepends=True)
        with open(results, "w") as f:
            f.write(f"# amsim study {spec_hash}\n" + "".join(lines[:-3]))
        r = amsim("study", spec, "--out", out, "--jobs", "2")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn(f"{RUNS - 3} already done, 3 to run", r.stderr)
        with open(results) as f:
            self.assertEqual(f.read(), text)

        # An empty results.csv (nothing written yet) holds no rows: every run runs again.
        open(results, "w").close()
        r = amsim("study", spec, "--out", out, "--jobs", "2")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn(f"0 already done, {RUNS} to run", r.stderr)
        with open(results) as f:
            self.assertEqual(f.read(), text)

        # The identity is spec.json: without it, the rows could be any study's.
        os.remove(os.path.join(out, "spec.json"))
        r = amsim("study", spec, "--out", out)
        self.assertEqual(r.returncode, 2)
        self.assertIn("without a spec.json", r.stderr)
        self.assertIn(out, r.stderr)

        # A results.csv whose header is another spec's (a file copied in by hand) is refused
        # by name, and left as it is.
        other_out = os.path.join(self.dir, "other")
        other = write_json(self.dir, "other.json", {**SPEC, "grid": {"uncertainty.C_scale": [0.8, 1.0]}})
        r = amsim("study", other, "--out", other_out)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(os.path.join(other_out, "results.csv"), "w") as f:
            f.write(text)
        r = amsim("study", other, "--out", other_out)
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("results.csv' belongs to another study (its header row is not this spec's", r.stderr)
        with open(os.path.join(other_out, "results.csv")) as f:
            self.assertEqual(f.read(), text)

        # An earlier-format file of another spec is refused by its hash line.
        with open(results, "w") as f:
            f.write("# amsim study 0123456789abcdef\n" + text)
        shutil.copy(spec, os.path.join(out, "spec.json"))
        r = amsim("study", spec, "--out", out)
        self.assertEqual(r.returncode, 2, r.stderr)


class ServerCsv(CsvTestCase):
    def test_study_results_and_samples_over_http_and_runs_export(self):
        server = Server(os.path.join(self.dir, "data"))
        self.addCleanup(lambda: server.proc.poll() is None and server.proc.kill())
        status, study = server.post("/api/studies", SPEC)
        self.assertEqual(status, 201, study)
        server.wait_for("the study to finish",
                        lambda: server.get(f"/api/studies/{study['id']}")["state"] == "finished", 120)
        path = os.path.join(self.dir, "study.csv")
        with urllib.request.urlopen(f"{server.base}/api/studies/{study['id']}/results?format=csv", timeout=30) as r:
            self.assertTrue(r.headers["Content-Type"].startswith("text/csv"))
            with open(path, "wb") as f:
                f.write(r.read())
        frame = self.assertReadsWithDefaults(path, "index", RUNS)
        columns = server.get(f"/api/studies/{study['id']}/results")["columns"]
        self.assertEqual(list(frame.columns), columns)

        status, run = server.post("/api/sessions", {"scenario": {"preset": "paper", "duration": 0.03}, "mode": "fast"})
        self.assertEqual(status, 201, run)
        server.wait_state(run["id"], {"finished"}, settled=True)
        samples = server.get(f"/api/sessions/{run['id']}/samples")
        self.assertGreater(samples["count"], 2)
        path = os.path.join(self.dir, "samples.csv")
        with urllib.request.urlopen(f"{server.base}/api/sessions/{run['id']}/samples?format=csv", timeout=30) as r:
            with open(path, "wb") as f:
                f.write(r.read())
        frame = self.assertReadsWithDefaults(path, "t [s]", samples["count"])
        self.assertEqual(list(frame["step"]), [s["step"] for s in samples["samples"]])

        exported = os.path.join(self.dir, "export.csv")
        r = amsim("runs", "--data-dir", server.data_dir, "export", run["id"], "-o", exported)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertReadsWithDefaults(exported, "t [s]", len(frame))
        self.assertEqual(server.stop(), 0, server.stderr)


if __name__ == "__main__":
    unittest.main()
