"""Gain and LMI-weight files: the configs of Sections 4 and 5, and gain files.

Two YAML forms share the model keys ``dt``, ``R``, ``g``, ``drone_measurement``
(and ``alpha``):

* a *gains config* (``config/gains_simulation.yaml``,
  ``config/gains_experiment.yaml``) adds the LMI weights ``Q_e``, ``Q_u``, the
  ``published`` gains of the paper and optional ``synthesis`` options;
* a *gains file*, written by ``gains --out`` and loaded by the controller
  nodes, adds ``K_A``, ``K_1``, ``K_2``, optionally ``K_I`` (the drone's integral gain,
  written by ``gains --integral``; a file without it means K_I = 0, the paper's law) and
  an informative ``report``.

:func:`load_controller_gains` accepts both (a config gives its published gains).
"""

from dataclasses import dataclass, field
from typing import Any, Dict, Mapping, Optional

import numpy as np
import yaml

from airground_formation.core import error_system as es
from airground_formation.errors import ConfigError
from airground_formation.validation import (check_keys, finite_float, finite_matrix,
                                            load_yaml_mapping, weight_matrix)

#: The drone measurements: (16a), and (35) as corrected in design.md.
DRONE_MEASUREMENTS = ("z_A", "z_A_prime")

_MODEL_REQUIRED = ("dt", "R", "g", "drone_measurement")
_MODEL_OPTIONAL = ("alpha",)
_GAIN_KEYS = ("K_A", "K_1", "K_2")
_INTEGRAL_KEY = "K_I"


@dataclass(frozen=True)
class FormationModel:
    """The discrete error system (14) and its measurements (16), (35)."""

    dt: float
    r: float
    g: float
    drone_measurement: str = "z_A"
    alpha: Optional[float] = None

    def __post_init__(self) -> None:
        if self.drone_measurement not in DRONE_MEASUREMENTS:
            raise ConfigError("drone_measurement", "must be one of {}, got {!r}".format(
                ", ".join(DRONE_MEASUREMENTS), self.drone_measurement))
        if self.drone_measurement == "z_A_prime" and self.alpha is None:
            raise ConfigError("alpha", "missing (drone_measurement z_A_prime needs alpha)")

    def discrete_system(self, integral: bool = False):
        """(A_d, B_d) of (14); with ``integral``, of the system augmented with the drone's
        integrals (:func:`airground_formation.core.error_system.continuous_error_system_integral`)."""
        if integral:
            return es.discretize_euler(*es.continuous_error_system_integral(self.g), self.dt)
        return es.discretize_euler(*es.continuous_error_system(self.g), self.dt)

    def drone_measurement_matrix(self, integral: bool = False) -> np.ndarray:
        """C_A of (16a) or C'_A of (35); with ``integral``, [[C_A, 0], [0, C_I]]."""
        if self.drone_measurement == "z_A":
            c_a = es.measurement_drone()
        else:
            c_a = es.measurement_drone_pd(float(self.alpha))
        return es.measurement_drone_integral(c_a) if integral else c_a

    def measurement_matrix(self, integral: bool = False) -> np.ndarray:
        """C of (25): the stacked measurement matrices (of the augmented state with
        ``integral``)."""
        return es.stacked_measurement_n(self.drone_measurement_matrix(integral))

    @property
    def drone_gain_shape(self):
        return (2, self.drone_measurement_matrix().shape[0])

    def as_dict(self) -> Dict[str, Any]:
        out = {"dt": self.dt, "R": self.r, "g": self.g,
               "drone_measurement": self.drone_measurement}  # type: Dict[str, Any]
        if self.alpha is not None:
            out["alpha"] = self.alpha
        return out


@dataclass(frozen=True)
class ControllerGains:
    """K = diag(K_A, K_1, K_2) of (24) with the model it was made for, and the drone's
    integral gain K_I (2x2; None: K_I = 0, the paper's law): u_A = K_A z_A + K_I z_I."""

    model: FormationModel
    k_a: np.ndarray
    k_1: np.ndarray
    k_2: np.ndarray
    source: str = ""
    k_i: Optional[np.ndarray] = None

    @property
    def has_integral(self) -> bool:
        """Whether the drone's law has integral action (a non-zero K_I)."""
        return self.k_i is not None and bool(np.any(np.asarray(self.k_i) != 0.0))

    @property
    def integral_gain(self) -> np.ndarray:
        """K_I, zero when the gains have none."""
        return np.zeros((2, es.N_INTEGRAL)) if self.k_i is None else np.asarray(self.k_i)

    def stacked(self) -> np.ndarray:
        """K of (25); with integral action, diag([K_A, K_I], K_1, K_2) for the augmented
        measurement :meth:`FormationModel.measurement_matrix` (integral=True)."""
        if self.has_integral:
            return es.block_diag_gain(np.hstack([self.k_a, self.integral_gain]), self.k_1,
                                      self.k_2)
        return es.block_diag_gain(self.k_a, self.k_1, self.k_2)


@dataclass(frozen=True)
class SynthesisOptions:
    """Options of the gain-selection rule (see :mod:`airground_formation.synthesis.lmi`)."""

    cost_tolerance: float = 1e-5
    decay_margin: float = 1e-3
    decay_tolerance: float = 1e-4
    solver: str = "CLARABEL"


@dataclass(frozen=True)
class GainsConfig:
    """A gains config: model, LMI weights Q_e (8x8), Q_u (6x6), published gains."""

    model: FormationModel
    q_e: np.ndarray
    q_u: np.ndarray
    published: Optional[ControllerGains] = None
    synthesis: SynthesisOptions = field(default_factory=SynthesisOptions)
    source: Optional[str] = None


def _parse_model(data: Mapping[str, Any], source: Optional[str]) -> FormationModel:
    dt = finite_float(data["dt"], "dt", source, positive=True)
    r = finite_float(data["R"], "R", source, positive=True)
    g = finite_float(data["g"], "g", source, positive=True)
    alpha = None
    if "alpha" in data:
        alpha = finite_float(data["alpha"], "alpha", source, positive=True)
    try:
        return FormationModel(dt=dt, r=r, g=g, drone_measurement=data["drone_measurement"],
                              alpha=alpha)
    except ConfigError as exc:
        raise ConfigError(exc.key, exc.message, source) from None


def _parse_gains(data: Mapping[str, Any], model: FormationModel, prefix: str,
                 source: Optional[str], origin: str) -> ControllerGains:
    rows, cols = model.drone_gain_shape
    k_i = None
    if data.get(_INTEGRAL_KEY) is not None:
        k_i = finite_matrix(data[_INTEGRAL_KEY], 2, es.N_INTEGRAL, prefix + _INTEGRAL_KEY,
                            source)
    return ControllerGains(
        model=model,
        k_a=finite_matrix(data["K_A"], rows, cols, prefix + "K_A", source),
        k_1=finite_matrix(data["K_1"], 2, 2, prefix + "K_1", source),
        k_2=finite_matrix(data["K_2"], 2, 2, prefix + "K_2", source),
        source=origin, k_i=k_i)


def _bounded(mapping: Mapping[str, Any], key: str, default: float, low: float, high: float,
             source: Optional[str]) -> float:
    value = finite_float(mapping.get(key, default), "synthesis." + key, source)
    if not low <= value <= high:
        raise ConfigError("synthesis." + key, "must be in [{:g}, {:g}], got {!r}".format(
            low, high, value), source)
    return value


def parse_gains_config(data: Mapping[str, Any], source: Optional[str] = None) -> GainsConfig:
    """Validate a gains-config mapping; errors name the key."""
    check_keys(data, _MODEL_REQUIRED + ("Q_e", "Q_u"),
               _MODEL_OPTIONAL + ("published", "synthesis"), source=source)
    model = _parse_model(data, source)
    q_e = weight_matrix(data["Q_e"], es.N_STATES, "Q_e", source)
    if not np.any(q_e):
        raise ConfigError("Q_e", "must not be zero (the cost (18) would not depend on e)", source)
    q_u = weight_matrix(data["Q_u"], es.N_INPUTS, "Q_u", source, definite=True)
    published = None
    if data.get("published") is not None:
        check_keys(data["published"], _GAIN_KEYS, prefix="published.", source=source)
        published = _parse_gains(data["published"], model, "published.", source, "published")
    options = SynthesisOptions()
    if data.get("synthesis") is not None:
        syn = data["synthesis"]
        check_keys(syn, (), ("cost_tolerance", "decay_margin", "decay_tolerance", "solver"),
                   prefix="synthesis.", source=source)
        solver = syn.get("solver", options.solver)
        if solver not in ("CLARABEL", "SCS"):
            raise ConfigError("synthesis.solver", "must be CLARABEL or SCS, got {!r}".format(
                solver), source)
        options = SynthesisOptions(
            cost_tolerance=_bounded(syn, "cost_tolerance", options.cost_tolerance, 1e-9, 0.1,
                                    source),
            decay_margin=_bounded(syn, "decay_margin", options.decay_margin, 0.0, 0.1, source),
            decay_tolerance=_bounded(syn, "decay_tolerance", options.decay_tolerance, 1e-9, 0.1,
                                     source),
            solver=solver)
    return GainsConfig(model=model, q_e=q_e, q_u=q_u, published=published,
                       synthesis=options, source=source)


def load_gains_config(path: str) -> GainsConfig:
    """Load and validate a gains config file."""
    return parse_gains_config(load_yaml_mapping(path), source=path)


def parse_controller_gains(data: Mapping[str, Any], source: Optional[str] = None) -> ControllerGains:
    """Gains from a gains file (top-level K_A, K_1, K_2) or a gains config (its published gains)."""
    if "K_A" not in data and "Q_e" in data:
        config = parse_gains_config(data, source)
        if config.published is None:
            raise ConfigError("published", "missing: this gains config holds no gains; "
                              "write a gains file with 'gains --out'", source)
        return config.published
    check_keys(data, _MODEL_REQUIRED + _GAIN_KEYS, _MODEL_OPTIONAL + (_INTEGRAL_KEY, "report"),
               source=source)
    model = _parse_model(data, source)
    return _parse_gains(data, model, "", source, "file")


#: Default weight w of the integrals in Q_eI (units of Q_e per (m s)^2).
DEFAULT_INTEGRAL_WEIGHT = 100.0


def integral_weights(q_e: np.ndarray, weight: float) -> np.ndarray:
    """Q_e of (18) for the augmented state: blkdiag(Q_e, weight I_2) (the integrals' weight)."""
    if not (np.isfinite(weight) and weight >= 0.0):
        raise ConfigError("integral_weight", "must be finite and >= 0, got {!r}".format(weight))
    out = np.zeros((es.N_STATES_INTEGRAL, es.N_STATES_INTEGRAL))
    out[: es.N_STATES, : es.N_STATES] = q_e
    out[es.N_STATES:, es.N_STATES:] = weight * np.eye(es.N_INTEGRAL)
    return out


def load_controller_gains(path: str) -> ControllerGains:
    """Load the gains a controller uses, from a gains file or a gains config."""
    return parse_controller_gains(load_yaml_mapping(path), source=path)


def _rows(matrix: np.ndarray):
    return [[float(x) for x in row] for row in np.asarray(matrix)]


def gains_file_text(gains: ControllerGains, report: Optional[Mapping[str, Any]] = None) -> str:
    """The YAML text of a gains file, as ``gains --out`` writes it."""
    data = gains.model.as_dict()
    data.update({"K_A": _rows(gains.k_a), "K_1": _rows(gains.k_1), "K_2": _rows(gains.k_2)})
    if gains.has_integral:
        data[_INTEGRAL_KEY] = _rows(gains.integral_gain)
    if report:
        data["report"] = dict(report)
    header = ("# airground_formation gains file: K = diag(K_A, K_1, K_2) of (24),\n"
              "# u_A = K_A z_A, u_1 = K_1 z_1, u_2 = K_2 z_2. Load it with 'simulate --gains'.\n")
    if gains.has_integral:
        header += ("# Integral action: u_A = K_A z_A + K_I z_I, z_I the discrete integrals of the\n"
                   "# drone's errors (docs/reproduction.md, 'Integral action').\n")
    return header + yaml.safe_dump(data, sort_keys=False, default_flow_style=None)
