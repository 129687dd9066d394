"""The project's units: SI base-unit exponents of every unit an FMU variable may carry.

Written into each modelDescription.xml as FMI 2.0 ``UnitDefinitions`` (``BaseUnit`` attributes),
so an importing tool can check and convert units. Unit names follow docs/conventions.md
("N.m", "kg.m2", "rad/s2" ...).
"""

UNITS: dict[str, dict[str, int]] = {
    "1": {}, "m": {"m": 1}, "rad": {"rad": 1}, "s": {"s": 1}, "kg": {"kg": 1},
    "m/s": {"m": 1, "s": -1}, "rad/s": {"rad": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2}, "rad/s2": {"rad": 1, "s": -2},
    "1/s": {"s": -1}, "1/s2": {"s": -2},
    "N": {"kg": 1, "m": 1, "s": -2}, "N.m": {"kg": 1, "m": 2, "s": -2},
    "J": {"kg": 1, "m": 2, "s": -2}, "kg.m2": {"kg": 1, "m": 2},
    "kg.m/s": {"kg": 1, "m": 1, "s": -1}, "kg.m2/s": {"kg": 1, "m": 2, "s": -1},
}
