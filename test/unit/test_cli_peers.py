"""The peers' command lines (stub, jetbot, drone-link): a peer started with neither
``--key-file`` nor ``--insecure`` refuses to start (exit status 2, a message that names
both options), ``--insecure`` starts it unsigned with a warning, a key starts it signed;
a port out of range is a bad option that names the option (status 2).

The refusals and the port checks run through the CLI's main() in this process; the starts
are real processes (their first lines on standard output or error), stopped with SIGTERM,
every wait on a line with a deadline."""

import os
import queue
import signal
import subprocess
import sys
import threading
import time

import pytest

from airground_formation import cli
from airground_formation.station import signing

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SRC = os.path.join(ROOT, "src")
DEADLINE = 20.0

#: each peer's command line, but for the key options: listening on any free port
PEERS = {
    "stub": ["stub", "--scenario", "triangle_top", "--command-port", "0"],
    "jetbot": ["jetbot", "--listen", "127.0.0.1:0"],
    "drone-link": ["drone-link", "--listen", "127.0.0.1:0"],
}


@pytest.mark.parametrize("peer", sorted(PEERS))
def test_a_peer_without_key_or_insecure_refuses_to_start(peer):
    """A real process (a peer that started would serve until the timeout, failing the test):
    status 2 at once, before it listens, the message naming both options."""
    env = dict(os.environ, PYTHONPATH=SRC + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run([sys.executable, "-m", "airground_formation"] + PEERS[peer],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          universal_newlines=True, env=env, timeout=DEADLINE)
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    err = proc.stderr
    assert err.startswith("error: neither --key-file nor --insecure: "), err
    assert "refuses to start" in err and "keygen --out FILE" in err, err
    assert "listening" not in proc.stdout + err and "commands on tcp" not in proc.stdout, \
        proc.stdout + err


def test_the_missing_key_error_is_status_2_as_the_help_says():
    """Status 2 is the one the help keeps for bad options (cli/__init__.py, jetbot --help)."""
    assert signing.MissingKeyError.exit_status == 2
    assert "2 on a bad option" in cli.jetbot.EPILOG and "--insecure" in cli.jetbot.EPILOG
    assert "2 on a bad option" in cli.drone_link.EPILOG


class Process:
    """A peer process whose output lines (stdout and stderr, merged) a thread collects."""

    def __init__(self, argv):
        env = dict(os.environ, PYTHONPATH=SRC + os.pathsep + os.environ.get("PYTHONPATH", ""),
                   PYTHONUNBUFFERED="1")
        self.proc = subprocess.Popen([sys.executable, "-m", "airground_formation"] + argv,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     universal_newlines=True, env=env)
        self.lines = queue.Queue()
        self.seen = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.proc.stdout:
            self.lines.put(line.rstrip("\n"))
        self.lines.put(None)

    def wait_for(self, text):
        deadline = time.monotonic() + DEADLINE
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError("no line with {!r} in {} s:\n{}".format(
                    text, DEADLINE, "\n".join(self.seen)))
            try:
                line = self.lines.get(timeout=left)
            except queue.Empty:
                continue
            if line is None:
                raise AssertionError("the process ended (status {}) before a line with "
                                     "{!r}:\n{}".format(self.proc.wait(DEADLINE), text,
                                                        "\n".join(self.seen)))
            self.seen.append(line)
            if text in line:
                return line

    def stop(self):
        self.proc.send_signal(signal.SIGTERM)
        return self.proc.wait(timeout=DEADLINE)

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=DEADLINE)
        self.proc.stdout.close()


@pytest.fixture
def start():
    started = []

    def run(argv):
        p = Process(argv)
        started.append(p)
        return p
    yield run
    for p in started:
        p.kill()


@pytest.mark.parametrize("peer", sorted(PEERS))
def test_insecure_starts_a_peer_unsigned_with_a_warning(peer, start):
    p = start(PEERS[peer] + ["--insecure"])
    line = p.wait_for("WARNING: no key file, --insecure: the command link is unsigned")
    assert "anyone who reaches the port can drive the robot" in line
    assert p.stop() == 0, "\n".join(p.seen)


@pytest.mark.parametrize("peer", sorted(PEERS))
def test_a_key_starts_a_peer_signed(peer, start, tmp_path):
    key = str(tmp_path / "fleet.key")
    signing.write_key(key)
    p = start(PEERS[peer] + ["--key-file", key])
    p.wait_for("signed link (HMAC-SHA256, unsigned frames refused)")
    assert p.stop() == 0, "\n".join(p.seen)


# --- ports ----------------------------------------------------------------------------------
STUB_PORTS = ("--command-port", "--mocap-port", "--natnet-command-port", "--natnet-data-port")


@pytest.mark.parametrize("value", ["70000", "65536", "-1", "seven"])
@pytest.mark.parametrize("option", STUB_PORTS)
def test_a_stub_port_out_of_range_is_a_bad_option_named(option, value, capsys):
    argv = PEERS["stub"] + ["--insecure", "--duration", "0.1", option, value]
    with pytest.raises(SystemExit) as exit_:
        cli.main(argv)
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "error: argument {}: ".format(option) in err, err
    assert ("must be a port in" in err) if value != "seven" else ("not a port number" in err)


@pytest.mark.parametrize("option", STUB_PORTS[1:])
def test_only_the_command_port_may_be_0(option, capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.main(PEERS["stub"] + ["--insecure", "--duration", "0.1", option, "0"])
    assert exit_.value.code == 2
    assert "argument {}: must be a port in 1..65535, got 0".format(option) in \
        capsys.readouterr().err


def test_stub_ports_in_range_are_taken():
    args = cli.build_parser().parse_args(["stub", "--scenario", "x", "--command-port", "0",
                                          "--mocap-port", "65535", "--natnet-command-port", "1",
                                          "--natnet-data-port", "1511"])
    assert (args.command_port, args.mocap_port, args.natnet_command_port,
            args.natnet_data_port) == (0, 65535, 1, 1511)


@pytest.mark.parametrize("peer", ["jetbot", "drone-link"])
@pytest.mark.parametrize("listen,message", [
    ("127.0.0.1:70000", "--listen: port 70000 outside 0..65535"),
    ("127.0.0.1:-1", "--listen: port -1 outside 0..65535"),
    ("127.0.0.1:x", "--listen: port 'x' is not a number"),
])
def test_a_listen_port_out_of_range_is_a_bad_option_named(peer, listen, message, capsys):
    assert cli.main([peer, "--listen", listen, "--insecure"]) == 2
    assert "error: " + message in capsys.readouterr().err
