"""The SI unit of every case key, for messages: a range error names the unit and says that case files are
SI, and a value that looks like a slip of unit (MPa given as Pa, mm as m, mm/s as m/s) gets a hint.

Units go by the key's last name (``bonds.tensile_strength`` -> Pa); a key not listed has none to state.
"""

from __future__ import annotations

SI_NOTE = "case files are SI: m, Pa, m/s, kg/m^3, s"

_BY_NAME = {
    # lengths, m
    **dict.fromkeys(
        (
            "diameter",
            "height",
            "length",
            "width",
            "gap",
            "radius",
            "d_min",
            "sieve_sizes",
            "x",
            "y",
            "z",
            "max_displacement",
            "notch_depth",
            "notch_width",
            "grip_depth",
            "bearing_zone",
            "itz_diameter",
            "sphere_radius",
            "pitch",
            "x_first",
            "x_start",
            "x_end",
            "y_min",
            "y_max",
            "z_min",
            "z_max",
            "span",
            "cover",
        ),
        "m",
    ),
    # stresses and moduli, Pa
    **dict.fromkeys(
        (
            "young_modulus",
            "tensile_strength",
            "compressive_strength",
            "cohesion",
            "yield_strength",
            "confining_pressure",
            "shear_yield",
            "stress",
        ),
        "Pa",
    ),
    # speeds, m/s
    **dict.fromkeys(("platen_velocity", "roller_velocity", "grip_velocity", "cmod_rate", "velocity"), "m/s"),
    "stress_rate": "Pa/s",
    "density": "kg/m^3",
    "friction_angle": "deg",
    "hold_time": "s",
    "history_interval": "s",
    "fracture_energy": "J/m^2",
}

# per unit: (the factor a common slip is off by, the slip in words)
_SLIPS = {"m": (1e-3, "mm given as m"), "Pa": (1e6, "MPa given as Pa"), "m/s": (1e-3, "mm/s given as m/s")}


def unit_of(key: str) -> str | None:
    """The SI unit of a dotted case key (``loading.platen_velocity`` -> m/s), None where it has none."""
    name = key.rsplit(".", 1)[-1].split("[", 1)[0]
    return _BY_NAME.get(name)


def range_hint(key: str, value: object, low: float | None, high: float | None) -> str:
    """For a range error: ' (m; case files are SI ...)', and where the value fits the range once converted
    from the usual slip, '; 40 m is outside, 40 mm would be 0.04 m'."""
    unit = unit_of(key)
    if unit is None:
        return ""
    hint = f" ({unit}; {SI_NOTE})"
    if unit in _SLIPS and isinstance(value, (int, float)) and not isinstance(value, bool):
        factor, words = _SLIPS[unit]
        fixed = value * factor
        if (low is None or fixed > low) and (high is None or fixed <= high):
            hint += f"; if it was {words}, write {fixed:g}"
    return hint


def slip_warning(key: str, value: float) -> str | None:
    """A warning for a stress or modulus below 1 kPa (a value in MPa written as Pa), None otherwise."""
    if unit_of(key) != "Pa" or not isinstance(value, (int, float)) or not 0.0 < value < 1e3:
        return None
    return f"{key} = {value:g} Pa is below 1 kPa: if it was MPa given as Pa, write {value * 1e6:g} ({SI_NOTE})"
