"""A model of the Section 5 testbed for the offline study, beyond the paper (issue 30,
docs/reproduction.md 'The testbed model').

The paper's experiments settled slower than its model: 8.92, 10.04 and 10.34 s against the
offline study's 5.08, 8.66 and 8.42 s. Three things the model (3)-(5) leaves out, each a
field of a testbed file (``config/testbed_ardrone.yaml``), applied by ``simulate --testbed
FILE`` and :func:`apply_testbed`:

* ``attitude_tau`` (s): the drone's inner attitude loop as a first-order lag 1 / (tau s + 1)
  between the attitude commanded and the one flown (the paper's model tracks it at once);
* ``link_delay`` (s): every agent's command reaches its plant this late (the WiFi link of
  FL-AIR and of the JetBots), in whole samples of dt (rounded to the nearest);
* ``mocap_noise`` (m): the standard deviation of each coordinate of every position the
  controllers, their guards and the errors see (the Optitrack), the run's own stream.

:func:`fit_testbed` fits ``attitude_tau`` and ``link_delay`` to the three obstacle-free
experiments' t-bar by a grid search, the mocap noise held: the pair whose largest relative
error over the three is least (ties: the smaller tau, then the smaller delay). No ROS.
"""

import math
import os
from dataclasses import dataclass, replace
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

import yaml

from airground_formation.errors import ConfigError
from airground_formation.study.scenario import CONFIG_DIR, load_scenario
from airground_formation.study.simulation import SimulationSetup, make_setup, simulate

#: The paper's t-bar (s) of the three obstacle-free experiments (Section 5, Fig. 10) the
#: model is fitted to.
FIT_EXPERIMENTS = (("exp_triangle_top", 8.92), ("exp_line_segment", 10.04),
                   ("exp_triangle_right", 10.34))

#: The default grid of :func:`fit_testbed`: tau 0 to 0.8 s by 0.05 s, the delay 0 to 15
#: samples (0 to 300 ms at dt = 0.02 s).
TAU_GRID = tuple(round(0.05 * i, 2) for i in range(17))
DELAY_GRID = tuple(range(16))

#: The shipped testbed file.
DEFAULT_TESTBED = os.path.join(CONFIG_DIR, "testbed_ardrone.yaml")

_KEYS = ("name", "description", "attitude_tau", "link_delay", "mocap_noise", "fit")


@dataclass(frozen=True)
class TestbedModel:
    """What the testbed adds to the offline study (module docstring); zeros: the paper's
    model."""

    __test__ = False            # not a test class, whatever pytest reads in its name

    name: str = "paper"
    attitude_tau: float = 0.0   # s
    link_delay: float = 0.0     # s, every agent's command
    mocap_noise: float = 0.0    # m, per coordinate
    source: Optional[str] = None

    def delay_steps(self, dt: float) -> int:
        """The link delay in whole samples of ``dt`` (the nearest)."""
        return int(round(self.link_delay / dt))


def _number(data: Mapping[str, Any], key: str, low: float, high: float, unit: str,
            source: Optional[str]) -> float:
    value = data.get(key, 0.0)
    try:
        out = float(value)
    except (TypeError, ValueError):
        out = math.nan
    if isinstance(value, bool) or not (math.isfinite(out) and low <= out <= high):
        raise ConfigError(key, "must be a number in {:g}..{:g} {}, got {!r}".format(
            low, high, unit, value), source)
    return out


def parse_testbed(data: Any, source: Optional[str] = None) -> TestbedModel:
    """A TestbedModel from a testbed file's mapping; a bad or unknown key is a ConfigError
    naming it."""
    if not isinstance(data, dict):
        raise ConfigError("testbed", "must be a mapping of {}, got {!r}".format(
            ", ".join(_KEYS), type(data).__name__), source)
    unknown = sorted(str(k) for k in set(data) - set(_KEYS))
    if unknown:
        raise ConfigError(unknown[0], "unknown key (known: {})".format(", ".join(_KEYS)), source)
    name = data.get("name", "testbed")
    if not isinstance(name, str) or not name:
        raise ConfigError("name", "must be a non-empty string, got {!r}".format(name), source)
    return TestbedModel(name=name,
                        attitude_tau=_number(data, "attitude_tau", 0.0, 2.0, "s", source),
                        link_delay=_number(data, "link_delay", 0.0, 1.0, "s", source),
                        mocap_noise=_number(data, "mocap_noise", 0.0, 0.1, "m", source),
                        source=source)


def load_testbed(path: str) -> TestbedModel:
    """The testbed file at ``path`` (YAML); an unreadable or malformed one is a
    ConfigError naming the file."""
    try:
        with open(path, encoding="utf-8") as handle:
            data = yaml.safe_load(handle)
    except OSError as exc:
        raise ConfigError("testbed", "cannot read {}: {}".format(path, exc.strerror), path)
    except UnicodeDecodeError as exc:
        raise ConfigError("testbed", "not UTF-8 text: {}".format(exc), path)
    except yaml.YAMLError as exc:
        raise ConfigError("testbed", "not valid YAML: {}".format(exc), path)
    return parse_testbed(data, path)


def apply_testbed(setup: SimulationSetup, model: TestbedModel) -> SimulationSetup:
    """``setup`` with the model's lag, its delay on every agent's command (added to any
    the setup has) and its mocap noise."""
    d = model.delay_steps(setup.dt)
    delay = tuple(int(x) + d for x in setup.command_delay)
    return replace(setup, attitude_tau=model.attitude_tau, mocap_noise=model.mocap_noise,
                   command_delay=delay)


def experiment_t_bars(model: TestbedModel, names: Sequence[str]) -> Dict[str, Optional[float]]:
    """t-bar (s) of each named scenario in the ideal mode under ``model``."""
    out = {}   # type: Dict[str, Optional[float]]
    for name in names:
        setup = apply_testbed(make_setup(load_scenario(name), "ideal"), model)
        out[name] = simulate(setup)[0].t_bar
    return out


@dataclass(frozen=True)
class FitResult:
    """The best model of :func:`fit_testbed`, its largest relative error and the whole
    grid: (tau, delay samples, largest relative error or None where a run never settled,
    {scenario: t-bar})."""

    model: TestbedModel
    max_error: float
    t_bars: Dict[str, Optional[float]]
    grid: List[Tuple[float, int, Optional[float], Dict[str, Optional[float]]]]


def fit_testbed(mocap_noise: float = 0.0002, taus: Sequence[float] = TAU_GRID,
                delays: Sequence[int] = DELAY_GRID,
                experiments: Sequence[Tuple[str, float]] = FIT_EXPERIMENTS,
                dt: float = 0.02, progress=None) -> FitResult:
    """The grid search of the module docstring: every (tau, delay) pair, each experiment
    run once (noise-free but for the mocap's), the largest |t-bar / paper - 1| over the
    experiments as the pair's error (a run that never settles rules the pair out)."""
    if not experiments:
        raise ValueError("no experiments to fit to")
    grid = []
    best = None
    total = len(taus) * len(delays)
    for i, tau in enumerate(taus):
        for j, d in enumerate(delays):
            model = TestbedModel("fit", float(tau), d * dt, mocap_noise)
            t_bars = experiment_t_bars(model, [n for n, _ in experiments])
            error = None
            if all(t is not None for t in t_bars.values()):
                error = max(abs(t_bars[n] / paper - 1.0) for n, paper in experiments)
            grid.append((float(tau), int(d), error, t_bars))
            if error is not None and (best is None or error < best[0] - 1e-12):
                best = (error, model, t_bars)
            if progress is not None:
                progress(i * len(delays) + j + 1, total)
    if best is None:
        raise ValueError("no pair of the grid settles every experiment")
    return FitResult(best[1], best[0], best[2], grid)


def testbed_yaml(fit: FitResult, dt: float = 0.02) -> str:
    """The text of a testbed file from a fit, the procedure and its result as comments."""
    m = fit.model
    taus = sorted({g[0] for g in fit.grid})
    delays = sorted({g[1] for g in fit.grid})
    lines = [
        "# The Section 5 testbed for the offline study (study/testbed.py, beyond the paper):",
        "# the drone's inner attitude loop as a first-order lag, the link's delay on every",
        "# agent's command and the mocap's position noise. Applied by",
        "#   python -m airground_formation simulate --scenario exp_triangle_top --testbed "
        "config/testbed_ardrone.yaml",
        "# Written by 'python -m airground_formation reproduce --fit-testbed FILE': a grid",
        "# search over tau {:g}..{:g} s and the delay {}..{} samples of {:g} s, the mocap "
        "noise held,".format(taus[0], taus[-1], delays[0], delays[-1], dt),
        "# the pair with the least largest relative t-bar error over {}.".format(
            ", ".join(n for n, _ in FIT_EXPERIMENTS)),
        "# Largest error {:.1f} %; t-bar {} (paper {}).".format(
            100 * fit.max_error,
            ", ".join("{:.2f}".format(fit.t_bars[n]) for n, _ in FIT_EXPERIMENTS),
            ", ".join("{:.2f}".format(p) for _, p in FIT_EXPERIMENTS)),
        "name: ardrone_wifi",
        "description: AR.Drone 2.0 under FL-AIR and two JetBots over WiFi, Optitrack "
        "(fitted to Section 5)",
        "attitude_tau: {:g}".format(m.attitude_tau),
        "link_delay: {:g}".format(round(m.link_delay, 6)),
        "mocap_noise: {:g}".format(m.mocap_noise),
        "fit: {{max_relative_error: {:.4f}}}".format(fit.max_error),
    ]
    return "\n".join(lines) + "\n"


#: What the shipped file's fit (2026-12-25, the default grid) says beside published figures:
#: measured once on that grid, so written for that file only.
SHIPPED_FIT_NOTES = """**Against published figures.** tum_ardrone's state estimator (Engel, Sturm, Cremers)
models the AR.Drone's roll and pitch as first order at c3 = 10 1/s, a time constant of
0.1 s, and its control delay as 45 ms plus the measured odometry ping (with 20 ms added for
ROS; at least 50 ms, about 90 ms at its default 25 ms ping). The fitted 140 ms is above
that, and the fitted tau is about five times the estimator's. No published FL-AIR figure
for the attitude loop was found in the sources at hand.

**What the fit does not pin down.** On the grid of 2026-12-25 the best pair's neighbours
are far worse (tau 0.5 or 0.6 s at 140 ms: 25 % and 42 %; 120 or 160 ms at tau 0.55 s:
22 % and 39 %), and the next best pairs lie far apart: (0.75 s, 20 ms) 14.9 %, (0.65 s,
80 ms) 15.9 %, (0.75 s, 0 ms) 16.2 %, (0.60 s, 120 ms) 16.6 %. The three t̄ trade tau
against the delay and do not identify the delay; with tau held to 0.2 s or less no pair
came within 29 %. Read tau as everything that slows the drone's response beyond (5) (its
onboard loops, the oscillation of Fig. 10), not as a measurement of its attitude loop.
"""

#: Where docs/reproduction.md's testbed section starts (``reproduce --testbed-only``
#: rewrites it up to the next section of the same level).
TESTBED_HEADING = "\n### The testbed model (beyond the paper)\n"


def _t(value: Optional[float]) -> str:
    return "not reached" if value is None else "{:.2f}".format(value)


def testbed_section(model: TestbedModel, display: str = "config/testbed_ardrone.yaml",
                    paper: Sequence[Tuple[str, float]] = (), fit_notes: bool = True) -> str:
    """docs/reproduction.md's section: the model, each Section 5 experiment (``paper``:
    (scenario, the paper's t-bar)) offline without and with it, noise-free but for the
    mocap's, and with ``fit_notes`` (the shipped file) its fit beside published figures."""
    import numpy as np
    rows = []
    reached = {}
    g1_swing = {}   # the largest |G1 error| over a run's last 10 s, for the runs not reached
    collided = []
    for name, paper_t in paper:
        base_setup = make_setup(load_scenario(name), "ideal")
        base = simulate(base_setup)[0]
        res = simulate(apply_testbed(base_setup, model), keep_series=True)[0]
        reached[name] = res.t_bar
        if res.t_bar is None:
            last = int(round(10.0 / base_setup.dt))
            g1_swing[name] = float(np.abs(res.errors[-last:, 2:4]).max())
        if res.collided:
            collided.append(name)
        dev = "-" if res.t_bar is None else "{:+.1f} %".format(100 * (res.t_bar / paper_t - 1))
        rows.append("| {} | {:.2f} | {} | {} ({}, {}) | {} | {} |".format(
            name, paper_t, _t(base.t_bar), _t(res.t_bar), _t(res.t_bar_1), _t(res.t_bar_2),
            dev, "at {:.2f} s, {:.3f} m".format(res.first_collision_time,
                                               res.min_center_distance_12)
            if res.collided else "no ({:.3f} m)".format(res.min_center_distance_12)))
    dt = make_setup(load_scenario(FIT_EXPERIMENTS[0][0]), "ideal").dt
    published = SHIPPED_FIT_NOTES if fit_notes else (
        "This is not the shipped file: the shipped fit's notes do not apply to it.\n")
    text = TESTBED_HEADING + """
`{display}` ({name}), applied by `simulate --testbed {display}` (study/testbed.py):
the drone's inner attitude loop as a first-order lag of time constant **tau = {tau:g} s**,
a **link delay of {delay:g} ms** ({steps} samples) on every agent's command, and the mocap's
position noise, {noise:g} m per coordinate (the stub's default, Optitrack's sub-millimetre
class). Without `--testbed` nothing changes.

**How it was fitted** (`python -m airground_formation reproduce --fit-testbed FILE`): a grid
search over tau 0 to 0.8 s by 0.05 s and the delay 0 to 15 samples (0-300 ms), the mocap
noise held; for each pair the three obstacle-free experiments (Triangle Top, Line Segment,
Triangle Right, the experimental gains (38)-(40), eps 0.20 m) run once, and the pair whose
largest |t̄ / paper − 1| is least is kept (ties: the smaller tau, then the smaller delay).

{published}
| scenario | paper t̄ (s) | offline t̄ (s) | testbed model t̄ (t̄₁, t̄₂) (s) | vs paper | G1-G2 collision (least centre distance) |
|---|---|---|---|---|---|
{rows}
""".format(display=display, name=model.name, tau=model.attitude_tau,
           delay=1000 * model.link_delay, steps=model.delay_steps(dt),
           noise=model.mocap_noise, rows="\n".join(rows), published=published)
    if collided:
        text += ("\nWith the link's delay the paper's APF alone (no guard, as in the paper) let "
                 "G1 and G2 within 2 d_Safe in {}; the experiments report no collision.\n"
                 ).format(", ".join(collided))
    cones = [reached.get(n, "missing") for n in ("cones", "cones_swapped")]
    if "missing" not in cones:
        if None in cones:
            swing = ", ".join("{} {:.3f} m".format(n, v) for n, v in sorted(g1_swing.items()))
            text += ("\nThe cones' order, again under the model: {} (the paper: cones 15.94 s, "
                     "swapped 9.66 s). A run not reached keeps G1 oscillating about its "
                     "standing offset by the cones, the link's delay on the APF (28) of the "
                     "nearest cones: G1's largest error over the run's last 10 s is {} "
                     "(eps 0.20 m). The order cannot be read.\n").format(
                         ", ".join("{} {}".format(n, _t(t)) for n, t in zip(
                             ("cones", "swapped"), cones)), swing)
        else:
            order = "the paper's" if cones[0] > cones[1] else "reversed"
            text += ("\nThe cones' order, again under the model: cones {}, swapped {}: {} "
                     "(the paper: cones 15.94 s, swapped 9.66 s).\n").format(
                         _t(cones[0]), _t(cones[1]), order)
    return text
