"""Input delay: margins of the published gains, gains certified for a delay in [0, D], and
``gains --delay-steps`` (synthesis/delay.py).

The closed loops under delay are built here a second time, in this file's own way, and
never with the package's delay code: a constant delay d as the companion form of the
*state* history (z(k) = [e(k), e(k-1), ..., e(k-d)], e(k+1) = A e(k) + B K C e(k-d)), a
delay varying in [0, D] as a direct recursion over the list of past commands and as the
switched model written out from its definition.
"""

import dataclasses
import itertools
import json
import os

import numpy as np
import pytest

from airground_formation.synthesis.delay import (analyse_delay, delay_margin,
                                                  synthesize_delay_gains)
from airground_formation.synthesis.gains import load_controller_gains
from airground_formation.synthesis.lmi import evaluate_gains, synthesize_gains
from test_cli_gains import run_main

SIM = os.path.join("config", "gains_simulation.yaml")
EXP = os.path.join("config", "gains_experiment.yaml")
SHIPPED = os.path.join("config", "gains_delay8.yaml")
D = 8


# ----------------------------------------------------------------------------------------
# The test's own constructions

def loop_parts(gains):
    """A_d, B_d and K C of gains without integral action, from the model's own matrices
    (the error system (14) and the measurements (16), (35))."""
    a_d, b_d = gains.model.discrete_system()
    return a_d, b_d, gains.stacked() @ gains.model.measurement_matrix()


def companion_radius(a, b, kc, d):
    """Spectral radius at a constant delay d from the state-history companion matrix."""
    n = a.shape[0]
    if d == 0:
        return float(np.abs(np.linalg.eigvals(a + b @ kc)).max())
    big = np.zeros((n * (d + 1), n * (d + 1)))
    big[:n, :n] = a
    big[:n, n * d:] = b @ kc                       # e(k-d) drives e(k+1)
    big[n:, :n * d] = np.eye(n * d)                # e(k-j) moves down one slot
    return float(np.abs(np.linalg.eigvals(big)).max())


def own_margin(a, b, kc, bound=50):
    """(largest D stable at every delay 0..D, first unstable D) by the companion form."""
    for d in range(bound + 1):
        if companion_radius(a, b, kc, d) >= 1.0:
            return d - 1, d
    return bound, None


def run_varying_delay(a, b, kc, delays, e0):
    """e(k+1) = A e(k) + B u(k - d_k) with u(j) = K C e(j) and nothing applied before the
    first command (u = 0 for j < 0); the norms of e(k)."""
    e = np.array(e0, dtype=float)
    sent = []
    norms = [float(np.linalg.norm(e))]
    for d_k in delays:
        sent.append(kc @ e)
        j = len(sent) - 1 - d_k
        u = sent[j] if j >= 0 else np.zeros(b.shape[1])
        e = a @ e + b @ u
        norms.append(float(np.linalg.norm(e)))
    return np.array(norms)


def switched_modes(a, b, kc, big_d):
    """The D + 1 modes of the varying delay written out from the definition: the state is
    [e(k), u(k-D), ..., u(k-1)], mode d applies u(k-d) (mode 0: the command just computed),
    every mode drops u(k-D) and stores u(k) = K C e(k)."""
    n, m = b.shape
    size = n + big_d * m
    modes = []
    for d in range(big_d + 1):
        phi = np.zeros((size, size))
        phi[:n, :n] = a
        if d == 0:
            phi[:n, :n] += b @ kc
        else:
            col = n + (big_d - d) * m                 # where u(k-d) is held
            phi[:n, col:col + m] = b
        for s in range(big_d - 1):
            phi[n + s * m:n + (s + 1) * m, n + (s + 1) * m:n + (s + 2) * m] = np.eye(m)
        if big_d:
            phi[n + (big_d - 1) * m:, :n] = kc
        modes.append(phi)
    return modes


def channel_modes(a, b, kc, states, inp, big_d):
    """The same written out for one channel: its states S and its single input i."""
    s = list(states)
    a_s, b_s, g = a[np.ix_(s, s)], b[s, inp].reshape(-1, 1), kc[inp, s].reshape(1, -1)
    return switched_modes(a_s, b_s, g, big_d)


def delay_sequences(big_d, steps, seed):
    rng = np.random.default_rng(seed)
    return {"random": rng.integers(0, big_d + 1, steps),
            "alternating 0/D": np.array([0, big_d] * (steps // 2)),
            "constant D": np.full(steps, big_d),
            "sawtooth": np.array([big_d - (k % (big_d + 1)) for k in range(steps)])}


def assert_stable_at_every_delay(gains, big_d):
    """The test's own verdict: stable at every constant delay 0..D, and decaying under
    delays varying in [0, D] (random and adversarial sequences)."""
    a, b, kc = loop_parts(gains)
    radii = [companion_radius(a, b, kc, d) for d in range(big_d + 1)]
    assert max(radii) < 1.0, radii
    e0 = np.array([0.4, -0.1, -0.3, 0.05, 0.2, -0.25, 0.15, 0.3])
    for name, seq in delay_sequences(big_d, 2000, seed=3).items():
        norms = run_varying_delay(a, b, kc, seq, e0)
        assert norms.max() < 50.0 * norms[0], name
        assert norms[-1] < 1e-6 * norms[0], (name, norms[-1])
    return radii


# ----------------------------------------------------------------------------------------
# Fixtures

@pytest.fixture(scope="module")
def certified(sim_config):
    """Gains synthesised for D = 8 with the simulation config (about 10 s)."""
    return synthesize_delay_gains(sim_config, D)


# ----------------------------------------------------------------------------------------
# Margins of the published gains

@pytest.mark.parametrize("which,margin", [("sim", 4), ("exp", 8)])
def test_published_margins(which, margin, sim_config, exp_config):
    config = sim_config if which == "sim" else exp_config
    a, b, kc = loop_parts(config.published)
    assert own_margin(a, b, kc) == (margin, margin + 1)
    found = delay_margin(a, b, config.published.stacked(),
                         config.model.measurement_matrix())
    assert (found.margin_steps, found.first_unstable_steps) == (margin, margin + 1)
    for d, radius in enumerate(found.spectral_radii):
        assert radius == pytest.approx(companion_radius(a, b, kc, d), abs=1e-9)


@pytest.mark.parametrize("which", ["sim", "exp"])
def test_the_published_first_unstable_delay_is_g2s_closed_form(which, sim_config, exp_config):
    """Each G2 channel is e(k+1) = e(k) - a e(k-d), a = dt |k_2|, stable exactly when
    a < 2 cos(d pi / (2d + 1)) (Levin and May): G2 limits the published gains."""
    config = sim_config if which == "sim" else exp_config
    a = config.model.dt * abs(float(config.published.k_2[0, 0]))
    first = next(d for d in range(60) if a >= 2.0 * np.cos(d * np.pi / (2 * d + 1)))
    gains = config.published
    found = delay_margin(*loop_parts(gains)[:2], gains.stacked(),
                         gains.model.measurement_matrix())
    assert found.first_unstable_steps == first


@pytest.mark.parametrize("cfg,margin", [(SIM, 4), (EXP, 8)])
def test_gains_published_delay_steps_json(root, cfg, margin):
    proc = run_main(root, "gains", "--config", cfg, "--published", "--delay-steps", "8",
                    "--json")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["delay_steps"] == 8
    assert data["delay_margin_steps"] == margin
    assert data["first_unstable_delay_steps"] == margin + 1
    assert len(data["delay_spectral_radii"]) == 9
    assert data["spectral_radius"] == data["delay_spectral_radii"][0]
    assert data["stable_at_every_delay"] is (margin >= 8)
    assert data["delay_certified_decay"] is None


def test_gains_published_delay_steps_text(root):
    proc = run_main(root, "gains", "--config", SIM, "--published", "--delay-steps", "6")
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert "delay margin = 4 samples (0.080 s)" in out
    assert "first unstable delay = 5 samples (0.100 s)" in out
    assert "NOT stable at every constant delay 0..6" in out
    assert out.count("NOT stable\n") == 2        # d = 5 and d = 6


def test_a_margin_beyond_the_search_bound_is_reported_as_such(sim_config):
    # The delay-free rule's gains are much smaller than the published ones.
    gains = synthesize_gains(sim_config).gains
    found = analyse_delay(gains, 2, max_delay=10).margin
    assert found.margin_steps == 10 and found.first_unstable_steps is None
    a, b, kc = loop_parts(gains)
    assert own_margin(a, b, kc, bound=10) == (10, None)


# ----------------------------------------------------------------------------------------
# Gains certified for D = 8, checked independently

def test_certified_gains_are_stable_at_every_delay(certified, sim_config):
    gains = certified.report.gains
    radii = assert_stable_at_every_delay(gains, D)
    assert max(radii) <= certified.report.certified_decay + 1e-9
    np.testing.assert_allclose(radii, certified.analysis.spectral_radii, atol=1e-9)
    # The published gains fail the same checks (the checks can fail): at D = 8 they grow.
    a, b, kc = loop_parts(sim_config.published)
    norms = run_varying_delay(a, b, kc, np.full(2000, D), np.ones(8))
    assert norms[-1] > 10.0 * norms[0]


def test_certificate_holds_in_the_switched_model_written_out_here(certified):
    """The package's coordinates T_b prove ||T_b Phi T_b^-1|| <= rho_t for every mode of
    each channel as this file builds it, and the whole switched model (built here) has
    every product of two modes within rho_t^2: a quadratic Lyapunov function per
    channel, for any delay sequence in [0, D]."""
    report = certified.report
    rho_t = report.certified_decay
    a, b, kc = loop_parts(report.gains)
    assert len(certified.blocks) == 6
    covered = set()
    for block, t in zip(certified.blocks, certified.coordinates):
        assert len(block.inputs) == 1
        covered.update(block.states)
        t_inv = np.linalg.inv(t)
        for phi in channel_modes(a, b, kc, block.states, block.inputs[0], D):
            assert np.linalg.norm(t @ phi @ t_inv, 2) <= rho_t + 1e-6, block.name
    assert covered == set(range(8))
    modes = switched_modes(a, b, kc, D)
    for d, phi in enumerate(modes):
        assert np.abs(np.linalg.eigvals(phi)).max() == pytest.approx(
            companion_radius(a, b, kc, d), abs=1e-7)
    for first, second in itertools.product(modes, repeat=2):
        assert np.abs(np.linalg.eigvals(first @ second)).max() <= rho_t ** 2 + 1e-6


def test_certified_gains_have_the_smallest_cost_and_the_structure(certified):
    report = certified.report
    assert certified.gamma_delay == report.gamma_optimal     # gamma_D = gamma*: the optimum
    assert 0.0 <= report.relative_gap <= 1e-5 * (1 + 1e-3)
    g = report.gains
    assert g.k_a[0, 0] == 0.0 and g.k_a[0, 2] == 0.0 and g.k_a[1, 1] == 0.0 and \
        g.k_a[1, 3] == 0.0
    for k in (g.k_1, g.k_2):
        assert k[0, 1] == 0.0 and k[1, 0] == 0.0
    assert report.stable and report.certified_decay < 1.0


def test_shipped_delay8_gains_are_the_synthesis_and_stable(root, certified):
    shipped = load_controller_gains(os.path.join(root, SHIPPED))
    assert_stable_at_every_delay(shipped, D)
    got = certified.report.gains
    for mine, theirs in ((got.k_a, shipped.k_a), (got.k_1, shipped.k_1),
                         (got.k_2, shipped.k_2)):
        np.testing.assert_allclose(theirs, mine, rtol=1e-5, atol=1e-9)
    with open(os.path.join(root, SHIPPED), encoding="utf-8") as handle:
        import yaml
        report = yaml.safe_load(handle)["report"]
    assert report["delay_steps"] == D and report["delay_margin_steps"] >= D


def test_a_reference_that_fails_the_delay_is_detuned_and_gamma_minimised(sim_config):
    """With cost_tolerance 1e-7 the delay-free rule's ground gains are about -25 I and stand
    only 2 samples of delay: step 1 halves them, step 2 minimises gamma (gamma_D > gamma*)."""
    config = dataclasses.replace(
        sim_config, synthesis=dataclasses.replace(sim_config.synthesis, cost_tolerance=1e-7))
    assert analyse_delay(synthesize_gains(config).gains, 0).margin.margin_steps == 2
    lines = []
    result = synthesize_delay_gains(config, 3, progress=lines.append)
    assert any("detuned" in line for line in lines) and any("smallest gamma" in line
                                                            for line in lines)
    assert_stable_at_every_delay(result.report.gains, 3)
    report = result.report
    assert result.gamma_delay > report.gamma_optimal * (1 + 1e-7)
    assert report.gamma <= result.gamma_delay * (1 + 1e-7) * (1 + 1e-9)


# ----------------------------------------------------------------------------------------
# The command

def test_gains_delay_steps_synthesis_json_and_out(root, tmp_path):
    out = str(tmp_path / "delay2.yaml")
    proc = run_main(root, "gains", "--config", SIM, "--delay-steps", "2", "--json", "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert "gains: synthesising gains certified for a delay varying in [0, 2]" in proc.stderr
    data = json.loads(proc.stdout)
    for key in ("delay_steps", "delay_margin_steps", "first_unstable_delay_steps",
                "spectral_radius", "delay_spectral_radii", "stable_at_every_delay",
                "delay_certified_decay", "certified_decay", "gamma_delay", "gamma"):
        assert key in data, key
    assert data["delay_steps"] == 2 and data["delay_margin_steps"] >= 2
    assert data["stable_at_every_delay"] is True
    assert data["delay_certified_decay"] == data["certified_decay"] < 1.0
    assert max(data["delay_spectral_radii"]) <= data["certified_decay"] + 1e-9
    gains = load_controller_gains(out)
    np.testing.assert_array_equal(gains.k_1, np.array(data["K_1"]))
    assert_stable_at_every_delay(gains, 2)


@pytest.mark.parametrize("value,message", [
    ("-1", "argument --delay-steps: must be >= 0 samples, got -1"),
    ("1.5", "argument --delay-steps: must be an integer number of samples >= 0, got '1.5'"),
    ("eight", "argument --delay-steps: must be an integer number of samples >= 0"),
    ("101", "argument --delay-steps: must be <= 100 samples"),
])
def test_bad_delay_steps_is_a_clear_error(root, value, message):
    proc = run_main(root, "gains", "--config", SIM, "--published", "--delay-steps", value)
    assert proc.returncode == 2
    assert message in proc.stderr and "Traceback" not in proc.stderr


def test_delay_steps_refusals_name_the_option(root):
    proc = run_main(root, "gains", "--config", SIM, "--delay-steps", "13")
    assert proc.returncode == 2 and "--delay-steps" in proc.stderr and "at most 12" in proc.stderr
    proc = run_main(root, "gains", "--config", SIM, "--integral", "--delay-steps", "2")
    assert proc.returncode == 2 and "--delay-steps with --integral" in proc.stderr


@pytest.mark.parametrize("cfg", [SIM, EXP])
def test_without_delay_steps_the_output_is_unchanged(root, cfg, sim_config, exp_config):
    """Without the option: no delay line or key; the text is the head of the text with it,
    and the JSON is the evaluation's own dictionary."""
    config = sim_config if cfg == SIM else exp_config
    plain = run_main(root, "gains", "--config", cfg, "--published")
    delayed = run_main(root, "gains", "--config", cfg, "--published", "--delay-steps", "3")
    assert plain.returncode == 0 and delayed.returncode == 0
    assert "delay" not in plain.stdout
    assert delayed.stdout.startswith(plain.stdout[:-1] + "\n  input delay D = 3 samples")
    data = json.loads(run_main(root, "gains", "--config", cfg, "--published", "--json").stdout)
    expected = evaluate_gains(config, config.published).as_dict()
    assert set(data) == set(expected)
    for key in expected:
        if key != "timings_s":
            assert json.dumps(data[key]) == json.dumps(expected[key]), key


def test_help_explains_delay_steps(root):
    proc = run_main(root, "gains", "--help")
    assert proc.returncode == 0
    text = " ".join(proc.stdout.split())      # argparse wraps the lines
    for words in ("--delay-steps D", "the delay margin", "delay_margin_steps",
                  "first_unstable_delay_steps", "certified for a delay varying in [0, D]",
                  "not with --integral"):
        assert words in text, words
