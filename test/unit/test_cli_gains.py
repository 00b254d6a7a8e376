"""The gains command end to end, as a user runs it."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from airground_formation.synthesis.gains import load_controller_gains

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def run(root, *args):
    env = dict(os.environ, MPLBACKEND="Agg")
    env["PYTHONPATH"] = os.path.join(root, "src") + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "airground_formation"] + list(args), cwd=root,
                          env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          universal_newlines=True, timeout=120)


@pytest.mark.parametrize("cfg", ["gains_simulation.yaml", "gains_experiment.yaml"])
def test_gains_json_and_out_round_trip(root, tmp_path, cfg):
    out = str(tmp_path / "gains.yaml")
    plot = str(tmp_path / "poles.png")
    proc = run(root, "gains", "--config", os.path.join("config", cfg), "--json", "--out", out,
               "--plot", plot)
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
    # The same command again gives the same gains.
    again = json.loads(run(root, "gains", "--config", os.path.join("config", cfg), "--json").stdout)
    for key in ("K_A", "K_1", "K_2", "gamma", "gamma_optimal"):
        assert again[key] == data[key]


def test_gains_published_text_report(root):
    proc = run(root, "gains", "--config", "config/gains_simulation.yaml", "--published")
    assert proc.returncode == 0, proc.stderr
    assert "0.9988" in proc.stdout and "Schur-stable" in proc.stdout
    assert "-15.0765" in proc.stdout


def test_bad_config_is_a_clear_error(root, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("dt: 0.02\nR: 0.18\ng: 9.81\ndrone_measurement: z_A\n"
                   "Q_e: {diag: [1, 1, 1, 1, 1, 1, 1]}\nQ_u: {diag: [1, 1, 1, 1, 1, 1]}\n")
    proc = run(root, "gains", "--config", str(bad))
    assert proc.returncode == 2
    assert "Q_e.diag" in proc.stderr and "Traceback" not in proc.stderr
    proc = run(root, "gains", "--config", str(tmp_path / "missing.yaml"))
    assert proc.returncode == 2 and "no such file" in proc.stderr
    bad.write_text("dt: [unclosed\n")
    proc = run(root, "gains", "--config", str(bad))
    assert proc.returncode == 2 and "not valid YAML" in proc.stderr


def test_help_explains(root):
    proc = run(root, "gains", "--help")
    assert proc.returncode == 0
    assert "--published" in proc.stdout and "fastest certified decay" in proc.stdout
