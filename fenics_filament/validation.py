"""Checks of single scene values: each returns the value or raises SceneError naming the key.

Shared by the scene parser (`fenics_filament.scene`) and the potential
parameters (`fenics_filament.potentials.parameters`).
"""

import math
from typing import Any

from fenics_filament.errors import SceneError


def number(value: Any, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise SceneError(key, f"must be a number (got {value!r})")
    value = float(value)
    if not math.isfinite(value):
        raise SceneError(key, f"must be finite (got {value!r})")
    return value


def integer(value: Any, key: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise SceneError(key, f"must be an integer (got {value!r})")
    return value


def positive(value: Any, key: str) -> float:
    value = number(value, key)
    if value <= 0:
        raise SceneError(key, f"must be > 0 (got {value!r})")
    return value


def non_negative(value: Any, key: str) -> float:
    value = number(value, key)
    if value < 0:
        raise SceneError(key, f"must be >= 0 (got {value!r})")
    return value


def positive_integer(value: Any, key: str) -> int:
    value = integer(value, key)
    if value < 1:
        raise SceneError(key, f"must be >= 1 (got {value!r})")
    return value


def non_negative_integer(value: Any, key: str) -> int:
    value = integer(value, key)
    if value < 0:
        raise SceneError(key, f"must be >= 0 (got {value!r})")
    return value


def pair(value: Any, key: str, convert=None) -> tuple:
    """Two values [x, y]; each passed through ``convert(v, key[i])`` when given."""
    if isinstance(value, str | bytes) or not hasattr(value, "__len__") or len(value) != 2:
        raise SceneError(key, f"must be a list of two values [x, y] (got {value!r})")
    if convert is None:
        return (value[0], value[1])
    return (convert(value[0], f"{key}[0]"), convert(value[1], f"{key}[1]"))


def vector2(value: Any, key: str) -> tuple[float, float]:
    """Two finite numbers [x, y]."""
    return pair(value, key, number)


def boolean(value: Any, key: str) -> bool:
    if not isinstance(value, bool):
        raise SceneError(key, f"must be true or false (got {value!r})")
    return value


def name(value: Any, key: str) -> str:
    """A non-empty string (a name that a later step looks up, e.g. ``time.scheme``)."""
    if not isinstance(value, str) or not value:
        raise SceneError(key, f"must be a name (a non-empty string; got {value!r})")
    return value


def choice(value: Any, key: str, choices: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in choices:
        raise SceneError(key, f"must be one of {', '.join(choices)} (got {value!r})")
    return value


def sign(value: Any, key: str) -> int:
    """1 or −1 (an integer, not a bool)."""
    if isinstance(value, bool) or value not in (1, -1):
        raise SceneError(key, f"must be 1 or -1 (got {value!r})")
    return int(value)


def table(value: Any, key: str) -> dict:
    if not isinstance(value, dict):
        raise SceneError(key, f"must be a table (got {value!r})")
    return value
