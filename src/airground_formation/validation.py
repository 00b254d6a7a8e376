"""Small validators for configuration mappings loaded from YAML.

Each raises :class:`~airground_formation.errors.ConfigError` naming the key
(a dotted path) and, when given, the file.
"""

import math
from typing import Any, Iterable, Mapping, Optional

import numpy as np
import yaml

from airground_formation.errors import ConfigError


def load_yaml_mapping(path: str) -> Mapping[str, Any]:
    """Read a YAML file whose top level must be a mapping."""
    try:
        with open(path, "r", encoding="utf-8") as handle:
            data = yaml.safe_load(handle)
    except FileNotFoundError:
        raise ConfigError("<file>", "no such file", source=path) from None
    except yaml.YAMLError as exc:
        raise ConfigError("<file>", "not valid YAML: {}".format(exc), source=path) from None
    except UnicodeDecodeError as exc:
        raise ConfigError("<file>", "not UTF-8 text: {}".format(exc), source=path) from None
    except IsADirectoryError:
        raise ConfigError("<file>", "is a directory", source=path) from None
    if not isinstance(data, Mapping):
        raise ConfigError("<top level>", "must be a mapping, got {}".format(type(data).__name__),
                          source=path)
    return data


def check_keys(mapping: Any, required: Iterable[str], optional: Iterable[str] = (),
               prefix: str = "", source: Optional[str] = None) -> None:
    """Check that ``mapping`` is a mapping with the required keys and no unknown ones."""
    where = prefix.rstrip(".") or "<top level>"
    if not isinstance(mapping, Mapping):
        raise ConfigError(where, "must be a mapping, got {}".format(type(mapping).__name__), source)
    required = list(required)
    allowed = set(required) | set(optional)
    for key in mapping:
        if key not in allowed:
            raise ConfigError(prefix + str(key), "unknown key (allowed: {})".format(
                ", ".join(sorted(allowed))), source)
    for key in required:
        if key not in mapping:
            raise ConfigError(prefix + key, "missing", source)


def finite_float(value: Any, key: str, source: Optional[str] = None, positive: bool = False,
                 nonnegative: bool = False) -> float:
    """A finite float (bools are refused), optionally > 0 or >= 0.

    Strings such as ``"2e4"``, which YAML 1.1 (PyYAML) leaves unparsed but YAML
    1.2 reads as numbers, are accepted.
    """
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            raise ConfigError(key, "must be a number, got {!r}".format(value), source) from None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(key, "must be a number, got {!r}".format(value), source)
    try:
        value = float(value)
    except OverflowError:
        raise ConfigError(key, "is too large", source) from None
    if not math.isfinite(value):
        raise ConfigError(key, "must be finite, got {!r}".format(value), source)
    if positive and not value > 0.0:
        raise ConfigError(key, "must be positive, got {!r}".format(value), source)
    if nonnegative and value < 0.0:
        raise ConfigError(key, "must be >= 0, got {!r}".format(value), source)
    return value


def finite_vector(value: Any, length: int, key: str, source: Optional[str] = None) -> np.ndarray:
    """A list of ``length`` finite numbers."""
    if not isinstance(value, (list, tuple)):
        raise ConfigError(key, "must be a list of {} numbers, got {!r}".format(length, value), source)
    if len(value) != length:
        raise ConfigError(key, "must have {} entries, got {}".format(length, len(value)), source)
    return np.array([finite_float(v, "{}[{}]".format(key, i), source) for i, v in enumerate(value)])


def finite_matrix(value: Any, rows: int, cols: int, key: str,
                  source: Optional[str] = None) -> np.ndarray:
    """A ``rows`` x ``cols`` nested list of finite numbers."""
    if not isinstance(value, (list, tuple)) or len(value) != rows:
        raise ConfigError(key, "must be a {}x{} matrix (a list of {} rows), got {!r}".format(
            rows, cols, rows, value), source)
    return np.vstack([finite_vector(row, cols, "{}[{}]".format(key, i), source)
                      for i, row in enumerate(value)])


def weight_matrix(value: Any, size: int, key: str, source: Optional[str] = None,
                  definite: bool = False) -> np.ndarray:
    """A symmetric positive semidefinite (or definite) weight, full or ``{diag: [...]}``."""
    if isinstance(value, Mapping):
        check_keys(value, ["diag"], prefix=key + ".", source=source)
        mat = np.diag(finite_vector(value["diag"], size, key + ".diag", source))
    else:
        mat = finite_matrix(value, size, size, key, source)
    if not np.allclose(mat, mat.T, rtol=1e-9, atol=1e-12):
        raise ConfigError(key, "must be symmetric", source)
    eig_min = float(np.linalg.eigvalsh(mat).min())
    scale = max(1.0, float(np.abs(mat).max()))
    if definite and not eig_min > 1e-12 * scale:
        raise ConfigError(key, "must be positive definite (smallest eigenvalue {:.3g})".format(
            eig_min), source)
    if eig_min < -1e-12 * scale:
        raise ConfigError(key, "must be positive semidefinite (smallest eigenvalue {:.3g})".format(
            eig_min), source)
    return mat


def port_number(value: Any, key: str, source: Optional[str] = None, allow_zero: bool = False
                ) -> int:
    """A TCP/UDP port, 1..65535 (0 too with ``allow_zero``: the system picks one)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(key, "must be a port number, got {!r}".format(value), source)
    if not (0 if allow_zero else 1) <= value <= 65535:
        raise ConfigError(key, "must be a port in 1..65535, got {}".format(value), source)
    return value


def nonnegative_int(value: Any, key: str, source: Optional[str] = None) -> int:
    """An integer >= 0 (a button or axis index)."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ConfigError(key, "must be an integer >= 0, got {!r}".format(value), source)
    return value


def peer_address(value: Any, key: str, default_host: str, source: Optional[str] = None
                 ) -> tuple:
    """``"host:port"`` (or ``":port"`` for ``default_host``) as (host, port), port 1..65535."""
    text = str(value)
    host, sep, port = text.rpartition(":")
    if not sep:
        raise ConfigError(key, "expected host:port, got {!r}".format(text), source)
    try:
        number = int(port)
    except ValueError:
        raise ConfigError(key, "expected host:port, got {!r}".format(text), source) from None
    return host or default_host, port_number(number, key, source)
