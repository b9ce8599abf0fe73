"""The vehicle's parameters in the paper's diagonal model, eqs. (44)-(46).

Pure numpy. A :class:`VehicleParams` is built from a model file by
:func:`uuv_mujoco.plant.model_file.load_vehicle` (the model file owns the numbers); nothing
here holds a vehicle's values.

=========  =====================  =================  =====================================
symbol     code name              unit               meaning
=========  =====================  =================  =====================================
m_RB       ``m_rb``               kg                 rigid-body mass
J_RB       ``J_rb``               kg m²              rigid-body principal inertia (B)
M_A        ``M_A``                kg                 added mass, diagonal (B)
J_A        ``J_A``                kg m²              added inertia, diagonal (B)
M          ``M`` = m_RB + M_A     kg                 eq. (44), diagonal entries m1..m3
J          ``J`` = J_RB + J_A     kg m²              eq. (44), diagonal entries J1..J3
h1..h6     ``h``                  N s/m, N s²/m²     eq. (45): (linear, quadratic) per axis
g1..g6     ``g``                  N m s, N m s²      eq. (46): (linear, quadratic) per axis
θ1         ``theta1 = h``         as h               eq. (13): h(v) v = Y1(v) θ1
=========  =====================  =================  =====================================
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..vehicle.hydrodynamics import damping

__all__ = ["VehicleParams", "ParameterError", "damping_matrix_diag", "Y1", "damping_force"]


class ParameterError(ValueError):
    """A vehicle parameter violates what the paper's model requires."""


def _vector(name: str, value, n: int) -> np.ndarray:
    arr = np.array(value, dtype=float).reshape(-1)
    if arr.shape != (n,):
        raise ParameterError(f"{name} must have {n} entries, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be finite, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class VehicleParams:
    """Diagonal rigid-body, added-mass and damping parameters of one vehicle.

    Validation (``__post_init__``): the rigid mass and inertia are positive, added mass and
    inertia are non-negative, every damping coefficient is non-negative. A zero coefficient is
    allowed: the published BlueROV2 Heavy set has zero linear terms on three axes, and the
    energy identity of (5) is checked with all damping zero.
    """

    name: str
    m_rb: float
    J_rb: np.ndarray
    M_A: np.ndarray
    J_A: np.ndarray
    h: np.ndarray
    g: np.ndarray

    def __post_init__(self):
        m_rb = float(self.m_rb)
        if not np.isfinite(m_rb) or m_rb <= 0.0:
            raise ParameterError(f"vehicle {self.name!r}: rigid mass must be positive, got {m_rb}")
        object.__setattr__(self, "m_rb", m_rb)
        fields = {"J_rb": 3, "M_A": 3, "J_A": 3, "h": 6, "g": 6}
        for name, n in fields.items():
            object.__setattr__(self, name, _vector(f"vehicle {self.name!r}: {name}", getattr(self, name), n))
        if np.any(self.J_rb <= 0.0):
            raise ParameterError(
                f"vehicle {self.name!r}: rigid inertia J_rb must be positive, got {self.J_rb.tolist()}"
            )
        for name in ("M_A", "J_A"):
            if np.any(getattr(self, name) < 0.0):
                raise ParameterError(
                    f"vehicle {self.name!r}: added {name} must be non-negative, got {getattr(self, name).tolist()}"
                )
        for name in ("h", "g"):
            coef = getattr(self, name)
            bad = [f"{name}{i + 1} = {c}" for i, c in enumerate(coef) if c < 0.0]
            if bad:
                raise ParameterError(
                    f"vehicle {self.name!r}: damping coefficients must be non-negative, got {', '.join(bad)}"
                )

    @property
    def M(self) -> np.ndarray:
        """Diagonal of M in (44): rigid plus added mass (kg)."""
        return self.m_rb + self.M_A

    @property
    def J(self) -> np.ndarray:
        """Diagonal of J in (44): rigid plus added inertia (kg m²)."""
        return self.J_rb + self.J_A

    @property
    def theta1(self) -> np.ndarray:
        """θ1 of (13): the translational damping coefficients h1..h6."""
        return self.h

    def replace(self, **changes) -> VehicleParams:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)


def damping_matrix_diag(coef: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Diagonal of h(v) in (45) or g(ω) in (46): (c1 + c2|x1|, c3 + c4|x2|, c5 + c6|x3|)."""
    return coef[0::2] + coef[1::2] * np.abs(x)


def damping_force(coef: np.ndarray, x: np.ndarray) -> np.ndarray:
    """h(v) v or g(ω) ω of (45)-(46), the damping force or torque (body frame):
    :func:`uuv_mujoco.vehicle.hydrodynamics.damping`."""
    return np.array(damping(np.asarray(coef, dtype=float), float(x[0]), float(x[1]), float(x[2])))


def Y1(v: np.ndarray) -> np.ndarray:
    """Regression matrix of (13): h(v) v = Y1(v) θ1, shape (3, 6)."""
    out = np.zeros((3, 6))
    for i in range(3):
        out[i, 2 * i] = v[i]
        out[i, 2 * i + 1] = abs(v[i]) * v[i]
    return out
