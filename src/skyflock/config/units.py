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


def to_watts(value: Any) -> float:
    """A power string ('20 dBm', '100 mW', '0.1 W') in W."""
    number, unit = _split_unit(value, "20 dBm")
    if unit == "dBm":
        return 1e-3 * 10 ** (number / 10)
    if unit not in POWER_UNITS or number <= 0:
        raise ValueError("a positive power in W, mW or uW, or any power in dBm, e.g. '20 dBm'")
    return number * POWER_UNITS[unit]


def to_ratio(value: Any) -> float:
    """A power ratio string ('10 dB' or '10 x') as a linear ratio."""
    number, unit = _split_unit(value, "10 dB")
    if unit == "dB":
        return 10 ** (number / 10)
    if unit != "x" or number <= 0:
        raise ValueError("a ratio in dB, or a positive linear ratio marked 'x', e.g. '10 dB'")
    return number
