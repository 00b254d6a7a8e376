"""The offline study as users run it: one scenario, a Monte Carlo batch, or the
reproduction table of Section 4 (``docs/reproduction.md``)."""

import os
import sys
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from airground_formation.study.results import RunResult
from airground_formation.study.scenario import load_scenario
from airground_formation.study.simulation import MODES, SimulationSetup, make_setup, simulate

#: The paper's t-bar (s) of Section 4; None where the formation was not reached.
PAPER_T_BAR = {
    ("triangle_top", "ideal"): 54.76, ("line_segment", "ideal"): 59.38,
    ("triangle_right", "ideal"): 59.38,
    ("triangle_top", "no_apf"): 54.76, ("line_segment", "no_apf"): None,
    ("triangle_right", "no_apf"): None,
    ("triangle_top", "disturbed"): 54.22, ("line_segment", "disturbed"): 112.14,
    ("triangle_right", "disturbed"): 112.1,
}
PAPER_COLLISION = {("line_segment", "no_apf"): True, ("triangle_right", "no_apf"): True}
SHAPES = ("triangle_top", "line_segment", "triangle_right")


class Progress:
    """A one-line progress bar on stderr (a line per 10 % when stderr is not a terminal)."""

    def __init__(self, label: str, stream=None) -> None:
        self.label = label
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.last_decile = -1

    def __call__(self, done: int, total: int) -> None:
        frac = done / float(total)
        if self.tty:
            bar = "#" * int(30 * frac)
            self.stream.write("\r{} [{:30s}] {}/{}".format(self.label, bar, done, total))
            if done == total:
                self.stream.write("\n")
        elif int(frac * 10) > self.last_decile:
            self.last_decile = int(frac * 10)
            self.stream.write("{}: {}/{} runs\n".format(self.label, done, total))
        self.stream.flush()


def plot_run(path: str, setup: SimulationSetup, result: RunResult, title: str = "") -> None:
    """Figure of one run (with series), as Figs. 6-8."""
    from airground_formation.study.figures import plot_formation
    traj = result.trajectory
    collision_at = None
    if result.first_collision_time is not None:
        k = int(round(result.first_collision_time / setup.dt))
        collision_at = tuple(0.5 * (traj[k, 4:6] + traj[k, 7:9]))
    sc = setup.scenario
    plot_formation(path, sc.target, setup.limits.r, traj[:, 0:2], traj[:, 4:7], traj[:, 7:10],
                   obstacles=sc.obstacles, collision_at=collision_at,
                   title=title or "{} ({})".format(sc.name, setup.mode))


def _fmt(t: Optional[float]) -> str:
    return "-" if t is None else "{:.2f}".format(t)


#: One line on a difference over 5 % from the paper, per row.
WHY = {
    ("triangle_top", "disturbed"): "the paper's run is earlier than the ideal one: it needs "
                                   "little noise, while at V = 0.1 the drone's spread is eps "
                                   "(see the distribution below)",
    ("line_segment", "disturbed"): "at V = 0.1, (33) holds only near the end of the 120 s run "
                                   "if at all; the paper's value is one draw of that distribution",
    ("triangle_right", "disturbed"): "as Line Segment: one draw of a distribution that ends at "
                                     "120 s",
    ("exp_triangle_top", None): "the testbed, not modelled offline: a real AR.Drone that "
                                "oscillates off its goal (Fig. 10), mocap and radio latency, "
                                "the JetBots' own dynamics",
    ("exp_line_segment", None): "as exp_triangle_top: the testbed's drone and robots",
    ("exp_triangle_right", None): "as exp_triangle_top: the testbed's drone and robots",
    ("cones", None): "as exp_triangle_top, and the order of the two cone runs is not pinned "
                     "(see the section on the cones' order)",
    ("cones_swapped", None): "as cones: the order of the two cone runs is decided by details "
                             "the paper does not give (see the section on the cones' order)",
}


def _dev(ours: Optional[float], paper: Optional[float], key) -> Tuple[str, str]:
    """("+x.x %", the reason when over 5 %) of ours against the paper's."""
    if paper is None or ours is None:
        return "", ""
    dev = 100.0 * (ours - paper) / paper
    return "{:+.1f} %".format(dev), (WHY.get(key, "(not explained)") if abs(dev) > 5 else "")


def reproduction_table(seed: int, figures_dir: Optional[str], doc_dir: str,
                       disturbed: Optional[Dict[str, object]] = None) -> str:
    """Markdown for docs/reproduction.md: 3 shapes x 3 modes beside the paper.

    ``disturbed``: {shape: Batch at Sigma = 0.1 I_6} (study/distribution.py); the disturbed
    rows then compare the paper with the median t-bar of the runs that reached the formation.
    """
    rows = []
    for name in SHAPES:
        sc = load_scenario(name)
        for mode in MODES:
            setup = make_setup(sc, mode)
            seeds = [seed] if mode == "disturbed" else [None]
            res = simulate(setup, seeds=seeds, keep_series=True)[0]
            fig = ""
            if figures_dir:
                fig_path = os.path.join(figures_dir, "{}_{}.png".format(name, mode))
                plot_run(fig_path, setup, res)
                fig = "[figure]({})".format(os.path.relpath(fig_path, doc_dir))
            paper = PAPER_T_BAR[(name, mode)]
            paper_coll = PAPER_COLLISION.get((name, mode), False)
            ours, ours_text = res.t_bar, _fmt(res.t_bar) if res.t_bar is not None \
                else "not reached"
            coll = "yes, at {:.2f} s".format(res.first_collision_time) if res.collided else "no"
            if mode == "disturbed" and disturbed:
                b = disturbed[name]
                ours = b.median
                ours_text = "median {} ({:.0f} % of {} runs reached; seed {}: {})".format(
                    _fmt(ours), 100 * b.share_reached, b.runs, seed, ours_text)
                coll = "{:.1f} % of runs (seed {}: {})".format(100 * b.share_collided, seed, coll)
            dev, why = _dev(ours, paper, (name, mode))
            rows.append("| {} | {} | {} | {} | {} | {} | {} | {} | {:.3f} | {} |".format(
                name, mode, _fmt(paper) if paper is not None else "not reached", ours_text,
                dev, why, "yes" if paper_coll else "no", coll, res.min_center_distance_12,
                fig))
    head = ("| shape | mode | paper t̄ (s) | our t̄ (s) | vs paper | why (> 5 %) | paper collision "
            "| our collision | min centre distance G1-G2 (m) | figure |\n"
            "|---|---|---|---|---|---|---|---|---|---|")
    return head + "\n" + "\n".join(rows) + "\n"


def stationary_error_std(setup: SimulationSetup) -> np.ndarray:
    """Stationary standard deviation of the 8 errors under d(k) ~ N(0, variance I_6).

    Solves the discrete Lyapunov equation P = A_cl P A_cl' + B_d Sigma B_d' of the
    linear error system (15) closed by (24) (no clipping, no APF).
    """
    from scipy.linalg import solve_discrete_lyapunov
    model = setup.gains.model
    a_d, b_d = model.discrete_system()
    a_cl = a_d + b_d @ setup.gains.stacked() @ model.measurement_matrix()
    w = b_d @ (setup.params.disturbance_variance * np.eye(6)) @ b_d.T
    return np.sqrt(np.diag(solve_discrete_lyapunov(a_cl, w)))


DOC_INTRO = """# Reproduction of Section 4 (offline study)

Generated by `python -m airground_formation reproduce` (`make reproduce`); do not edit by hand.

Model (design.md section 3): plant and controller share dt = 0.02 s, explicit Euler with the
inputs held over each step; the drone model (5) from rest; unicycles (1) driven through the FL
inverse (2) with |v| <= 0.5 m/s and |omega| <= 0.5 rad/s clipped each on its own; APF (26)-(28)
between points R (k_rep = 700, d_rep = 5R, M = 1.4 kg); a collision when the centres of G1 and
G2 come within 2 d_Safe = 0.26 m, which in `no_apf` halts both ground robots for the rest of the
run; the published gains (29)-(31); t-bar of (33) with eps = 0.10 m. `disturbed` adds
d(k) ~ N(0, 0.1 I_6) to u before the FL inverse, one seeded generator per run, and is reported
as a distribution over seeds (below), not by one run.

## Start positions

The paper gives no numeric initial positions, and its figures are not in this repository, so
the scenario files choose them from the text: the ground robots start on the side of the
arena away from the drone's goal; in Triangle Top each starts on its own side (Fig. 7a shows no
clash without APF); in Line Segment and Triangle Right their goals make their paths cross,
which Figs. 7b-7c show ends in a collision without APF. Among such starts, those where the
APF run keeps the centres furthest apart were taken (a small grid of symmetric starts was
searched for that margin only; the t-bar values played no part), because the live graph,
with its timing jitter, must not collide either. The drone dominates t-bar: its slowest
closed-loop pole 0.9988 (32) is a time constant of 0.02 / (1 - 0.9988) = 16.7 s, so t-bar grows
by about 16.7 s ln(e0'/e0) with the drone's initial offset e0 along its slowest axis. The
drone starts at (-2, -2) (Triangle Top) and (-2, -2.5) (the other two), its goal being (0, 1):
3 m and 3.5 m along y (and 2 m along x), the paper's two t-bar values being 4.6 s apart. These were chosen once, by this reasoning, and not tuned run by run.

## Results

"""

#: Section 5's t-bar (t-bar_1, t-bar_2) from the testbed, eps = 0.20 m.
PAPER_EXPERIMENTS = (
    ("exp_triangle_top", 8.92, 6.60, 8.92), ("exp_line_segment", 10.04, None, None),
    ("exp_triangle_right", 10.34, None, None), ("cones", 15.94, 9.80, 15.94),
    ("cones_swapped", 9.66, 8.20, 9.66),
)

DOC_EXPERIMENTS = """
## Section 5 (experiments), in the offline study

The paper's numbers come from the real testbed (Optitrack, AR.Drone 2.0, JetBots); ours from
the offline study with the experimental gains (38)-(40) (`config/gains_experiment.yaml`, the
corrected z'_A) and eps = 0.20 m, on scenario files whose start positions follow the text
(ground robots starting on the sides opposite to their goals; for the cones, y_A^d raised by
0.5 m and three cones of radius 0.1 m in front of the robots), chosen once and not tuned to the
numbers. The live graph runs the same files (`roslaunch airground_formation sim.launch
scenario:=cones`). A cone is hit when a centre comes within d_Safe + its radius = 0.23 m.

| scenario | paper t̄ (t̄₁, t̄₂) (s) | our t̄ (t̄₁, t̄₂) (s) | vs paper (t̄) | why (> 5 %) | closest centre to a cone (m) | G1-G2 collision | figure |
|---|---|---|---|---|---|---|---|
{rows}
"""


def _triple(a, b, c) -> str:
    if a is None:
        return "not reached"
    inner = ", ".join(_fmt(x) for x in (b, c)) if b is not None or c is not None else ""
    return "{}{}".format(_fmt(a), " ({})".format(inner) if inner else "")


def experiment_rows(figures_dir: Optional[str], doc_dir: str) -> str:
    """Rows of the Section 5 table: each experiment scenario in the offline study."""
    rows = []
    for name, paper, paper_1, paper_2 in PAPER_EXPERIMENTS:
        sc = load_scenario(name)
        setup = make_setup(sc, "ideal")
        res = simulate(setup, keep_series=True)[0]
        traj = res.trajectory
        if sc.obstacles:
            closest = min(float(np.hypot(traj[:, c] - ox, traj[:, c + 1] - oy).min())
                          for c in (4, 7) for ox, oy in sc.obstacles)
            cone = "{:.3f} (limit {:.2f})".format(closest, setup.params.d_safe + sc.obstacle_radius)
        else:
            cone = "-"
        fig = ""
        if figures_dir:
            fig_path = os.path.join(figures_dir, "{}.png".format(name))
            plot_run(fig_path, setup, res)
            fig = "[figure]({})".format(os.path.relpath(fig_path, doc_dir))
        dev, why = _dev(res.t_bar, paper, (name, None))
        rows.append("| {} | {} | {} | {} | {} | {} | {} | {} |".format(
            name, _triple(paper, paper_1, paper_2), _triple(res.t_bar, res.t_bar_1, res.t_bar_2),
            dev, why, cone, "yes" if res.collided else "no", fig))
    return "\n".join(rows)


def experiments_testbed_section(path: Optional[str] = None) -> str:
    """The testbed model's section (study/testbed.py) for the Section 5 experiments, from
    the testbed file at ``path`` (the shipped config/testbed_ardrone.yaml)."""
    from airground_formation.study.testbed import DEFAULT_TESTBED, load_testbed, testbed_section
    path = path or DEFAULT_TESTBED
    shown = os.path.relpath(path, os.path.dirname(os.path.dirname(DEFAULT_TESTBED)))
    return testbed_section(load_testbed(path), shown if not shown.startswith("..") else path,
                           paper=[(n, p) for n, p, _, _ in PAPER_EXPERIMENTS],
                           fit_notes=os.path.realpath(path) == os.path.realpath(DEFAULT_TESTBED))


LIVE_HEADING = "\n## Section 5 on the live graph\n"
LIVE_MARK = "<!-- LIVE GRAPH TABLE (issue 17, item 2): written by live_graph_section() -->"


def _median(values: Sequence[float]) -> Optional[float]:
    return float(np.median(values)) if values else None


def _spread(values: Sequence[float]) -> str:
    if not values:
        return "not reached"
    return "{} ({}-{})".format(_fmt(_median(values)), _fmt(min(values)), _fmt(max(values)))


def live_graph_section(live_results: Optional[Sequence[Dict[str, object]]] = None,
                       why_missing: str = "") -> str:
    """Section 5 on the live graph (stub-backed ROS graph), beside the paper and the
    offline study of the same scenario.

    ``live_results``: one dict per live run (live/runs.py's ``LiveRun.as_dict``)
    with at least ``scenario``, ``seed``, ``t_bar`` (None: not reached), ``t_bar_1``,
    ``t_bar_2``, ``collided`` and ``min_d12``. None: the live runs were not made by this
    ``reproduce`` (``why_missing`` says why); the section says so and keeps its place.
    """
    head = LIVE_HEADING + "\n" + LIVE_MARK + "\n"
    if not live_results:
        return head + ("\nNot generated by this run{}: `make reproduce` (or `reproduce "
                       "--live-seeds N`, with the catkin build sourced) runs the three shapes, "
                       "the cones, the cones swapped and the scripted jammer on the live graph."
                       "\n".format(" (" + why_missing + ")" if why_missing else ""))
    paper = {name: (t, t1, t2) for name, t, t1, t2 in PAPER_EXPERIMENTS}
    order = [name for name, *_ in PAPER_EXPERIMENTS]
    names = sorted({str(r["scenario"]) for r in live_results},
                   key=lambda n: (order.index(n) if n in order else len(order), n))
    rows = []
    for name in names:
        runs = [r for r in live_results if r["scenario"] == name]
        ok = [r for r in runs if not r.get("error")]
        t = [float(r["t_bar"]) for r in ok if r["t_bar"] is not None]
        t1 = [float(r["t_bar_1"]) for r in ok if r.get("t_bar_1") is not None]
        t2 = [float(r["t_bar_2"]) for r in ok if r.get("t_bar_2") is not None]
        sc = load_scenario(name)
        offline = None if sc.jammer_start is not None else \
            simulate(make_setup(sc, "ideal"))[0].t_bar
        p = paper.get(name, (None, None, None))
        dev, why = _dev(_median(t), p[0], (name, None))   # the reasons of the offline rows
        d12 = [float(r["min_d12"]) for r in ok if r.get("min_d12") is not None]
        vs_off = "" if offline is None or not t else "{:+.1f} %".format(
            100.0 * (_median(t) - offline) / offline)
        rows.append("| {} | {} | {} | {} / {} | {} | {}, {} | {} | {} | {} | {} | {} |".format(
            name, _triple(*p) if p[0] is not None else "- (no t̄ in the paper)",
            _fmt(offline), len(t), len(runs), _spread(t), _fmt(_median(t1)), _fmt(_median(t2)),
            vs_off, dev or "-", why or ("" if dev else "-"),
            sum(bool(r["collided"]) for r in ok), "{:.3f}".format(min(d12)) if d12 else "-"))
    rates = sorted({float(r.get("rate", 0.0)) for r in live_results})
    errors = [r for r in live_results if r.get("error")]
    note = ("\nEach row: {} launches of `sim.launch` (the stub's seeds {}), at rate {} with "
            "pacing (the stub never more than two control periods ahead of the station), "
            "recorded and read back by the bag analysis: t̄ from the supervisor's start, as "
            "the median (min-max) over the runs that reached the formation; the offline "
            "column is the ideal offline study of the same file. The live graph is the closest "
            "thing to the testbed here: the full drone model (3)-(4) with its attitude loop, "
            "mocap noise (0.2 mm) and real sockets.{}\n").format(
                "/".join(str(len([r for r in live_results if r["scenario"] == n]))
                         for n in names) if len({len([r for r in live_results
                                                      if r["scenario"] == n])
                                                 for n in names}) > 1
                else len([r for r in live_results if r["scenario"] == names[0]]),
                ", ".join(str(s) for s in sorted({int(r["seed"]) for r in live_results})),
                "/".join("{:g}".format(x) for x in rates),
                "" if not errors else " {} run(s) could not be read: {}.".format(
                    len(errors), "; ".join("{} seed {}: {}".format(r["scenario"], r["seed"],
                                                                  r["error"])
                                           for r in errors[:3])))
    return head + note + (
        "\n| scenario | paper t̄ (t̄₁, t̄₂) (s) | offline t̄ (s) | reached | live t̄ (s), median "
        "(min-max) | live t̄₁, t̄₂ (s) | live vs offline | live vs paper | why (> 5 %) | "
        "runs with a collision | min G1-G2 (m) |\n|---|---|---|---|---|---|---|---|---|---|---|\n"
        + "\n".join(rows) + "\n")


def write_reproduction(path: str, figures_dir: Optional[str], runs: int = 1000, seed: int = 0,
                       progress: bool = True, sweep_runs: int = 600, cone_draws: int = 40,
                       live_results: Optional[List[Dict[str, object]]] = None,
                       live_missing: str = "", testbed_path: Optional[str] = None) -> str:
    """Regenerate docs/reproduction.md (and its figures); returns the text.

    ``runs``: disturbed runs per shape at Sigma = 0.1 I_6; ``sweep_runs``: per shape and
    variance of the sweep and per reading; ``cone_draws``: per cone layout of the cones'
    order study; ``live_results``, ``live_missing``: see :func:`live_graph_section`;
    ``testbed_path``: the testbed file of its section (study/testbed.py; the shipped one).
    """
    from airground_formation.core.error_system import STATE_NAMES
    from airground_formation.study.cones import cones_section
    from airground_formation.study.disturbed_doc import disturbed_section
    from airground_formation.study.integral_study import integral_section
    doc_dir = os.path.dirname(os.path.abspath(path))
    if figures_dir:
        os.makedirs(figures_dir, exist_ok=True)
    report = (lambda line: (sys.stderr.write(line + "\n"), sys.stderr.flush())) \
        if progress else None
    setup = make_setup(load_scenario("triangle_top"), "disturbed")
    std = stationary_error_std(setup)
    std_table = "| " + " | ".join(STATE_NAMES) + " |\n|" + "---|" * len(STATE_NAMES) + "\n| " + \
        " | ".join("{:.4f}".format(x) for x in std) + " |"
    disturbed_md, at_paper = disturbed_section(std_table, figures_dir, doc_dir, paper_runs=runs,
                                               sweep_runs=sweep_runs, reading_runs=sweep_runs,
                                               seed=seed, report=report)
    table = reproduction_table(seed, figures_dir, doc_dir, disturbed=at_paper)
    text = (DOC_INTRO + table + disturbed_md
            + DOC_EXPERIMENTS.format(rows=experiment_rows(figures_dir, doc_dir))
            + experiments_testbed_section(testbed_path)
            + integral_section() + cones_section(cone_draws, seed)
            + live_graph_section(live_results, live_missing))
    with open(path, "w", encoding="utf-8") as handle:
        handle.write(text)
    return text
