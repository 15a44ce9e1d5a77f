"""The container image's pieces, tested without Docker (no engine on the build machines):
docker/entrypoint.sh runs the real build/amsim against a real `fastdds discovery` server on
loopback, `amsim dds-echo` started through the same entry script receives the session's
samples through that server, the health check script, the staged dashboard, the entry
script's configuration errors, a clean SIGTERM shutdown, and static checks of the
Dockerfile (runtime packages against the binary's libraries) and compose file."""
import fnmatch
import json
import os
import queue
import re
import shutil
import signal
import socket
import subprocess
import tempfile
import threading
import time
import unittest
import urllib.request
import xml.etree.ElementTree as ET

REPO = os.environ.get("AMSIM_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "../.."))
AMSIM = os.path.realpath(os.environ.get("AMSIM_BINARY", os.path.join(REPO, "build/amsim")))
DOCKER = os.path.join(REPO, "docker")
ENTRYPOINT = os.path.join(DOCKER, "entrypoint.sh")
HEALTHCHECK = os.path.join(DOCKER, "healthcheck.sh")
FASTDDS = os.environ.get("AMSIM_FASTDDS", "fastdds")
# Away from the domains of tests/dds (111-121) and of anyone's default (0).
DDS_DOMAIN = "151"
DDS_NS = "{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}"


def clean_env(**settings):
    """The caller's environment without amsim or Fast DDS settings, plus `settings`."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("AMSIM_", "FASTRTPS_", "FASTDDS_")) and k != "ROS_DISCOVERY_SERVER"}
    env["AMSIM_BIN"] = AMSIM
    env.update(settings)
    return env


def free_udp_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def udp_port_bound(port):
    with open("/proc/net/udp") as f:
        return any(line.split()[1].endswith(":%04X" % port) for line in list(f)[1:])


class Lines:
    """Collects a pipe's lines in a thread so that tests can wait for one."""

    def __init__(self, stream):
        self.lines = []
        self._new = queue.Queue()
        self._thread = threading.Thread(target=self._read, args=(stream,), daemon=True)
        self._thread.start()

    def _read(self, stream):
        for line in stream:
            self.lines.append(line.rstrip("\n"))
            self._new.put(None)
        self._new.put(None)

    def wait_for(self, pattern, timeout):
        """The first match of `pattern` in any line so far or within `timeout` s, or None."""
        deadline = time.monotonic() + timeout
        while True:
            for line in list(self.lines):
                m = re.search(pattern, line)
                if m:
                    return m
            remaining = deadline - time.monotonic()
            if remaining <= 0 or (not self._thread.is_alive() and self._new.empty()):
                return None
            try:
                self._new.get(timeout=remaining)
            except queue.Empty:
                pass

    def event(self, name, timeout):
        """The first JSON log line (AMSIM_LOG_FORMAT=json) of event `name`, or None."""
        m = self.wait_for(r'^\{.*"event":"%s"' % re.escape(name), timeout)
        return None if m is None else json.loads(m.string)

    def join(self):
        self._thread.join(timeout=10)

    def text(self):
        return "\n".join(self.lines)


class Process:
    """A child in its own process group, with its stdout and stderr collected."""

    def __init__(self, args, env):
        self.proc = subprocess.Popen(args, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True, start_new_session=True)
        self.out = Lines(self.proc.stdout)
        self.err = Lines(self.proc.stderr)

    def stop(self, timeout=10):
        """SIGTERM, then SIGKILL after `timeout` s, to this child's own group; its exit status."""
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGTERM)
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=10)
            except ProcessLookupError:
                pass
        code = self.proc.wait()
        self.out.join()
        self.err.join()
        self.proc.stdout.close()
        self.proc.stderr.close()
        return code


def start_discovery_server(cleanup):
    """`fastdds discovery` on a free loopback UDP port; returns the port."""
    port = free_udp_port()
    server = Process([FASTDDS, "discovery", "-i", "0", "-l", "127.0.0.1", "-p", str(port)],
                     env=clean_env())
    cleanup(server.stop)
    deadline = time.monotonic() + 20
    while not udp_port_bound(port):
        if server.proc.poll() is not None or time.monotonic() > deadline:
            raise AssertionError("fastdds discovery did not bind UDP port %d: %s" % (port, server.err.text()))
        time.sleep(0.05)
    return port


def start_server(cleanup, data_dir, discovery_port, **settings):
    """docker/entrypoint.sh serving on a free loopback port; returns (process, base URL)."""
    env = clean_env(AMSIM_LISTEN="127.0.0.1:0", AMSIM_DATA_DIR=data_dir, AMSIM_DDS_DOMAIN=DDS_DOMAIN,
                    AMSIM_DISCOVERY_SERVER="127.0.0.1:%d" % discovery_port,
                    AMSIM_DDS_INTERFACE="127.0.0.1", AMSIM_LOG_FORMAT="json", TMPDIR=data_dir + ".tmp",
                    **settings)
    os.makedirs(env["TMPDIR"], exist_ok=True)
    server = Process([ENTRYPOINT], env)
    cleanup(server.stop)
    m = server.out.wait_for(r"listening on 127\.0\.0\.1:(\d+)", 60)
    if m is None:
        raise AssertionError("the server did not start: exit %s\n%s" % (server.proc.poll(), server.err.text()))
    return server, "http://127.0.0.1:%s" % m.group(1)


def http(method, url, body=None, token=None, timeout=20):
    data = None if body is None else json.dumps(body).encode()
    headers = {"Content-Type": "application/json"} if data else {}
    if token:
        headers["Authorization"] = "Bearer " + token
    request = urllib.request.Request(url, data=data, method=method, headers=headers)
    with urllib.request.urlopen(request, timeout=timeout) as response:
        return response.status, response.read()


class EntrypointErrors(unittest.TestCase):
    """Configuration mistakes end with exit status 2 and a message that names the setting."""

    def run_entrypoint(self, *args, **settings):
        env = clean_env(**{"AMSIM_LISTEN": "127.0.0.1:0", "AMSIM_NO_DDS": "1", **settings})
        return subprocess.run([ENTRYPOINT, *args], env=env, capture_output=True, text=True, timeout=30)

    def setUp(self):
        tmp = tempfile.TemporaryDirectory()
        self.addCleanup(tmp.cleanup)
        self.tmp = tmp.name

    def test_data_dir_that_is_a_file(self):
        path = os.path.join(self.tmp, "not-a-dir")
        open(path, "w").close()
        r = self.run_entrypoint(AMSIM_DATA_DIR=path)
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("data directory '%s' (AMSIM_DATA_DIR) exists but is not a directory" % path, r.stderr)

    def test_data_dir_that_cannot_be_created(self):
        blocker = os.path.join(self.tmp, "file")
        open(blocker, "w").close()
        path = os.path.join(blocker, "data")
        r = self.run_entrypoint(AMSIM_DATA_DIR=path)
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("cannot create the data directory '%s'" % path, r.stderr)

    def test_data_dir_not_writable_by_the_user(self):
        path = os.path.join(self.tmp, "data")
        os.mkdir(path, 0o755)
        if os.getuid() == 0:
            # Root writes anywhere: check as the unprivileged user a container would run as.
            setpriv = shutil.which("setpriv")
            if setpriv is None:
                self.skipTest("running as root without setpriv to drop privileges")
            # The clone may sit under a folder that user cannot enter (a 0700 temp dir): give it
            # copies of the entry script and the binary in a folder it can read.
            os.chmod(self.tmp, 0o755)
            entrypoint = shutil.copy(ENTRYPOINT, os.path.join(self.tmp, "entrypoint.sh"))
            binary = shutil.copy(AMSIM, os.path.join(self.tmp, "amsim"))
            env = clean_env(AMSIM_LISTEN="127.0.0.1:0", AMSIM_NO_DDS="1", AMSIM_DATA_DIR=path, AMSIM_BIN=binary)
            r = subprocess.run([setpriv, "--reuid=65534", "--regid=65534", "--clear-groups", entrypoint],
                               env=env, capture_output=True, text=True, timeout=30)
            uid = 65534
        else:
            os.chmod(path, 0o555)
            r = self.run_entrypoint(AMSIM_DATA_DIR=path)
            uid = os.getuid()
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("data directory '%s' (AMSIM_DATA_DIR) is not writable by uid %d" % (path, uid), r.stderr)
        self.assertEqual(os.listdir(path), [], "the write check left a file behind")

    def test_missing_binary(self):
        r = self.run_entrypoint(AMSIM_BIN=os.path.join(self.tmp, "amsim"), AMSIM_DATA_DIR=self.tmp)
        self.assertEqual(r.returncode, 2)
        self.assertIn("(AMSIM_BIN) is missing or not executable", r.stderr)

    def test_profile_and_discovery_server_together(self):
        profile = os.path.join(REPO, "server/dds/profiles/loopback.xml")
        r = self.run_entrypoint(AMSIM_DATA_DIR=self.tmp, AMSIM_NO_DDS="0", AMSIM_DDS_PROFILE=profile,
                                AMSIM_DISCOVERY_SERVER="127.0.0.1:11811")
        self.assertEqual(r.returncode, 2)
        self.assertIn("set AMSIM_DDS_PROFILE or AMSIM_DISCOVERY_SERVER, not both", r.stderr)

    def test_bad_discovery_server_settings(self):
        cases = [({"AMSIM_DISCOVERY_SERVER": "127.0.0.1:70000"}, "port must be 1-65535"),
                 ({"AMSIM_DISCOVERY_SERVER": "127.0.0.1:11811", "AMSIM_DISCOVERY_SERVER_ID": "300"},
                  "AMSIM_DISCOVERY_SERVER_ID must be 0-255"),
                 ({"AMSIM_DISCOVERY_SERVER": "no-such-host.invalid:11811"},
                  "cannot resolve the discovery server host 'no-such-host.invalid'"),
                 ({"AMSIM_DDS_DOMAIN": "one"}, "AMSIM_DDS_DOMAIN must be a number")]
        for settings, message in cases:
            with self.subTest(settings=settings):
                r = self.run_entrypoint(AMSIM_DATA_DIR=self.tmp, AMSIM_NO_DDS="0", TMPDIR=self.tmp, **settings)
                self.assertEqual(r.returncode, 2, r.stderr)
                self.assertIn(message, r.stderr)


class ServeThroughDiscoveryServer(unittest.TestCase):
    """One server started the way the image starts it, DDS through a discovery server."""

    @classmethod
    def setUpClass(cls):
        tmp = tempfile.TemporaryDirectory()
        cls.addClassCleanup(tmp.cleanup)
        cls.tmp = tmp.name
        # The image's layout: /opt/amsim/bin/amsim and the dashboard staged by
        # docker/stage-web.sh in /opt/amsim/web, where amsim looks for it by default.
        prefix = os.path.join(cls.tmp, "opt/amsim")
        os.makedirs(os.path.join(prefix, "bin"))
        cls.binary = os.path.join(prefix, "bin/amsim")
        try:
            os.link(AMSIM, cls.binary)  # amsim resolves /proc/self/exe: a symlink would not do
        except OSError:
            shutil.copy2(AMSIM, cls.binary)
        cls.web = os.path.join(prefix, "web")
        subprocess.run([os.path.join(DOCKER, "stage-web.sh"), os.path.join(REPO, "web"), cls.web],
                       check=True, timeout=60)
        cls.discovery_port = start_discovery_server(cls.addClassCleanup)
        cls.data_dir = os.path.join(cls.tmp, "data")
        cls.server, cls.url = start_server(cls.addClassCleanup, cls.data_dir, cls.discovery_port,
                                           AMSIM_BIN=cls.binary)

    def echo(self, *args):
        env = clean_env(AMSIM_DDS_DOMAIN=DDS_DOMAIN, AMSIM_DISCOVERY_SERVER="127.0.0.1:%d" % self.discovery_port,
                        AMSIM_DDS_INTERFACE="127.0.0.1", TMPDIR=self.data_dir + ".tmp")
        reader = Process([ENTRYPOINT, "dds-echo", *args], env)
        self.addCleanup(reader.stop)
        return reader

    def test_exec_leaves_amsim_as_the_process(self):
        # Signals sent to the container's PID 1 must reach amsim, not a shell.
        self.assertEqual(os.path.realpath("/proc/%d/exe" % self.server.proc.pid), self.binary)

    def test_generated_profile_is_a_client_of_the_discovery_server(self):
        m = self.server.err.wait_for(r"DDS discovery through \S+ \(profile (\S+)\)", 1)
        self.assertIsNotNone(m, self.server.err.text())
        participant = ET.parse(m.group(1)).getroot().find(".//%sparticipant" % DDS_NS)
        self.assertEqual(participant.get("is_default_profile"), "true")
        config = participant.find("%srtps/%sbuiltin/%sdiscovery_config" % (DDS_NS, DDS_NS, DDS_NS))
        self.assertEqual(config.findtext(DDS_NS + "discoveryProtocol"), "CLIENT")
        remote = config.find("%sdiscoveryServersList/%sRemoteServer" % (DDS_NS, DDS_NS))
        self.assertEqual(remote.get("prefix"), "44.53.00.5f.45.50.52.4f.53.49.4d.41")
        self.assertEqual(remote.findtext(".//%sport" % DDS_NS), str(self.discovery_port))
        self.assertEqual(participant.findtext(".//%suseBuiltinTransports" % DDS_NS), "false")

    def test_dds_samples_arrive_through_the_discovery_server(self):
        reader = self.echo("--topic", "state", "--count", "20", "--timeout", "60")
        self.assertIsNotNone(reader.err.wait_for(r"matched [1-9]\d* writer", 30),
                             "dds-echo never matched the server's writer:\n" + reader.err.text())
        status, body = http("POST", self.url + "/api/sessions",
                            {"scenario": {"preset": "paper", "duration": 0.05}, "mode": "fast", "dds_hz": 1000})
        self.assertEqual(status, 201)
        session = json.loads(body)["id"]
        self.assertEqual(reader.proc.wait(timeout=60), 0, reader.err.text())
        samples = [json.loads(line) for line in reader.out.lines]
        # dds-echo stops at the first check after 20; a burst may print more.
        self.assertGreaterEqual(len(samples), 20)
        seqs = [s["seq"] for s in samples]
        self.assertEqual(seqs, sorted(set(seqs)), "samples repeated or out of order")
        self.assertEqual({s["session_id"] for s in samples}, {session})
        self.assertEqual(samples[0]["topic"], "amsim/state")
        # Lifecycle events are transient-local: a reader that joins after the run still
        # learns that it was created and how it ended.
        self.assertEqual(self.wait_until_ended(session), "finished")
        events = self.echo("--topic", "session", "--session", session, "--count", "2", "--timeout", "60")
        self.assertEqual(events.proc.wait(timeout=70), 0, events.err.text())
        self.assertEqual([json.loads(line)["state"] for line in events.out.lines], ["running", "finished"])

    def wait_until_ended(self, session):
        deadline = time.monotonic() + 30
        while True:
            state = json.loads(http("GET", "%s/api/sessions/%s" % (self.url, session))[1])["state"]
            if state not in ("running", "paused") or time.monotonic() > deadline:
                return state
            time.sleep(0.1)

    def test_health_check_script(self):
        port = self.url.rsplit(":", 1)[1]
        r = subprocess.run([HEALTHCHECK], env=clean_env(AMSIM_LISTEN="0.0.0.0:" + port),
                           capture_output=True, text=True, timeout=20)
        self.assertEqual(r.returncode, 0, r.stderr)
        closed = str(free_udp_port())  # a loopback port nothing listens on (TCP) just now
        r = subprocess.run([HEALTHCHECK], env=clean_env(AMSIM_LISTEN="127.0.0.1:" + closed),
                           capture_output=True, text=True, timeout=20)
        self.assertEqual(r.returncode, 1)
        self.assertIn("unhealthy", r.stderr)

    def test_staged_dashboard_has_every_file_the_page_loads(self):
        listening = self.server.err.event("listening", 5)
        self.assertIsNotNone(listening, self.server.err.text())
        self.assertEqual(listening["dashboard"], os.path.realpath(self.web))
        status, page = http("GET", self.url + "/")
        self.assertEqual(status, 200)
        page = page.decode()
        urls = set(re.findall(r'(?:href|src)="(/[^"]+)"', page)) | set(re.findall(r'"(/node_modules/[^"]+)"', page))
        self.assertTrue(any(u.startswith("/node_modules/three/") for u in urls), urls)
        self.assertTrue(any(u.startswith("/node_modules/uplot/") for u in urls), urls)
        for url in sorted(urls):
            with self.subTest(url=url):
                status, body = http("GET", self.url + url)
                self.assertEqual(status, 200)
                # Relative imports inside vendor modules (three.module.js -> three.core.js).
                if url.endswith(".js"):
                    for rel in re.findall(r"""from\s*['"](\./[^'"]+)['"]""", body.decode()):
                        target = url.rsplit("/", 1)[0] + rel[1:]
                        self.assertEqual(http("GET", self.url + target)[0], 200, target)
        self.assertFalse(os.path.exists(os.path.join(self.web, "node_modules/playwright-core")))


class ShutdownThroughEntrypoint(unittest.TestCase):
    """A server with a token (AMSIM_TOKEN), stopped by SIGTERM with a session running."""

    def test_sigterm_stops_the_server_cleanly_and_the_archive_is_in_the_data_dir(self):
        tmp = tempfile.TemporaryDirectory()
        self.addCleanup(tmp.cleanup)
        port = start_discovery_server(self.addCleanup)
        data_dir = os.path.join(tmp.name, "data")
        token = "container-test-token"
        server, url = start_server(self.addCleanup, data_dir, port, AMSIM_TOKEN=token)
        listen = "127.0.0.1:" + url.rsplit(":", 1)[1]
        healthy = subprocess.run([HEALTHCHECK], env=clean_env(AMSIM_LISTEN=listen, AMSIM_TOKEN=token),
                                 capture_output=True, text=True, timeout=20)
        self.assertEqual(healthy.returncode, 0, healthy.stderr)
        no_token = subprocess.run([HEALTHCHECK], env=clean_env(AMSIM_LISTEN=listen),
                                  capture_output=True, text=True, timeout=20)
        self.assertEqual(no_token.returncode, 1)
        self.assertIn("answered 'HTTP/1.1 401", no_token.stderr)
        status, body = http("POST", url + "/api/sessions", {"scenario": {"preset": "paper", "duration": 0.05}, "mode": "fast"},
                            token=token)
        self.assertEqual(status, 201)
        finished = json.loads(body)["id"]
        # A real-time session still running when the signal comes.
        status, body = http("POST", url + "/api/sessions", {"scenario": {"preset": "paper", "duration": None}}, token=token)
        self.assertEqual(status, 201)
        running = json.loads(body)["id"]
        self.assertIsNotNone(server.err.event("session_ended", 20), "the fast session did not end")
        started = time.monotonic()
        os.kill(server.proc.pid, signal.SIGTERM)
        self.assertEqual(server.proc.wait(timeout=20), 0, server.err.text())
        self.assertLess(time.monotonic() - started, 10)
        self.assertIsNotNone(server.err.event("stopped", 5), server.err.text())
        closed = server.err.event("archive_closed", 5)
        self.assertIsNotNone(closed, server.err.text())
        self.assertEqual(closed["errors"], 0)
        # Both runs are in the archive in AMSIM_DATA_DIR, read through the entry script too.
        r = subprocess.run([ENTRYPOINT, "runs", "list", "--json"], env=clean_env(AMSIM_DATA_DIR=data_dir),
                           capture_output=True, text=True, timeout=30)
        self.assertEqual(r.returncode, 0, r.stderr)
        runs = {run["id"]: run for run in json.loads(r.stdout)["runs"]}
        self.assertEqual(set(runs), {finished, running})
        self.assertEqual(runs[finished]["state"], "finished")
        self.assertEqual(runs[running]["state"], "stopped")


def dockerfile_stages(path):
    """{stage name: [instruction lines]} with continuation lines joined."""
    stages, current, pending = {}, None, ""
    with open(path) as f:
        text = f.read()
    for raw in text.splitlines():
        line = raw.rstrip("\n")
        if line.lstrip().startswith("#") and not pending:
            continue
        if line.endswith("\\"):
            pending += line[:-1] + " "
            continue
        line, pending = pending + line, ""
        if not line.strip():
            continue
        m = re.match(r"FROM\s+\S+\s+AS\s+(\S+)", line, re.IGNORECASE)
        if m:
            current = m.group(1)
            stages[current] = []
        elif current:
            stages[current].append(line.strip())
    return stages


def installed_closure(packages):
    """`packages` and everything they depend on (apt's view, without recommends)."""
    depends = subprocess.run(["apt-cache", "depends", "--recurse", "--no-recommends", "--no-suggests",
                              "--no-conflicts", "--no-breaks", "--no-replaces", "--no-enhances", *packages],
                             capture_output=True, text=True, timeout=120, check=True).stdout
    closure = set(packages) | {l.strip() for l in depends.splitlines() if not l.startswith(" ")}
    return closure | {l.split(":", 1)[1].strip() for l in depends.splitlines() if "Depends:" in l}


def package_owners(paths):
    """{path: the Debian packages owning it} for each of `paths`, in one dpkg call. Debian 12
    links /lib to /usr/lib and dpkg knows each file by one of the names, so both are asked."""
    names = {}
    for path in paths:
        candidates = {path, os.path.realpath(path)}
        candidates |= {c.replace("/usr/lib/", "/lib/", 1) for c in candidates if c.startswith("/usr/lib/")}
        candidates |= {c.replace("/lib/", "/usr/lib/", 1) for c in candidates if c.startswith("/lib/")}
        for candidate in candidates:
            names.setdefault(candidate, set()).add(path)
    # Exit status 1 when some name is unknown; the known ones are still listed.
    out = subprocess.run(["dpkg", "-S", *sorted(names)], capture_output=True, text=True, timeout=120).stdout
    owners = {path: set() for path in paths}
    for line in out.splitlines():
        if line.startswith("diversion by") or ": " not in line:
            continue
        packages, name = line.rsplit(": ", 1)
        for path in names.get(name, ()):
            owners[path] |= {p.strip().split(":")[0] for p in packages.split(",")}
    return owners


class ContainerFiles(unittest.TestCase):
    """What can be checked of the Dockerfile and compose file without building them."""

    def test_scripts_pass_shellcheck(self):
        scripts = [ENTRYPOINT, HEALTHCHECK, os.path.join(DOCKER, "stage-web.sh")]
        for script in scripts:
            subprocess.run(["bash", "-n", script], check=True, timeout=30)
        if shutil.which("shellcheck") is None:
            self.skipTest("shellcheck is not installed (bash -n passed)")
        r = subprocess.run(["shellcheck", *scripts], capture_output=True, text=True, timeout=60)
        self.assertEqual(r.returncode, 0, r.stdout)

    def test_users_have_the_documented_fixed_ids(self):
        # uid and gid equal and fixed (a bind mount is chowned to them), as docs/deploy.md says.
        stages = dockerfile_stages(os.path.join(DOCKER, "Dockerfile"))
        with open(os.path.join(REPO, "docs/deploy.md")) as f:
            deploy = f.read()
        for stage, user, uid in [("runtime", "amsim", 10001), ("discovery", "fastdds", 10002)]:
            with self.subTest(stage=stage):
                run = " ".join(stages[stage])
                self.assertIn("groupadd --system --gid %d %s" % (uid, user), run)
                self.assertRegex(run, r"useradd --system --uid %d --gid %d .*%s" % (uid, uid, user))
                self.assertIn("USER %s" % user, stages[stage])
                self.assertIn("uid %d, gid %d" % (uid, uid), deploy)
        self.assertNotIn("gid 999", deploy)

    def test_discovery_image_stops_on_sigint(self):
        # `fastdds discovery` (a Python wrapper) ignores SIGTERM; the image's STOPSIGNAL is
        # SIGINT, on which it exits at once: checked here on the real program.
        self.assertIn("STOPSIGNAL SIGINT", dockerfile_stages(os.path.join(DOCKER, "Dockerfile"))["discovery"])
        port = free_udp_port()
        server = Process([FASTDDS, "discovery", "-i", "0", "-l", "127.0.0.1", "-p", str(port)], env=clean_env())
        self.addCleanup(server.stop)
        deadline = time.monotonic() + 20
        while not udp_port_bound(port):
            self.assertIsNone(server.proc.poll(), server.err.text())
            self.assertLess(time.monotonic(), deadline, "fastdds discovery did not bind its port")
            time.sleep(0.05)
        os.kill(server.proc.pid, signal.SIGINT)  # what `docker stop` sends PID 1
        try:
            server.proc.wait(timeout=8)  # docker stop's grace period is 10 s
        except subprocess.TimeoutExpired:
            self.fail("fastdds discovery did not exit on SIGINT")

    def test_extra_ca_is_a_build_secret_only(self):
        # Every step that downloads (apt-get, scripts/bootstrap's apt and npm) may use the
        # extra CA bundle, mounted as a secret for that RUN; nothing puts it in an image.
        stages = dockerfile_stages(os.path.join(DOCKER, "Dockerfile"))
        downloads = 0
        for stage, lines in stages.items():
            for line in lines:
                instruction = line.split()[0].upper()
                if instruction == "RUN" and ("apt-get" in line or "scripts/bootstrap" in line):
                    downloads += 1
                    with self.subTest(stage=stage, run=line[:60]):
                        self.assertIn("--mount=type=secret,id=extra_ca", line)
                        if "extra-ca.apt.conf" in line:
                            self.assertIn("rm -rf build/.npm-cache /tmp/extra-ca.apt.conf", line)
                if instruction in ("ENV", "ARG", "COPY", "ADD"):
                    with self.subTest(stage=stage, line=line[:60]):
                        for word in ("extra_ca", "CAInfo", "NODE_EXTRA_CA_CERTS", "APT_CONFIG", "ca-certificates.crt"):
                            self.assertNotIn(word, line)
        self.assertEqual(downloads, 4)  # build: 2, discovery: 1, runtime: 1

    def test_copied_context_files_exist_and_are_not_ignored(self):
        with open(os.path.join(DOCKER, "Dockerfile.dockerignore")) as f:
            ignored = [p.strip() for p in f if p.strip() and not p.startswith("#")]
        for stage, lines in dockerfile_stages(os.path.join(DOCKER, "Dockerfile")).items():
            for line in lines:
                parts = line.split()
                if parts[0].upper() != "COPY" or any(p.startswith("--from") for p in parts):
                    continue
                for source in parts[1:-1]:
                    if source == ".":
                        continue
                    with self.subTest(stage=stage, source=source):
                        self.assertTrue(os.path.exists(os.path.join(REPO, source)), source)
                        for pattern in ignored:
                            self.assertFalse(fnmatch.fnmatch(source, pattern.replace("**/", "*")), (source, pattern))


    def test_compose_file(self):
        try:
            import yaml
        except ImportError:
            self.skipTest("python3-yaml is not installed")
        with open(os.path.join(DOCKER, "compose.yaml")) as f:
            compose = yaml.safe_load(f)
        services = compose["services"]
        self.assertEqual(services["discovery"]["build"]["target"], "discovery")
        amsim = services["amsim"]
        self.assertEqual(amsim["build"]["target"], "runtime")
        self.assertEqual(amsim["environment"]["AMSIM_DISCOVERY_SERVER"], "discovery:11811")
        self.assertIn("11811", services["discovery"]["command"])
        self.assertTrue(any(v.endswith(":/var/lib/amsim") for v in amsim["volumes"]))
        self.assertTrue(any(p.endswith(":8080") for p in amsim["ports"]))
        for name, service in services.items():
            with self.subTest(service=name):
                self.assertTrue(os.path.isfile(os.path.join(DOCKER, service["build"]["context"],
                                                            service["build"]["dockerfile"])))
        for volume in amsim["volumes"]:
            self.assertIn(volume.split(":")[0], compose["volumes"])


class DebianPackages(unittest.TestCase):
    """The Dockerfile's package lists against what this build really uses."""

    def setUp(self):
        if shutil.which("dpkg") is None or shutil.which("apt-cache") is None:
            self.skipTest("needs dpkg and apt-cache (Debian)")

    def test_build_stage_bootstrap_installs_everything_cmake_finds(self):
        # The build stage starts from a bare debian:12 and relies on scripts/bootstrap alone:
        # configure the image's build (tests and benchmarks off) here and check that every
        # package, library and program CMake found belongs to bootstrap's packages.
        with open(os.path.join(REPO, "scripts/bootstrap")) as f:
            packages = re.search(r"build_pkgs=\(([^)]*)\)", f.read()).group(1).split()
        packages += ["nodejs", "npm"]  # bootstrap adds them on a machine without Node.js
        provided = installed_closure(packages)
        with tempfile.TemporaryDirectory() as build:
            subprocess.run(["cmake", "-S", REPO, "-B", build, "-DCMAKE_BUILD_TYPE=Release",
                            "-DAMSIM_BUILD_TESTS=OFF", "-DAMSIM_BUILD_BENCH=OFF"],
                           capture_output=True, text=True, timeout=120, check=True)
            with open(os.path.join(build, "CMakeCache.txt")) as f:
                found = re.findall(r"^(?!CMAKE_)(\w+):(?:PATH|FILEPATH)=(/\S+)$", f.read(), re.MULTILINE)
        self.assertTrue(found)
        owners_of = package_owners([path for _, path in found])
        for name, path in found:
            with self.subTest(name=name, path=path):
                owners = owners_of[path]
                self.assertTrue(owners, "no Debian package owns %s (%s)" % (path, name))
                self.assertTrue(owners & provided, "%s=%s comes from %s, which scripts/bootstrap does not install"
                                % (name, path, ", ".join(sorted(owners))))

    def test_runtime_packages_provide_every_library_amsim_links(self):
        runtime = dockerfile_stages(os.path.join(DOCKER, "Dockerfile"))["runtime"]
        install = next(l for l in runtime if re.search(r'apt-get\s+(?:"\$@"\s+)?install', l))
        packages = re.search(r"--no-install-recommends\s+([^&]+)", install).group(1).split()
        # In every Debian image: apt itself needs the C and C++ runtimes.
        provided = installed_closure(packages) | {"libc6", "libgcc-s1", "libstdc++6"}
        ldd = subprocess.run(["ldd", AMSIM], capture_output=True, text=True, timeout=30, check=True).stdout
        libraries = re.findall(r"=>\s+(/\S+)", ldd)
        self.assertTrue(libraries)
        owners_of = package_owners(libraries)
        for library in libraries:
            with self.subTest(library=library):
                owners = owners_of[library]
                self.assertTrue(owners, "no Debian package owns " + library)
                self.assertTrue(owners & provided, "%s (from %s) is not installed by the runtime stage"
                                % (library, ", ".join(sorted(owners))))


if __name__ == "__main__":
    unittest.main()
