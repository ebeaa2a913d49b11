"""Engineering-unit labels met in SigLab records and their factors to SI.

fdlab stores force in N, acceleration in m/s^2, velocity in m/s and displacement in m
(g = 9.80665 m/s^2). The table holds every unit label met in SigLab records, with the
micro sign written either as ``u``, as U+00B5 (MICRO SIGN, what Windows keyboards type)
or as U+03BC (GREEK SMALL LETTER MU), and the square as ``^2``, ``2`` or U+00B2.
``Volts``/``V`` is the label of a channel recorded with EU off.
"""

from __future__ import annotations

G_STANDARD = 9.80665  # m/s^2, standard gravity (CGPM 1901, exact)
INCH = 0.0254  # m, international inch (exact)
POUND_FORCE = 0.45359237 * G_STANDARD  # N, avoirdupois pound times standard gravity (exact)
KIP = 1000.0 * POUND_FORCE  # N, kilopound-force (exact)

#: SI unit stored by fdlab for each physical quantity.
SI_UNIT: dict[str, str] = {
    "force": "N",
    "acceleration": "m/s^2",
    "velocity": "m/s",
    "displacement": "m",
    "voltage": "V",
}

#: unit label -> (quantity, factor to the SI unit of that quantity)
UNITS: dict[str, tuple[str, float]] = {
    "N": ("force", 1.0),
    "kN": ("force", 1e3),
    "lbf": ("force", POUND_FORCE),
    "kip": ("force", KIP),
    "m/s^2": ("acceleration", 1.0),
    "m/s2": ("acceleration", 1.0),
    "m/s\u00b2": ("acceleration", 1.0),
    "g": ("acceleration", G_STANDARD),
    "Gs": ("acceleration", G_STANDARD),
    "m/s": ("velocity", 1.0),
    "mm/s": ("velocity", 1e-3),
    "um/s": ("velocity", 1e-6),
    "\u00b5m/s": ("velocity", 1e-6),
    "\u03bcm/s": ("velocity", 1e-6),
    "in/s": ("velocity", INCH),
    "m": ("displacement", 1.0),
    "mm": ("displacement", 1e-3),
    "um": ("displacement", 1e-6),
    "\u00b5m": ("displacement", 1e-6),
    "\u03bcm": ("displacement", 1e-6),
    "in": ("displacement", INCH),
    "Volts": ("voltage", 1.0),
    "V": ("voltage", 1.0),
}

#: the physical quantities a channel role can have
ROLES: tuple[str, ...] = ("force", "acceleration", "velocity", "displacement")


def lookup_unit(label: str) -> tuple[str, float] | None:
    """Return ``(quantity, factor_to_SI)`` for a unit label, or None when it is unknown.

    Surrounding blanks are ignored; the comparison is otherwise exact (``g`` is
    acceleration, ``G`` is not a unit fdlab knows).
    """
    return UNITS.get(label.strip())


def known_units() -> str:
    """The accepted unit labels, for error messages."""
    return ", ".join(UNITS)
