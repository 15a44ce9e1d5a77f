"""deploy/slurm/study.sbatch on a real single-node Slurm: munged, slurmctld and slurmd
from Debian, started in a temporary folder on this machine (traffic on 127.0.0.1 only),
a 4-task array submitted the way a user does it (sbatch --wait, no AMSIM_BIN), the shards
merged and compared byte for byte with the same study run locally; every daemon this
test started is stopped by its PID afterwards."""
import json
import os
import shutil
import socket
import subprocess
import tempfile
import time
import unittest

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "../.."))
AMSIM = os.environ.get("AMSIM_BINARY", os.path.join(REPO, "build/amsim"))
SBATCH_SCRIPT = os.path.join(REPO, "deploy/slurm/study.sbatch")
SPEC = {
    "base": {"preset": "paper", "duration": 0.1},
    "controllers": ["anftsmc", "nftsmc"],
    "grid": {"uncertainty.M_scale": [0.75, 0.85]},
    "random": {"initial.xi[6]": {"dist": "normal", "mean": 0.0, "std": 0.05}},
    "samples": 2,
    "seed": 11,
}


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def missing_tools():
    tools = ["munged", "mungekey", "munge", "unmunge", "slurmctld", "slurmd", "sbatch", "squeue", "sinfo",
             "scancel", "setpriv"]
    return [t for t in tools if shutil.which(t) is None]


@unittest.skipUnless(os.geteuid() == 0, "a private Slurm cluster needs root (slurmd runs jobs as their user)")
@unittest.skipIf(missing_tools(), f"missing {missing_tools()} (scripts/bootstrap --test installs slurm-wlm and munge)")
class SlurmArray(unittest.TestCase):
    def setUp(self):
        self.procs = []
        self.root = tempfile.mkdtemp(prefix="amsim-slurm-")
        os.chmod(self.root, 0o755)  # user munge must enter it
        self.addCleanup(self.teardown_cluster)
        self.start_cluster()

    def log_tail(self, name):
        path = os.path.join(self.root, name)
        if not os.path.exists(path):
            return ""
        with open(path, errors="replace") as f:
            return f"--- {name}\n" + "".join(f.readlines()[-20:])

    def start_cluster(self):
        d = self.root
        munge_dir = os.path.join(d, "munge")
        os.mkdir(munge_dir)
        key = os.path.join(munge_dir, "munge.key")
        subprocess.run(["mungekey", "-c", "-k", key], check=True, capture_output=True)
        shutil.chown(munge_dir, "munge", "munge")
        shutil.chown(key, "munge", "munge")
        os.chmod(munge_dir, 0o755)
        os.chmod(key, 0o600)
        self.socket = os.path.join(munge_dir, "munge.socket")
        self.spawn(["setpriv", "--reuid=munge", "--regid=munge", "--init-groups", "munged", "-F",
                    f"--socket={self.socket}", f"--key-file={key}", f"--log-file={munge_dir}/munged.log",
                    f"--pid-file={munge_dir}/munged.pid", f"--seed-file={munge_dir}/munged.seed"], "munged.out")
        self.wait_for(self.munge_works, 20, "munged")

        host = socket.gethostname()
        memory = subprocess.run(["slurmd", "-C"], capture_output=True, text=True, check=True).stdout
        real_memory = next(w.split("=")[1] for w in memory.split() if w.startswith("RealMemory="))
        cpus = os.cpu_count()
        for sub in ["state", "spool"]:
            os.mkdir(os.path.join(d, sub))
        conf = os.path.join(d, "slurm.conf")
        with open(conf, "w") as f:
            f.write(f"""ClusterName=amsimtest
SlurmctldHost={host}(127.0.0.1)
SlurmUser=root
AuthType=auth/munge
AuthInfo=socket={self.socket}
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SlurmctldPort={free_port()}
SlurmdPort={free_port()}
StateSaveLocation={d}/state
SlurmdSpoolDir={d}/spool
SlurmctldPidFile={d}/slurmctld.pid
SlurmdPidFile={d}/slurmd.pid
SlurmctldLogFile={d}/slurmctld.log
SlurmdLogFile={d}/slurmd.log
NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} RealMemory={real_memory}
PartitionName=debug Nodes={host} Default=YES MaxTime=INFINITE State=UP
""")
        self.env = {**os.environ, "SLURM_CONF": conf}
        self.env.pop("AMSIM_BIN", None)
        self.spawn(["slurmctld", "-D", "-i", "-f", conf], "slurmctld.out")
        self.spawn(["slurmd", "-D", "-f", conf, "-N", host], "slurmd.out")
        self.wait_for(self.node_idle, 60, "the Slurm node to become idle")

    def spawn(self, argv, log_name):
        log = open(os.path.join(self.root, log_name), "w")
        self.addCleanup(log.close)
        self.procs.append(subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT,
                                           env=getattr(self, "env", None), cwd=self.root))

    def munge_works(self):
        cred = subprocess.run(["munge", "-S", self.socket, "-n"], capture_output=True)
        return cred.returncode == 0 and subprocess.run(
            ["unmunge", "-S", self.socket], input=cred.stdout, capture_output=True).returncode == 0

    def node_idle(self):
        r = subprocess.run(["sinfo", "-h", "-o", "%t"], capture_output=True, text=True, env=self.env)
        return r.returncode == 0 and r.stdout.strip() == "idle"

    def wait_for(self, ready, seconds, what):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            for p in self.procs:
                if p.poll() is not None:
                    self.fail(f"{p.args[0]} exited with {p.returncode} while waiting for {what}\n" +
                              "".join(self.log_tail(n) for n in os.listdir(self.root) if n.endswith((".log", ".out"))))
            if ready():
                return
            time.sleep(0.2)
        self.fail(f"timed out waiting for {what}\n" + self.log_tail("slurmctld.log") + self.log_tail("slurmd.log"))

    def teardown_cluster(self):
        env = getattr(self, "env", None)
        if env and len(self.procs) == 3 and self.procs[1].poll() is None:
            subprocess.run(["scancel", "-u", "root"], env=env, capture_output=True)
            deadline = time.monotonic() + 30  # job steps outlive slurmd: drain them first
            while time.monotonic() < deadline:
                r = subprocess.run(["squeue", "-h"], capture_output=True, text=True, env=env)
                if r.returncode != 0 or not r.stdout.strip():
                    break
                time.sleep(0.2)
        for p in reversed(self.procs):
            if p.poll() is None:
                p.terminate()
                try:
                    p.wait(10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
        shutil.rmtree(self.root, ignore_errors=True)

    def test_a_four_task_array_merges_into_the_local_study(self):
        work = os.path.join(self.root, "work")
        os.mkdir(work)
        spec = os.path.join(work, "spec.json")
        with open(spec, "w") as f:
            json.dump(SPEC, f)
        local = os.path.join(work, "local")
        r = subprocess.run([AMSIM, "study", spec, "--out", local], capture_output=True, text=True, timeout=300)
        self.assertEqual(r.returncode, 0, r.stderr)

        # Submitted as a user would, from the checkout: the script finds build/amsim from
        # SLURM_SUBMIT_DIR (the build folder may live elsewhere when AMSIM_BINARY says so).
        submit_dir = REPO if os.path.realpath(AMSIM) == os.path.realpath(os.path.join(REPO, "build/amsim")) \
            else os.path.dirname(os.path.dirname(os.path.realpath(AMSIM)))
        shards = os.path.join(work, "shards")
        r = subprocess.run(["sbatch", "--wait", "--array=0-3", f"--output={work}/slurm-%A_%a.out",
                            SBATCH_SCRIPT, spec, shards],
                           cwd=submit_dir, env=self.env, capture_output=True, text=True, timeout=600)
        task_logs = ""
        for name in sorted(n for n in os.listdir(work) if n.startswith("slurm-")):
            with open(os.path.join(work, name), errors="replace") as f:
                task_logs += f"--- {name}\n" + f.read()
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr + task_logs + self.log_tail("slurmd.log"))
        self.assertEqual(sorted(os.listdir(shards)), [f"shard-{i}" for i in range(4)])

        merged = os.path.join(work, "merged")
        r = subprocess.run([AMSIM, "study", "merge", "--out", merged,
                            *[os.path.join(shards, f"shard-{i}") for i in range(4)]],
                           capture_output=True, text=True, timeout=120)
        self.assertEqual(r.returncode, 0, r.stderr)
        for name in ["spec.json", "results.csv", "summary.json"]:
            with open(os.path.join(merged, name), "rb") as a, open(os.path.join(local, name), "rb") as b:
                self.assertEqual(a.read(), b.read(), name)


if __name__ == "__main__":
    unittest.main()
