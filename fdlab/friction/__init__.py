"""Friction laws (Eqs. 1, 11-13, 15-17 of the paper, and LuGre)."""

from fdlab.friction.laws import (
    LAWS,
    Arctan,
    Coulomb,
    FrictionLaw,
    LuGre,
    Stribeck,
    StribeckViscous,
    Switch,
    ViscousStick,
    make_law,
)

__all__ = [
    "LAWS", "Arctan", "Coulomb", "FrictionLaw", "LuGre", "Stribeck", "StribeckViscous",
    "Switch", "ViscousStick", "make_law",
]
