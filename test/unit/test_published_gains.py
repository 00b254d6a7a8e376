"""The published gains (29)-(31) and (38)-(40) against (32), (41) and the LMI optimum."""

import numpy as np
import pytest

from airground_formation.synthesis.lmi import closed_loop_eigenvalues, evaluate_gains, optimal_cost

# (32) and (41): eigenvalue, multiplicity.
PAPER_32 = [(0.6985, 2), (0.7572, 2), (0.8066, 2), (0.9988, 2)]
PAPER_41 = [(0.8341, 2), (0.8435, 2), (0.9849 + 0.0163j, 2), (0.9849 - 0.0163j, 2)]


def _expand(table):
    return np.array(sorted([z for z, mult in table for _ in range(mult)],
                           key=lambda z: (z.real, z.imag)))


@pytest.mark.parametrize("which,table", [("sim", PAPER_32), ("exp", PAPER_41)])
def test_published_gains_reproduce_paper_eigenvalues(which, table, sim_config, exp_config):
    config = sim_config if which == "sim" else exp_config
    eig = closed_loop_eigenvalues(config.model, config.published.stacked())
    expected = _expand(table)
    assert eig.shape == expected.shape
    got = np.array(sorted(eig, key=lambda z: (round(z.real, 4), round(z.imag, 4))))
    np.testing.assert_allclose(np.round(got.real, 4), expected.real, atol=1e-12)
    np.testing.assert_allclose(np.round(got.imag, 4), expected.imag, atol=1e-12)


def test_published_gains_are_near_the_optimum(sim_config, exp_config):
    for config, gap_design in ((sim_config, 2e-7), (exp_config, 3e-4)):
        gamma_star = optimal_cost(config)
        report = evaluate_gains(config, config.published, gamma_optimal=gamma_star)
        assert report.gamma >= gamma_star * (1 - 1e-7)
        assert report.relative_gap < 1e-3
        # design.md section 2 measured these gaps; ours must agree in size.
        assert report.relative_gap < 1.5 * gap_design
        assert report.stable


def test_gamma_star_matches_design_notes(sim_config, exp_config):
    # design.md section 2: gamma* ~ 40008.004 (simulation), ~ 2000.400 (experiment);
    # and the lower bound 2 max(Q_e) that no gain can beat.
    sim, exp = optimal_cost(sim_config), optimal_cost(exp_config)
    assert sim == pytest.approx(40008.004, rel=1e-6)
    assert exp == pytest.approx(2000.400, rel=1e-6)
    assert sim >= 2 * sim_config.q_e.max()
    assert exp >= 2 * exp_config.q_e.max()
