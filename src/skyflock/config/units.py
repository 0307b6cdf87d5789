"""Quantities written with their unit in a scenario ('20 dBm', '10 dB'), read in SI."""

from __future__ import annotations

import math
from typing import Any

POWER_UNITS = {"W": 1.0, "mW": 1e-3, "uW": 1e-6}


def _split_unit(value: Any, example: str) -> tuple[float, str]:
    """('20 dBm') -> (20.0, 'dBm'); a bare number or junk is an error naming an example."""
    parts = value.split() if isinstance(value, str) else []
    try:
        number = float(parts[0])
        if len(parts) != 2 or not math.isfinite(number):
            raise ValueError
    except (ValueError, IndexError):
        raise ValueError(f"a number and its unit as a string, e.g. '{example}'") from None
    return number, parts[1]


# Beyond +-300 dB a power or ratio over- or underflows the link budget's products
# (a noise floor of -4000 dBm was 0 W, a division by zero); no radio comes near these ends.
DB_RANGE = 300.0


def to_watts(value: Any) -> float:
    """A power string ('20 dBm', '100 mW', '0.1 W') in W, from -300 to 300 dBm."""
    number, unit = _split_unit(value, "20 dBm")
    if unit == "dBm":
        _within_db(number, "dBm")
        return 1e-3 * 10 ** (number / 10)
    if unit not in POWER_UNITS or number <= 0:
        raise ValueError("a positive power in W, mW or uW, or any power in dBm, e.g. '20 dBm'")
    _within_db(10 * math.log10(number * POWER_UNITS[unit] / 1e-3), "dBm")
    return number * POWER_UNITS[unit]


def to_ratio(value: Any) -> float:
    """A power ratio string ('10 dB' or '10 x') as a linear ratio, from -300 to 300 dB."""
    number, unit = _split_unit(value, "10 dB")
    if unit == "dB":
        _within_db(number, "dB")
        return 10 ** (number / 10)
    if unit != "x" or number <= 0:
        raise ValueError("a ratio in dB, or a positive linear ratio marked 'x', e.g. '10 dB'")
    _within_db(10 * math.log10(number), "dB")
    return number


def _within_db(level: float, unit: str) -> None:
    if abs(level) > DB_RANGE:
        raise ValueError(f"a level from -{DB_RANGE:g} to {DB_RANGE:g} {unit} (got {level:.6g} "
                         f"{unit})")  # fmt: skip
