"""amsim study end to end: a grid study equals the equivalent `amsim run` calls, shards
merged equal the unsharded study byte for byte, a study killed with SIGKILL resumes
without recomputing its finished runs, and bad specs get errors naming the field."""
import csv
import io
import json
import os
import signal
import subprocess
import shutil
import tempfile
import time
import unittest

AMSIM = os.environ.get("AMSIM_BINARY", os.path.join(os.path.dirname(__file__), "../../build/amsim"))
COORDS = ["x", "y", "z", "phi", "theta", "psi", "q1", "q2"]
METRICS = ["rms", "max_abs", "final", "peak_u", "chattering"]
OUTPUTS = ["spec.json", "results.csv", "summary.json"]


def amsim(*args, env=None, timeout=300):
    return subprocess.run([AMSIM, *args], capture_output=True, text=True, timeout=timeout,
                          env=None if env is None else {**os.environ, **env})


def write_spec(folder, spec, name="spec.json"):
    """Writes the spec; the string "1e999" becomes that number (infinity once parsed)."""
    path = os.path.join(folder, name)
    with open(path, "w") as f:
        f.write(json.dumps(spec).replace('"1e999"', "1e999"))
    return path


def read_results(folder):
    """results.csv's first line (its header row) and its rows."""
    with open(os.path.join(folder, "results.csv")) as f:
        first = f.readline()
        f.seek(0)
        return first, list(csv.DictReader(f))


def read_bytes(folder, name):
    with open(os.path.join(folder, name), "rb") as f:
        return f.read()


# Monte Carlo on a grid: 2 controllers x 2 grid points x 3 draws = 12 short runs.
MONTE_CARLO = {
    "base": {"preset": "paper", "duration": 0.1},
    "controllers": ["anftsmc", "smc"],
    "grid": {"uncertainty.M_scale": [0.7, 0.9]},
    "random": {"initial.xi[2]": {"dist": "uniform", "low": -0.1, "high": 0.1},
               "disturbance[0].amplitude": {"dist": "normal", "mean": 1.0, "std": 0.2}},
    "samples": 3,
    "seed": 7,
}


class GridStudy(unittest.TestCase):
    def test_rows_equal_the_equivalent_run_calls(self):
        spec = {"base": "paper", "controllers": ["anftsmc", "smc"],
                "grid": {"duration": [0.15], "uncertainty.M_scale": [0.7, 0.9], "initial.xi[2]": [0, 0.05]}}
        with tempfile.TemporaryDirectory() as tmp:
            out = os.path.join(tmp, "out")
            r = amsim("study", write_spec(tmp, spec), "--out", out, "--jobs", "2")
            self.assertEqual(r.returncode, 0, r.stderr)
            first, rows = read_results(out)
            self.assertTrue(first.startswith("index,controller,"), first)  # the header is the first line
            self.assertEqual(len(rows), 8)
            self.assertEqual([int(row["index"]) for row in rows], list(range(8)))
            header = list(rows[0].keys())
            self.assertEqual(header[:5], ["index", "controller", "duration", "initial.xi[2]", "uncertainty.M_scale"])
            self.assertEqual(header[5:7], ["status", "t_end"])
            self.assertEqual(header[7:], [f"{m}.{c}" for m in METRICS for c in COORDS])
            for row in rows:
                run = amsim("run", "--scenario", "paper", "--controller", row["controller"],
                            "--set", "duration=" + row["duration"],
                            "--set", "uncertainty.M_scale=" + row["uncertainty.M_scale"],
                            "--set", "initial.xi[2]=" + row["initial.xi[2]"], "--json")
                self.assertEqual(run.returncode, 0, run.stderr)
                expected = json.loads(run.stdout)
                self.assertEqual(row["status"], expected["status"])
                self.assertEqual(float(row["t_end"]), expected["t_end"])
                for m in METRICS:
                    for c in COORDS:
                        cell = row[f"{m}.{c}"]  # null in run --json (NaN) is an empty cell
                        self.assertEqual(float(cell) if cell else None, expected[m][c], (row["index"], m, c))
            summary = json.loads(read_bytes(out, "summary.json"))
            self.assertRegex(summary["spec_hash"], "^[0-9a-f]{16}$")
            self.assertEqual(summary["total_runs"], 8)
            self.assertEqual(len(summary["groups"]), 8)  # one run per controller and grid point
            g = summary["groups"][0]
            self.assertEqual(g["controller"], "anftsmc")
            self.assertEqual(g["grid"], {"duration": 0.15, "initial.xi[2]": 0, "uncertainty.M_scale": 0.7})
            self.assertEqual(g["count"], 1)
            self.assertEqual(g["diverged_fraction"], 0)
            self.assertEqual(g["rms"]["q2"]["mean"], float(rows[0]["rms.q2"]))
            self.assertIn("rms q2", r.stdout)  # the summary table

    def test_the_convergence_option_matches_run_convergence(self):
        # ANFTSMC+NDO at the paper's dt = 1e-4 is not converged (its first milliseconds are
        # stiff); a smooth loop (SMC without its switching term, started on the reference,
        # as in tests/test_convergence.cpp) is.
        smooth = {"preset": "paper-l015", "duration": 1, "dt": 0.0002,
                  "controller": {"type": "smc", "gains": {"eps": 0}},
                  "initial": {"xi": [0, 1, 6, 0, 0.1, 1, 0.5, 0.5]}}
        cases = [({"preset": "paper", "duration": 0.2}, "anftsmc", "false"), (smooth, "smc", "true")]
        with tempfile.TemporaryDirectory() as tmp:
            for base, controller, converged in cases:
                spec = {"base": base, "controllers": [controller], "convergence": True}
                out = os.path.join(tmp, controller)
                r = amsim("study", write_spec(tmp, spec), "--out", out)
                self.assertEqual(r.returncode, 0, r.stderr)
                _, rows = read_results(out)
                self.assertEqual(list(rows[0].keys())[-3:], ["converged", "convergence.worst", "convergence.worst_error"])
                row = rows[0]
                self.assertEqual(row["converged"], converged, row)
                with open(os.path.join(tmp, "base.json"), "w") as f:
                    json.dump(base, f)
                run = amsim("run", "--scenario", os.path.join(tmp, "base.json"), "--controller", controller,
                            "--convergence", "--json")
                self.assertEqual(run.returncode, 0, run.stderr)
                expected = json.loads(run.stdout)
                # The row's metrics are the dt-run's, as without the option, and its verdict
                # is run --convergence's over the RMS values above 1e-4.
                self.assertEqual(float(row["rms.q2"]), expected["rms"]["q2"])
                rms = expected["convergence"]["rms"]
                significant = [c for c in COORDS if abs(expected["rms"][c]) > 1e-4]
                self.assertEqual(converged == "true", all(rms[c]["converged"] for c in significant))
                self.assertIn(row["convergence.worst"], [f"rms.{c}" for c in significant])

    def test_a_base_file_is_read_relative_to_the_spec_and_inlined(self):
        with tempfile.TemporaryDirectory() as tmp:
            os.mkdir(os.path.join(tmp, "specs"))
            with open(os.path.join(tmp, "specs", "scenario.json"), "w") as f:
                json.dump({"preset": "paper-l015", "duration": 0.05, "controller": {"type": "smc"}}, f)
            spec = write_spec(os.path.join(tmp, "specs"), {"base": "scenario.json", "grid": {"dt": [1e-4, 2e-4]}})
            out = os.path.join(tmp, "out")
            r = amsim("study", spec, "--out", out)
            self.assertEqual(r.returncode, 0, r.stderr)
            canonical = json.loads(read_bytes(out, "spec.json"))
            self.assertEqual(canonical["base"]["preset"], "paper-l015")
            self.assertEqual(canonical["controllers"], ["smc"])  # the base's controller by default
            self.assertEqual((canonical["samples"], canonical["seed"]), (1, 0))
            _, rows = read_results(out)
            self.assertEqual([(row["controller"], float(row["dt"])) for row in rows], [("smc", 1e-4), ("smc", 2e-4)])

    def test_a_base_files_urdf_is_inlined_and_runs_as_the_preset(self):
        models = os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../models")
        with tempfile.TemporaryDirectory() as tmp:
            os.mkdir(os.path.join(tmp, "specs"))
            shutil.copy(os.path.join(models, "paper_urdf.json"), os.path.join(tmp, "specs", "vehicle.json"))
            shutil.copy(os.path.join(models, "paper.urdf"), os.path.join(tmp, "specs", "paper.urdf"))
            grid = {"grid": {"uncertainty.M_scale": [0.7, 0.9]}, "controllers": ["smc"]}
            spec = write_spec(os.path.join(tmp, "specs"), {"base": "vehicle.json", **grid})
            with open(os.path.join(tmp, "specs", "vehicle.json")) as f:
                preset_base = {k: v for k, v in json.load(f).items() if k != "model"}
            reference = write_spec(tmp, {"base": {**preset_base, "duration": 0.2}, **grid}, name="reference.json")
            with open(os.path.join(tmp, "specs", "vehicle.json")) as f:
                vehicle = json.load(f)
            vehicle["duration"] = 0.2
            with open(os.path.join(tmp, "specs", "vehicle.json"), "w") as f:
                json.dump(vehicle, f)
            out, ref_out = os.path.join(tmp, "out"), os.path.join(tmp, "ref")
            r = amsim("study", spec, "--out", out)
            self.assertEqual(r.returncode, 0, r.stderr)
            r = amsim("study", reference, "--out", ref_out)
            self.assertEqual(r.returncode, 0, r.stderr)
            canonical = json.loads(read_bytes(out, "spec.json"))
            self.assertNotIn("urdf", canonical["base"]["model"])
            with open(os.path.join(models, "paper.urdf")) as f:
                self.assertEqual(canonical["base"]["model"]["urdf_text"], f.read())
            (_, rows), (_, ref_rows) = read_results(out), read_results(ref_out)
            self.assertEqual(len(rows), 2)
            drop = lambda row: {k: v for k, v in row.items() if k not in ("scenario",)}
            self.assertEqual([drop(r) for r in rows], [drop(r) for r in ref_rows])
            # A URDF the base file names that is not there: the error names both files.
            os.remove(os.path.join(tmp, "specs", "paper.urdf"))
            r = amsim("study", spec, "--out", os.path.join(tmp, "out2"))
            self.assertEqual(r.returncode, 2, r.stderr)
            self.assertIn("paper.urdf", r.stderr)
            self.assertIn("vehicle.json", r.stderr)

    def test_a_dual_arm_study_has_a_column_per_joint_and_equals_run(self):
        models = os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../models")
        coords = ["x", "y", "z", "phi", "theta", "psi", "left_shoulder", "left_elbow", "right_shoulder", "right_elbow"]
        with tempfile.TemporaryDirectory() as tmp:
            shutil.copy(os.path.join(models, "dual_arm.json"), os.path.join(tmp, "vehicle.json"))
            shutil.copy(os.path.join(models, "dual_arm.urdf"), os.path.join(tmp, "dual_arm.urdf"))
            spec = write_spec(tmp, {"base": "vehicle.json", "controllers": ["anftsmc", "smc"],
                                    "grid": {"duration": [0.1], "initial.xi.left_elbow": [0, 0.2]}})
            out = os.path.join(tmp, "out")
            r = amsim("study", spec, "--out", out, "--jobs", "2")
            self.assertEqual(r.returncode, 0, r.stderr)
            _, rows = read_results(out)
            self.assertEqual(len(rows), 4)
            self.assertEqual(list(rows[0].keys())[6:], [f"{m}.{c}" for m in METRICS for c in coords])
            for row in rows:
                run = amsim("run", "--scenario", os.path.join(tmp, "vehicle.json"), "--controller", row["controller"],
                            "--set", "duration=" + row["duration"],
                            "--set", "initial.xi.left_elbow=" + row["initial.xi.left_elbow"], "--json")
                self.assertEqual(run.returncode, 0, run.stderr)
                expected = json.loads(run.stdout)
                for m in METRICS:
                    for c in coords:
                        cell = row[f"{m}.{c}"]
                        self.assertEqual(float(cell) if cell else None, expected[m][c], (row["index"], m, c))
            summary = json.loads(read_bytes(out, "summary.json"))
            self.assertEqual(summary["groups"][0]["rms"]["right_elbow"]["mean"], float(rows[0]["rms.right_elbow"]))
            self.assertIn("rms left_elbow", r.stdout)
            # A run that changes the vehicle would change the columns: refused, naming the field.
            with open(os.path.join(models, "arm3_pyp.urdf")) as f:
                arm3 = f.read()
            other = write_spec(tmp, {"base": "vehicle.json", "grid": {"model.urdf_text": [arm3]}}, name="other.json")
            r = amsim("study", other, "--out", os.path.join(tmp, "out2"))
            self.assertEqual(r.returncode, 2, r.stderr)
            self.assertIn("grid.model.urdf_text", r.stderr)
            self.assertIn("9 coordinates; the base's has 10", r.stderr)

    def test_set_takes_list_indices(self):
        by_index = amsim("run", "--set", "duration=0.05", "--set", "initial.xi[2]=0.1",
                         "--set", "disturbance[0].amplitude=2", "--json")
        dotted = amsim("run", "--set", "duration=0.05", "--set", "initial.xi.2=0.1",
                       "--set", "disturbance.0.amplitude=2", "--json")
        plain = amsim("run", "--set", "duration=0.05", "--json")
        self.assertEqual(by_index.returncode, 0, by_index.stderr)
        self.assertEqual(by_index.stdout, dotted.stdout)
        self.assertNotEqual(by_index.stdout, plain.stdout)
        out_of_range = amsim("run", "--set", "disturbance[4].amplitude=2")
        self.assertEqual(out_of_range.returncode, 2)
        self.assertIn("disturbance.4", out_of_range.stderr)


    def test_progress_shows_runs_rate_and_eta_on_a_terminal_only(self):
        spec_doc = {"base": {"preset": "paper", "duration": 3}, "controllers": ["anftsmc"], "samples": 6,
                    "random": {"uncertainty.M_scale": {"dist": "uniform", "low": 0.7, "high": 0.9}}}
        with tempfile.TemporaryDirectory() as tmp:
            spec = write_spec(tmp, spec_doc)
            piped = amsim("study", spec, "--out", os.path.join(tmp, "piped"), "--jobs", "1")
            self.assertEqual(piped.returncode, 0, piped.stderr)
            self.assertNotIn("runs/s", piped.stderr)
            if shutil.which("script"):
                out = os.path.join(tmp, "tty")
                tty = subprocess.run(["script", "-qec", f"{AMSIM} study {spec} --out {out} --jobs 1", "/dev/null"],
                                     capture_output=True, text=True, timeout=120)
                self.assertIn("/6 runs, ", tty.stdout)
                self.assertIn(" runs/s", tty.stdout)
                self.assertIn("ETA", tty.stdout)


class ShardsAndMerge(unittest.TestCase):
    def test_four_shards_merged_equal_the_unsharded_study(self):
        with tempfile.TemporaryDirectory() as tmp:
            spec = write_spec(tmp, MONTE_CARLO)
            whole = os.path.join(tmp, "whole")
            r = amsim("study", spec, "--out", whole, "--jobs", "2")
            self.assertEqual(r.returncode, 0, r.stderr)
            shards = []
            for i in range(4):
                d = os.path.join(tmp, f"shard-{i}")
                if i == 3:  # the Slurm array variables stand in for --shard
                    r = amsim("study", spec, "--out", d, "--jobs", "1",
                              env={"SLURM_ARRAY_TASK_ID": "3", "SLURM_ARRAY_TASK_COUNT": "4"})
                else:
                    r = amsim("study", spec, "--out", d, "--jobs", "1", "--shard", f"{i}/4")
                self.assertEqual(r.returncode, 0, r.stderr)
                _, rows = read_results(d)
                self.assertEqual([int(row["index"]) for row in rows], list(range(i, 12, 4)))
                shards.append(d)
            merged = os.path.join(tmp, "merged")
            r = amsim("study", "merge", "--out", merged, *shards)
            self.assertEqual(r.returncode, 0, r.stderr)
            for name in OUTPUTS:
                self.assertEqual(read_bytes(merged, name), read_bytes(whole, name), name)

            # Missing shards are named by their run indices; nothing is written.
            partial = os.path.join(tmp, "partial")
            r = amsim("study", "merge", "--out", partial, *shards[:3])
            self.assertEqual(r.returncode, 2)
            self.assertIn("3 of 12 runs are missing (indices 3, 7, 11)", r.stderr)
            self.assertFalse(os.path.exists(os.path.join(partial, "results.csv")))

            # A shard of another study is refused.
            other = write_spec(tmp, {**MONTE_CARLO, "seed": 8}, "other.json")
            other_dir = os.path.join(tmp, "other-shard")
            r = amsim("study", other, "--out", other_dir, "--shard", "3/4")
            self.assertEqual(r.returncode, 0, r.stderr)
            r = amsim("study", "merge", "--out", partial, *shards[:3], other_dir)
            self.assertEqual(r.returncode, 2)
            self.assertIn("refusing to merge different studies", r.stderr)

    def test_random_draws_depend_on_the_run_only(self):
        with tempfile.TemporaryDirectory() as tmp:
            spec = write_spec(tmp, MONTE_CARLO)
            a, b = os.path.join(tmp, "a"), os.path.join(tmp, "b")
            self.assertEqual(amsim("study", spec, "--out", a, "--jobs", "2").returncode, 0)
            self.assertEqual(amsim("study", spec, "--out", b, "--jobs", "1").returncode, 0)
            self.assertEqual(read_bytes(a, "results.csv"), read_bytes(b, "results.csv"))
            _, rows = read_results(a)
            draws = {(r["uncertainty.M_scale"], r["initial.xi[2]"]) for r in rows}
            self.assertEqual(len(draws), 6)  # 2 grid points x 3 samples; both controllers share them
            for r in rows:
                self.assertTrue(-0.1 <= float(r["initial.xi[2]"]) <= 0.1)


class Schema(unittest.TestCase):
    def test_the_schema_accepts_the_specs_used_here_and_refuses_bad_ones(self):
        try:
            import jsonschema
        except ImportError:
            self.skipTest("python3-jsonschema is not installed")
        with open(os.path.join(os.path.dirname(__file__), "../../docs/study.schema.json")) as f:
            schema = json.load(f)
        jsonschema.Draft202012Validator.check_schema(schema)
        validator = jsonschema.Draft202012Validator(schema)
        for spec in [MONTE_CARLO, {"base": "paper"}, {},
                     {"grid": {"initial.xi[2]": [0, 0.1], "model.links[1].length": [0.15]}}]:
            self.assertEqual(list(validator.iter_errors(spec)), [], spec)
        # What the schema alone can tell (paths, ranges and value checks need amsim itself).
        for spec in [{"grid": {"duration": []}}, {"samples": 0}, {"samples": 1.5}, {"grid": {"initial.xi[2": [0.1]}},
                     {"random": {"dt": {"dist": "cauchy"}}}, {"random": {"dt": {"dist": "normal", "mean": 0.8}}},
                     {"controllers": ["pid"]}, {"controllers": []}, {"grid": {"controller.type": ["smc"]}},
                     {"samplez": 3}, {"seed": -1}]:
            self.assertNotEqual(list(validator.iter_errors(spec)), [], spec)


class Resume(unittest.TestCase):
    def test_a_killed_study_resumes_and_gives_identical_output(self):
        spec_doc = {"base": {"preset": "paper", "duration": 0.2}, "controllers": ["nftsmc"],
                    "random": {"uncertainty.M_scale": {"dist": "uniform", "low": 0.7, "high": 0.9}},
                    "samples": 24, "seed": 3}
        with tempfile.TemporaryDirectory() as tmp:
            spec = write_spec(tmp, spec_doc)
            out = os.path.join(tmp, "killed")
            journal = os.path.join(out, "runs.journal")
            proc = subprocess.Popen([AMSIM, "study", spec, "--out", out, "--jobs", "1"],
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            deadline = time.monotonic() + 120
            done = 0
            while time.monotonic() < deadline and proc.poll() is None:
                if os.path.exists(journal):
                    with open(journal) as f:
                        done = sum(1 for line in f if line.endswith("\n")) - 1
                    if done >= 4:
                        break
                time.sleep(0.02)
            self.assertIsNone(proc.poll(), "the study finished before it could be killed")
            busy = amsim("study", spec, "--out", out)
            self.assertEqual(busy.returncode, 2)
            self.assertIn("another amsim study is writing", busy.stderr)
            proc.send_signal(signal.SIGKILL)
            proc.wait()
            self.assertFalse(os.path.exists(os.path.join(out, "results.csv")))
            with open(journal) as f:
                kept = sum(1 for line in f if line.endswith("\n")) - 1
            self.assertGreaterEqual(kept, 4)

            r = amsim("study", spec, "--out", out, "--jobs", "2")
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn(f"{kept} already done, {24 - kept} to run", r.stderr)
            self.assertFalse(os.path.exists(journal))

            fresh = os.path.join(tmp, "fresh")
            self.assertEqual(amsim("study", spec, "--out", fresh, "--jobs", "2").returncode, 0)
            for name in OUTPUTS:
                self.assertEqual(read_bytes(out, name), read_bytes(fresh, name), name)

            again = amsim("study", spec, "--out", out)
            self.assertEqual(again.returncode, 0, again.stderr)
            self.assertIn("24 already done, 0 to run", again.stderr)
            self.assertEqual(read_bytes(out, "results.csv"), read_bytes(fresh, "results.csv"))

            # Another spec never reuses (or overwrites) that folder.
            other = write_spec(tmp, {**spec_doc, "seed": 4}, "other.json")
            r = amsim("study", other, "--out", out)
            self.assertEqual(r.returncode, 2)
            self.assertIn("holds another study", r.stderr)


class BadSpecs(unittest.TestCase):
    CASES = [
        # (spec fields over a valid base, the field the error must name)
        ({"grid": {"controller.gains.kk": [1]}}, "grid.controller.gains.kk"),
        ({"grid": {"uncertainty.M_scal": [0.8]}}, "grid.uncertainty.M_scal"),
        ({"grid": {"duration": []}}, "grid.duration"),
        ({"samples": 0}, "samples"),
        ({"samples": 1.5}, "samples"),
        ({"grid": {"initial.xi[9]": [0.1]}}, "grid.initial.xi[9]"),
        ({"grid": {"disturbance[3].amplitude": [1]}}, "grid.disturbance[3].amplitude"),
        ({"grid": {"initial.xi[2": [0.1]}}, "grid.initial.xi[2"),
        ({"random": {"uncertainty.M_scale": {"dist": "cauchy"}}}, "random.uncertainty.M_scale.dist"),
        ({"random": {"uncertainty.M_scale": {"dist": "uniform", "low": 1, "high": 0.5}}},
         "random.uncertainty.M_scale.high"),
        ({"random": {"uncertainty.M_scale": {"dist": "normal", "mean": 0.8}}}, "random.uncertainty.M_scale.std"),
        ({"random": {"dt": {"dist": "loguniform", "low": 0, "high": 1e-3}}}, "random.dt.low"),
        ({"grid": {"dt": [1e-4]}, "random": {"dt": {"dist": "uniform", "low": 1e-5, "high": 1e-4}}}, "random.dt"),
        ({"controllers": ["anftsmc", "pid"]}, "controllers.1"),
        ({"controllers": []}, "controllers"),
        ({"grid": {"controller.type": ["smc"]}}, "grid.controller.type"),
        ({"grid": {"controller.gains.k": [-1]}}, "grid.controller.gains.k"),
        ({"samplez": 3}, "samplez"),
        ({"convergence": "yes"}, "convergence"),
        ({"base": {"preset": "paper", "duration": None}}, "base"),
        ({"base": "no-such-file.json"}, "base"),
    ]

    def test_bad_specs_name_the_field(self):
        with tempfile.TemporaryDirectory() as tmp:
            for fields, field in self.CASES:
                with self.subTest(field=field, spec=fields):
                    spec = {"base": {"preset": "paper", "duration": 0.05}, **fields}
                    r = amsim("study", write_spec(tmp, spec), "--out", os.path.join(tmp, "out"))
                    self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
                    self.assertIn(f"[field {field}]", r.stderr)
                    self.assertFalse(os.path.exists(os.path.join(tmp, "out")))

    def test_non_finite_numbers_are_refused_with_their_place(self):
        with tempfile.TemporaryDirectory() as tmp:
            spec = write_spec(tmp, {"base": {"preset": "paper", "duration": 0.05}, "grid": {"duration": [1, "1e999"]}})
            r = amsim("study", spec, "--out", os.path.join(tmp, "out"))
            self.assertEqual(r.returncode, 2)
            self.assertIn("not valid JSON", r.stderr)
            self.assertIn("1e999", r.stderr)

    def test_a_rejected_draw_is_an_invalid_row_not_a_failed_study(self):
        spec_doc = {"base": {"preset": "paper", "duration": 0.05}, "samples": 8, "seed": 5,
                    "random": {"controller.gains.k": {"dist": "normal", "mean": 1, "std": 5}}}
        with tempfile.TemporaryDirectory() as tmp:
            out = os.path.join(tmp, "out")
            r = amsim("study", write_spec(tmp, spec_doc), "--out", out)
            self.assertEqual(r.returncode, 0, r.stderr)
            _, rows = read_results(out)
            invalid = [row for row in rows if row["status"] == "invalid"]
            self.assertTrue(invalid and len(invalid) < 8, [row["controller.gains.k"] for row in rows])
            for row in invalid:
                self.assertLessEqual(float(row["controller.gains.k"]), 0)
                self.assertEqual(row["rms.x"], "")
            self.assertIn(f"{len(invalid)} runs were not run", r.stderr)
            summary = json.loads(read_bytes(out, "summary.json"))
            self.assertEqual(summary["groups"][0]["invalid"], len(invalid))
            self.assertEqual(summary["groups"][0]["count"], 8)

    def test_bad_flags(self):
        with tempfile.TemporaryDirectory() as tmp:
            spec = write_spec(tmp, {"base": {"preset": "paper", "duration": 0.05}})
            for shard in ["4/4", "1", "a/b", "0/0"]:
                r = amsim("study", spec, "--shard", shard, "--out", os.path.join(tmp, "o"))
                self.assertEqual(r.returncode, 2, shard)
                self.assertIn("--shard", r.stderr)
            r = amsim("study", os.path.join(tmp, "missing.json"))
            self.assertEqual(r.returncode, 2)
            self.assertIn("cannot read study spec", r.stderr)


if __name__ == "__main__":
    unittest.main()
