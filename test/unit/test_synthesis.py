"""LMI synthesis: optimality, certified stability, determinism, bad weights."""

import copy
import os

import numpy as np
import pytest
import yaml

from airground_formation.errors import ConfigError, SynthesisError
from airground_formation.synthesis.gains import parse_gains_config
from airground_formation.synthesis.lmi import (closed_loop_eigenvalues, optimal_gain,
                                               synthesize_gains)
from airground_formation.synthesis.problem import (cost_matrices, jury_disc_margins,
                                                   worst_case_cost)


@pytest.fixture(scope="module")
def reports(sim_config, exp_config):
    return {"sim": synthesize_gains(sim_config), "exp": synthesize_gains(exp_config)}


@pytest.mark.parametrize("which", ["sim", "exp"])
def test_synthesised_gains_reach_optimum_and_are_stable(which, reports):
    report = reports[which]
    assert 0.0 <= report.relative_gap < 1e-4
    eig = closed_loop_eigenvalues(report.gains.model, report.gains.stacked())
    assert np.abs(eig).max() < 1.0
    assert report.stable
    assert report.spectral_radius <= report.certified_decay + 1e-9


@pytest.mark.parametrize("which", ["sim", "exp"])
def test_synthesis_is_deterministic(which, reports, sim_config, exp_config):
    config = sim_config if which == "sim" else exp_config
    again = synthesize_gains(config)
    first = reports[which].gains
    for a, b in ((first.k_a, again.gains.k_a), (first.k_1, again.gains.k_1),
                 (first.k_2, again.gains.k_2)):
        np.testing.assert_array_equal(a, b)


def test_synthesised_drone_gain_is_pd_shaped(reports):
    # (34): roll reads only the y^F error and its rate, pitch only the x^F ones.
    k_a = reports["sim"].gains.k_a
    assert k_a[0, 0] == 0.0 and k_a[0, 2] == 0.0 and k_a[1, 1] == 0.0 and k_a[1, 3] == 0.0
    assert k_a[0, 1] < 0 < k_a[1, 0]


def test_unstable_optimum_exists_and_is_rejected(exp_config, reports):
    """design.md: some optimal gains are unstable. The solver's own answer to (36)
    with the experimental weights is one; the selection rule never returns it."""
    gamma_star, k_raw = optimal_gain(exp_config)
    model = exp_config.model
    a_d, b_d = model.discrete_system()
    cost = cost_matrices(a_d, b_d, exp_config.q_e, exp_config.q_u)
    assert worst_case_cost(cost, k_raw, model.measurement_matrix()) <= gamma_star * (1 + 1e-6)
    assert np.abs(closed_loop_eigenvalues(model, k_raw)).max() > 1.0
    report = reports["exp"]
    assert report.stable and report.relative_gap < 1e-4


@pytest.mark.parametrize("rho", [0.5, 0.9, 0.99])
def test_jury_margins_match_the_eigenvalues(rho):
    """The four Jury margins are all >= 0 exactly when both roots lie in |z| <= rho."""
    rng = np.random.default_rng(7)
    trace = rng.uniform(-2.5, 2.5, 4000)
    det = rng.uniform(-1.5, 1.5, 4000)
    margins = np.array(jury_disc_margins(trace, det, rho))
    inside = np.all(margins >= 0, axis=0)
    radius = np.array([np.abs(np.roots([1.0, -t, d])).max() for t, d in zip(trace, det)])
    agree = inside == (radius <= rho)
    near = np.abs(radius - rho) < 1e-6
    assert np.all(agree | near)
    assert 100 < inside.sum() < 3900  # both outcomes occur


def _config_dict(path):
    with open(path) as handle:
        return yaml.safe_load(handle)


@pytest.fixture
def sim_dict(root):
    return _config_dict(os.path.join(root, "config", "gains_simulation.yaml"))


@pytest.mark.parametrize("mutate,key", [
    (lambda d: d.update(Q_e=[[1.0] * 8] * 7), "Q_e"),
    (lambda d: d.update(Q_e={"diag": [1.0] * 7}), "Q_e.diag"),
    (lambda d: d.update(Q_u={"diag": [0.01, 0.01, 0.04, 0.04, 0.04, -0.04]}), "Q_u"),
    (lambda d: d.update(Q_u={"diag": [0.01, 0.01, 0.04, 0.04, 0.04, 0.0]}), "Q_u"),
    (lambda d: d.update(Q_e=(np.eye(8) + np.triu(np.ones((8, 8)), 1)).tolist()), "Q_e"),
    (lambda d: d.update(Q_e={"diag": [1.0] * 7 + [float("nan")]}), "Q_e.diag[7]"),
    (lambda d: d.update(Q_e={"diag": [1.0] * 7 + ["x"]}), "Q_e.diag[7]"),
    (lambda d: d.pop("Q_u"), "Q_u"),
    (lambda d: d.update(Qe=1), "Qe"),
    (lambda d: d.update(dt=-0.02), "dt"),
    (lambda d: d.update(drone_measurement="z_B"), "drone_measurement"),
    (lambda d: d.update(drone_measurement="z_A_prime"), "alpha"),
    (lambda d: d["published"].update(K_A=[[0.0, 1.0], [1.0, 0.0]]), "published.K_A[0]"),
    (lambda d: d["synthesis"].update(solver="MOSEK"), "synthesis.solver"),
    (lambda d: d["synthesis"].update(decay_tolerance=1e-300), "synthesis.decay_tolerance"),
    (lambda d: d["synthesis"].update(cost_tolerance=0.5), "synthesis.cost_tolerance"),
    (lambda d: d.update(Q_e={"diag": [0.0] * 8}), "Q_e"),
    (lambda d: d.update(R=10 ** 400), "R"),
])
def test_bad_weights_name_the_key(sim_dict, mutate, key):
    data = copy.deepcopy(sim_dict)
    mutate(data)
    with pytest.raises(ConfigError) as info:
        parse_gains_config(data, source="bad.yaml")
    assert info.value.key == key
    assert key in str(info.value) and "bad.yaml" in str(info.value)


def test_indefinite_weight_message_says_so(sim_dict):
    data = copy.deepcopy(sim_dict)
    data["Q_e"] = {"diag": [1.0] * 7 + [-1.0]}
    with pytest.raises(ConfigError, match="positive semidefinite"):
        parse_gains_config(data)


@pytest.mark.parametrize("tolerance", [1e-9, 1e-7, 1e-5])
def test_synthesis_never_returns_an_unstable_gain(sim_dict, tolerance):
    """Weights that leave the drone's own errors free make the LMI indifferent to
    the drone: synthesis either certifies a Schur-stable gain or raises."""
    data = copy.deepcopy(sim_dict)
    data["Q_e"] = {"diag": [0.0, 0.0, 0.0, 0.0, 2e4, 2e4, 2e4, 2e4]}
    data["synthesis"]["cost_tolerance"] = tolerance
    config = parse_gains_config(data)
    try:
        report = synthesize_gains(config)
    except SynthesisError as exc:
        assert tolerance < 1e-5, "the default tolerance must succeed: {}".format(exc)
    else:
        eig = closed_loop_eigenvalues(config.model, report.gains.stacked())
        assert np.abs(eig).max() < 1.0
        assert report.relative_gap <= 2 * tolerance
