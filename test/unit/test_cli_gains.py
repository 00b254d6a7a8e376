"""The gains command end to end, as a user runs it.

Shared helpers of the command-line tests: :func:`run` runs ``python -m airground_formation``
in a fresh process; :func:`run_main` runs the same command line through the CLI's
``main(argv)`` in this process (stdout, stderr and the exit status captured alike), for the
tests of what a command does rather than of the process around it: it spares each call the
interpreter's start and the imports (cvxpy alone takes about 1.4 s). Every command keeps
real process runs (here, test_cli_simulate.py, test_analysis.py and test_imports.py)."""

import contextlib
import io
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from airground_formation.synthesis.gains import load_controller_gains

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def run(root, *args, **environ):
    """``python -m airground_formation ARGS`` in a fresh process from the root folder, with
    the environment variables ``environ`` set on top of this one's."""
    env = dict(os.environ, MPLBACKEND="Agg", **environ)
    env["PYTHONPATH"] = os.path.join(root, "src") + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "airground_formation"] + list(args), cwd=root,
                          env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          universal_newlines=True, timeout=120)


def run_main(root, *args):
    """``python -m airground_formation ARGS`` as :func:`run` gives it (a CompletedProcess:
    returncode, stdout, stderr), but through ``airground_formation.cli.main(argv)`` in this
    process, from the root folder (relative paths resolve as in :func:`run`). A
    ``SystemExit`` (argparse's ``--help`` and usage errors) gives its status, as the
    interpreter would."""
    from airground_formation.cli import main
    out, err = io.StringIO(), io.StringIO()
    cwd = os.getcwd()
    os.chdir(root)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(list(args))
            except SystemExit as exc:
                code = exc.code
                if code is None:
                    code = 0
                elif not isinstance(code, int):   # sys.exit("message"): printed, status 1
                    print(code, file=sys.stderr)
                    code = 1
    finally:
        os.chdir(cwd)
    return subprocess.CompletedProcess([sys.executable, "-m", "airground_formation"] + list(args),
                                       code, out.getvalue(), err.getvalue())


@pytest.mark.parametrize("cfg", ["gains_simulation.yaml", "gains_experiment.yaml"])
def test_gains_json_and_out_round_trip(root, tmp_path, cfg):
    out = str(tmp_path / "gains.yaml")
    plot = str(tmp_path / "poles.png")
    proc = run_main(root, "gains", "--config", os.path.join("config", cfg), "--json", "--out",
                    out, "--plot", plot)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    for key in ("gamma", "gamma_optimal", "K_A", "K_1", "K_2", "eigenvalues",
                "spectral_radius", "stable"):
        assert key in data
    assert data["stable"] is True and data["spectral_radius"] < 1
    assert (data["gamma"] - data["gamma_optimal"]) / data["gamma_optimal"] < 1e-4
    assert len(data["eigenvalues"]) == 8 and all(len(z) == 2 for z in data["eigenvalues"])
    loaded = load_controller_gains(out)
    np.testing.assert_array_equal(loaded.k_a, np.array(data["K_A"]))
    np.testing.assert_array_equal(loaded.k_2, np.array(data["K_2"]))
    with open(plot, "rb") as handle:
        assert handle.read(8) == PNG_MAGIC
    # The same command again, in a fresh process (a real run of the command), gives the
    # same gains.
    again_proc = run(root, "gains", "--config", os.path.join("config", cfg), "--json")
    assert again_proc.returncode == 0, again_proc.stderr
    again = json.loads(again_proc.stdout)
    for key in ("K_A", "K_1", "K_2", "gamma", "gamma_optimal"):
        assert again[key] == data[key]


def test_gains_published_text_report(root):
    proc = run_main(root, "gains", "--config", "config/gains_simulation.yaml", "--published")
    assert proc.returncode == 0, proc.stderr
    assert "0.9988" in proc.stdout and "Schur-stable" in proc.stdout
    assert "-15.0765" in proc.stdout


def test_bad_config_is_a_clear_error(root, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("dt: 0.02\nR: 0.18\ng: 9.81\ndrone_measurement: z_A\n"
                   "Q_e: {diag: [1, 1, 1, 1, 1, 1, 1]}\nQ_u: {diag: [1, 1, 1, 1, 1, 1]}\n")
    proc = run_main(root, "gains", "--config", str(bad))
    assert proc.returncode == 2
    assert "Q_e.diag" in proc.stderr and "Traceback" not in proc.stderr
    proc = run_main(root, "gains", "--config", str(tmp_path / "missing.yaml"))
    assert proc.returncode == 2 and "no such file" in proc.stderr
    bad.write_text("dt: [unclosed\n")
    proc = run_main(root, "gains", "--config", str(bad))
    assert proc.returncode == 2 and "not valid YAML" in proc.stderr


def test_help_explains(root):
    proc = run_main(root, "gains", "--help")
    assert proc.returncode == 0
    assert "--published" in proc.stdout and "fastest certified decay" in proc.stdout
