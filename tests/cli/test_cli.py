"""The amsim command line end to end: run, compare, model, presets, schema, and the
errors a user gets for bad flags and bad scenario fields."""
import csv
import json
import os
import shutil
import subprocess
import tempfile
import unittest

AMSIM = os.environ.get("AMSIM_BINARY", os.path.join(os.path.dirname(__file__), "../../build/amsim"))
COORDS = ["x", "y", "z", "phi", "theta", "psi", "q1", "q2"]


def amsim(*args, stdin=None):
    return subprocess.run([AMSIM, *args], input=stdin, capture_output=True, text=True, timeout=120)


class RunCommand(unittest.TestCase):
    def test_json_summary_has_the_documented_fields(self):
        r = amsim("run", "--scenario", "paper", "--set", "duration=1.5", "--json")
        self.assertEqual(r.returncode, 0, r.stderr)
        out = json.loads(r.stdout)
        self.assertEqual(out["status"], "finished")
        self.assertEqual(out["steps"], 15000)
        self.assertAlmostEqual(out["t_end"], 1.5)
        self.assertEqual(out["controller"], "anftsmc")
        for key in ["rms", "max_abs", "final", "chattering", "peak_u"]:
            self.assertEqual(sorted(out[key]), sorted(COORDS), key)
            for c in COORDS:
                self.assertIsInstance(out[key][c], float, (key, c))

    def test_flags_override_the_scenario(self):
        r = amsim("run", "--scenario", "paper", "--controller", "smc", "--dt", "0.0002",
                  "--set", "duration=0.2", "--set", "controller.gains.kappa=25", "--json")
        self.assertEqual(r.returncode, 0, r.stderr)
        out = json.loads(r.stdout)
        self.assertEqual(out["controller"], "smc")
        self.assertEqual(out["steps"], 1000)

    def test_same_scenario_twice_gives_identical_output(self):
        a = amsim("run", "--scenario", "paper", "--set", "duration=0.3", "--json")
        b = amsim("run", "--scenario", "paper", "--set", "duration=0.3", "--json")
        self.assertEqual(a.stdout, b.stdout)

    def test_csv_output_has_a_header_and_every_sample(self):
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "samples.csv")
            r = amsim("run", "--scenario", "paper", "--set", "duration=0.05", "--out", path)
            self.assertEqual(r.returncode, 0, r.stderr)
            with open(path, newline="") as f:
                rows = list(csv.reader(f))
            self.assertEqual(rows[0][0], "t [s]")
            self.assertIn("u_q2 [N m]", rows[0])
            self.assertEqual(len(rows), 1 + 501)  # t = 0 and every step to 0.05 s
            self.assertEqual(float(rows[-1][0]), 0.05)
            self.assertTrue(all(len(row) == len(rows[0]) for row in rows))

    def test_a_scenario_file_starts_from_a_preset(self):
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "s.json")
            with open(path, "w") as f:
                json.dump({"preset": "paper-l015", "duration": 0.1, "controller": {"type": "nftsmc"}}, f)
            r = amsim("run", "--scenario", path, "--json")
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertEqual(json.loads(r.stdout)["controller"], "nftsmc")

    def test_printed_gains_diverge_and_say_so(self):
        r = amsim("run", "--scenario", "paper-printed", "--json")
        self.assertEqual(r.returncode, 3, r.stderr)
        out = json.loads(r.stdout)
        self.assertEqual(out["status"], "diverged")
        self.assertLess(out["t_end"], 0.1)
        self.assertIn("smaller dt", out["message"])
        human = amsim("run", "--scenario", "paper-printed")
        self.assertEqual(human.returncode, 3)
        self.assertIn("DIVERGED", human.stdout)

    def test_progress_shows_on_a_terminal_only(self):
        piped = amsim("run", "--scenario", "paper", "--set", "duration=0.5")
        self.assertNotIn("[", piped.stderr)
        if shutil.which("script"):
            tty = subprocess.run(["script", "-qec", f"{AMSIM} run --scenario paper --set duration=3", "/dev/null"],
                                 capture_output=True, text=True, timeout=120)
            self.assertIn("%", tty.stdout)


class BadInput(unittest.TestCase):
    def check(self, args, code, *fragments):
        r = amsim(*args)
        self.assertEqual(r.returncode, code, (args, r.stdout, r.stderr))
        for fragment in fragments:
            self.assertIn(fragment, r.stderr, args)

    def test_bad_flags_and_fields_name_the_problem(self):
        self.check(["run", "--controller", "pid"], 105, "--controller")
        self.check(["run", "--dt", "-1"], 105, "--dt")
        self.check(["run", "--frobnicate"], 109, "frobnicate")
        self.check(["run", "--scenario", "nope"], 2, "neither a preset", "paper-l015")
        self.check(["run", "--set", "controller.gains.k=-1"], 2, "controller.gains.k", "> 0")
        self.check(["run", "--set", "controller.gains.kk=1"], 2, "did you mean 'k'")
        self.check(["run", "--set", "duration"], 2, "path=value")
        self.check(["run", "--set", "model.links.1.length=abc"], 2, "model.links.1.length", "expected a number")
        self.check(["run", "--set", "dt=0.00015", "--set", "controller.sample_period=0.0002"], 2,
                   "controller.sample_period")
        self.check(["compare", "--set", "reference.w=1"], 2, "reference.w")
        self.check([], 106)

    def test_controller_flags_name_the_problem(self):
        # Checked before any connection: no server is needed to be told.
        base = ["controller", "--session", "x", "--law", "smc", "--server", "http://127.0.0.1:9"]
        self.check(base + ["--encoding", "msgpack"], 105, "--encoding")
        self.check(base + ["--fields", "xi,xi_dott"], 2, "unknown request field 'xi_dott'")
        self.check(base + ["--fields", "xi,xi_dot,e"], 2, "--fields must include Ts")
        self.check(base + ["--transport", "dds", "--encoding", "binary"], 2, "--encoding and --fields are for --transport websocket")

    def test_a_file_that_is_not_json(self):
        with tempfile.NamedTemporaryFile("w", suffix=".json") as f:
            f.write("{not json")
            f.flush()
            self.check(["run", "--scenario", f.name], 2, "not valid JSON")


class CompareCommand(unittest.TestCase):
    def test_convergence_check_on_run_and_compare(self):
        r = amsim("run", "--scenario", "paper", "--set", "duration=0.5", "--convergence", "--json")
        self.assertEqual(r.returncode, 0, r.stderr)
        out = json.loads(r.stdout)
        conv = out["convergence"]
        self.assertEqual(sorted(conv), sorted(["rms", "max_abs", "final", "peak_u", "integral_u_sq"]))
        for metric in conv.values():
            self.assertEqual(sorted(metric), sorted(COORDS))
            for entry in metric.values():
                self.assertEqual(sorted(entry), ["converged", "error_estimate", "order", "relative_change"])
        for c in ["q2", "x", "phi"]:  # the interactive step is too coarse for these
            self.assertFalse(conv["rms"][c]["converged"], c)
        plain = json.loads(amsim("run", "--scenario", "paper", "--set", "duration=0.5", "--json").stdout)
        self.assertEqual(plain["rms"], out["rms"])  # the dt-run is the plain run

        text = amsim("run", "--scenario", "paper", "--set", "duration=0.1", "--convergence")
        self.assertEqual(text.returncode, 0, text.stderr)
        self.assertIn("convergence: dt = 0.0001, 5e-05, 2.5e-05 s", text.stdout)
        self.assertIn("error est.", text.stdout)

        both = amsim("compare", "--scenario", "paper", "--set", "duration=0.05", "--convergence", "--json")
        self.assertEqual(both.returncode, 0, both.stderr)
        for law in json.loads(both.stdout).values():
            self.assertIn("q2", law["convergence"]["rms"])

        bad = amsim("run", "--scenario", "paper", "--set", "duration=0.1", "--set", "controller.sample_period=0.0001",
                    "--dt", "0.0001", "--convergence")
        self.assertEqual(bad.returncode, 0, bad.stderr)  # a sample period of dt is a whole multiple of dt/4
        bad = amsim("run", "--scenario", "paper", "--set", "duration=0.1", "--set", "actuators.limits=-1", "--convergence")
        self.assertEqual(bad.returncode, 2)
        self.assertIn("actuators.limits.x", bad.stderr)

    def test_compare_table_marks_what_the_convergence_check_finds_not_converged(self):
        args = ["compare", "--scenario", "paper", "--set", "duration=0.2"]
        report = json.loads(amsim(*args, "--convergence", "--json").stdout)
        text = amsim(*args, "--convergence")
        self.assertEqual(text.returncode, 0, text.stderr)
        self.assertIn("Convergence checked at dt, dt/2, dt/4 = 0.0001, 5e-05, 2.5e-05 s", text.stdout)
        rows = {}
        for line in text.stdout.splitlines():
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if cells and cells[0].split(" ")[0] in COORDS and len(cells) >= 4 and cells[0].endswith(")"):
                rows.setdefault(cells[0].split(" ")[0], cells[1:4])
        self.assertEqual(sorted(rows), sorted(COORDS))
        marked = unmarked = 0
        for i, law in enumerate(["anftsmc", "nftsmc", "smc"]):
            for c in COORDS:
                converged = report[law]["convergence"]["rms"][c]["converged"]
                self.assertEqual("±" not in rows[c][i], converged, f"{law} {c}: {rows[c][i]}")
                marked += not converged
                unmarked += converged
        self.assertGreater(marked, 0)    # ANFTSMC+NDO at the interactive step
        self.assertGreater(unmarked, 0)  # the baselines
        plain = amsim(*args)
        self.assertNotIn("±", plain.stdout)
        self.assertIn("Not checked for convergence", plain.stdout)

    def test_the_discretization_is_a_scenario_field(self):
        r = amsim("run", "--scenario", "paper-implicit", "--set", "duration=0.05", "--json")
        self.assertEqual(r.returncode, 0, r.stderr)
        same = amsim("run", "--scenario", "paper", "--set", "duration=0.05", "--set", "controller.discretization=implicit",
                     "--json")
        self.assertEqual(json.loads(same.stdout)["rms"], json.loads(r.stdout)["rms"])
        explicit = amsim("run", "--scenario", "paper", "--set", "duration=0.05", "--json")
        self.assertNotEqual(json.loads(explicit.stdout)["rms"], json.loads(r.stdout)["rms"])
        text = amsim("run", "--scenario", "paper-implicit", "--set", "duration=0.05")
        self.assertIn("implicit discretization", text.stdout)
        bad = amsim("run", "--scenario", "paper", "--set", "controller.discretization=midpoint")
        self.assertEqual(bad.returncode, 2, bad.stderr)
        self.assertIn('controller.discretization must be one of "explicit", "implicit"', bad.stderr)

    def test_actuator_limits_hold_and_saturation_is_reported(self):
        r = amsim("run", "--scenario", "paper-limited", "--set", "duration=0.3", "--json")
        self.assertIn(r.returncode, (0, 3), r.stderr)
        out = json.loads(r.stdout)
        self.assertLessEqual(out["peak_u"]["z"], 41.0)
        self.assertLessEqual(out["peak_u"]["q2"], 1.5)
        self.assertGreater(out["saturated_fraction"]["z"], 0.0)
        self.assertEqual(json.loads(amsim("run", "--scenario", "paper", "--set", "duration=0.1", "--json").stdout)
                         ["saturated_fraction"]["z"], 0.0)

    def test_paper_ranking(self):
        r = amsim("compare", "--scenario", "paper", "--json")
        self.assertEqual(r.returncode, 0, r.stderr)
        out = json.loads(r.stdout)
        self.assertEqual(sorted(out), ["anftsmc", "nftsmc", "smc"])
        rms = {c: out[c]["rms"] for c in out}
        for c in out:
            self.assertEqual(out[c]["status"], "finished")
        # The paper's claim: ANFTSMC+NDO beats both baselines on joint 2 and SMC on x, y, z, psi.
        self.assertLess(rms["anftsmc"]["q2"], rms["nftsmc"]["q2"])
        self.assertLess(rms["anftsmc"]["q2"], rms["smc"]["q2"])
        for coord in ["x", "y", "z", "psi"]:
            self.assertLess(rms["anftsmc"][coord], rms["smc"][coord], coord)

    def test_markdown_report_with_the_papers_table(self):
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "report.md")
            r = amsim("compare", "--scenario", "paper", "--set", "duration=1.2", "--out", path)
            self.assertEqual(r.returncode, 0, r.stderr)
            with open(path) as f:
                report = f.read()
            self.assertIn("| q2 (rad) |", report)
            self.assertIn("paper ANFTSMC", report)
            self.assertIn("0.4662", report)  # the paper's Table 2 value for q2
            self.assertIn("Chattering", report)


class OtherCommands(unittest.TestCase):
    def test_presets_and_schema(self):
        r = amsim("presets", "--json")
        self.assertEqual(r.returncode, 0)
        presets = json.loads(r.stdout)
        self.assertEqual(sorted(presets), ["arm3-pyp", "dual-arm", "paper", "paper-converged", "paper-implicit", "paper-l015",
                                           "paper-l015-converged", "paper-l015-implicit", "paper-limited",
                                           "paper-printed"])
        self.assertEqual(presets["paper-implicit"]["controller"]["discretization"], "implicit")
        self.assertEqual(presets["paper"]["controller"]["discretization"], "explicit")
        self.assertEqual(presets["paper-l015"]["model"]["links"][1]["length"], 0.15)
        schema = json.loads(amsim("schema").stdout)
        self.assertIn("controller", schema["properties"])

    def test_model_reads_states_and_writes_terms(self):
        line = json.dumps({"xi": [0, 0, 1, 0.1, 0.2, 0.3, 0.5, -0.5], "xi_dot": [0.1] * 8})
        r = amsim("model", "--scenario", "paper", stdin=line + "\n" + line + "\n")
        self.assertEqual(r.returncode, 0, r.stderr)
        outs = [json.loads(l) for l in r.stdout.splitlines()]
        self.assertEqual(len(outs), 2)
        M = outs[0]["M"]
        self.assertEqual(len(M), 8)
        self.assertAlmostEqual(M[0][0], 2.099)
        for i in range(8):
            for j in range(8):
                self.assertAlmostEqual(M[i][j], M[j][i], places=14)
        self.assertAlmostEqual(outs[0]["G"][2], 2.099 * 9.81)


if __name__ == "__main__":
    unittest.main()
