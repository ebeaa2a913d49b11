"""Friction laws (Eqs. 1, 11-13, 15-17 of the paper, and LuGre) and their registry.

A law is one class on one of the contracts of :mod:`fdlab.friction.base`
(:class:`SetValuedLaw` or :class:`SmoothLaw`), registered below by one line.
"""

from fdlab.errors import FdlabInputError
from fdlab.friction.base import FrictionLaw, Parameter, SetValuedLaw, SmoothLaw
from fdlab.friction.laws import (
    Arctan,
    Coulomb,
    LuGre,
    Stribeck,
    StribeckViscous,
    Switch,
    ViscousStick,
)
from fdlab.friction.tanh import TanhCoulomb

#: Law names as used on the command line and in scene files, in one place.
LAWS: dict[str, type[FrictionLaw]] = {
    cls.name: cls
    for cls in (Coulomb, ViscousStick, Arctan, Switch, Stribeck, StribeckViscous, LuGre,
                TanhCoulomb)
}


def make_law(name: str, **params: float) -> FrictionLaw:
    """Build a friction law by its name (see :data:`LAWS`) from SI parameters.

    Unknown names and parameters give an :class:`~fdlab.errors.FdlabInputError` that
    lists the allowed values.
    """
    try:
        cls = LAWS[name]
    except KeyError:
        raise FdlabInputError(
            f"unknown friction law {name!r}: allowed values are {', '.join(LAWS)}"
        ) from None
    allowed = set(cls.accepted())
    unknown = sorted(set(params) - allowed)
    if unknown:
        raise FdlabInputError(
            f"friction law {name!r} takes no parameter {', '.join(unknown)}: "
            f"allowed parameters are {', '.join(sorted(allowed))}"
        )
    try:
        return cls.from_params(params)
    except TypeError as exc:
        raise FdlabInputError(f"friction law {name!r}: {exc}") from None


__all__ = [
    "LAWS", "Arctan", "Coulomb", "FrictionLaw", "LuGre", "Parameter", "SetValuedLaw",
    "SmoothLaw", "Stribeck", "StribeckViscous", "Switch", "TanhCoulomb", "ViscousStick", "make_law",
]
