"""Normalisations of section 2 of the paper (Eqs. 2 and 10) and the reference velocity."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def reference_velocity(F0: ArrayLike, m: float, w0: float) -> np.ndarray | float:
    """v0 = F0 / (m w0): velocity amplitude of the free mass without friction (section 3.1)."""
    return np.asarray(F0, dtype=float) / (m * w0) if np.ndim(F0) else float(F0) / (m * w0)


def normalised_energy(E_d: ArrayLike, m: float, w0: float, F0: ArrayLike) -> np.ndarray | float:
    """e_d = m w0^2 E_d / F0^2 (Eq. 10)."""
    if isinstance(E_d, float) and isinstance(F0, float):  # the simulator's scalars
        return m * w0**2 * E_d / F0**2
    out = m * w0**2 * np.asarray(E_d, dtype=float) / np.asarray(F0, dtype=float) ** 2
    return out if np.ndim(out) else float(out)


def normalised_friction(F_r: ArrayLike, F0: ArrayLike) -> np.ndarray | float:
    """f_r = F_r / F0 (Eq. 2)."""
    out = np.asarray(F_r, dtype=float) / np.asarray(F0, dtype=float)
    return out if np.ndim(out) else float(out)
