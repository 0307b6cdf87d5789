"""Link models (DESIGN section 2, step 3): whether i hears j at one refresh.

The link is tested on the current true distance r <= comms.range, then:

- ``disk``: always kept;
- ``lossy``: kept unless a uniform draw falls below p*(r/r_loss)^2 (capped at 1);
- ``sinr``: kept iff sender j transmits in this refresh (ALOHA-like, probability
  ``tx_probability``) and SINR_ij = P_j(r) |h_ij|^2 / (N0 + I_i - Pbar_j) >= threshold, with
  the mean received power Pbar(r) = P_t (c / (4 pi f))^2 max(r, 1 m)^(-n) (n = 2 in free
  space), |h|^2 the fading gain (1, Rayleigh: exponential, or Rician with factor K) and
  I_i the sum of the mean powers of every transmitting drone within the interference
  radius, where Pbar falls to ``interference_cutoff`` times the noise floor. A drone
  receives while it transmits (no half-duplex constraint).

Every draw is counter-based on (stream key, refresh index, receiver, sender): one per link
per refresh, independent of threads. ``weather.link_loss`` drops any link with a further
fixed probability (stream "weather_links").
"""

from __future__ import annotations

import math

import numpy as np

from skyflock.config.schema import Scenario, to_ratio, to_watts
from skyflock.sim.jit import kernel
from skyflock.sim.neighbors import wrap_delta
from skyflock.sim.rngkernel import hash_uniform

LINKS = {"disk": 0, "lossy": 1, "sinr": 2}
DISK, LOSSY, SINR = LINKS["disk"], LINKS["lossy"], LINKS["sinr"]
FADINGS = {"none": 0, "rayleigh": 1, "rician": 2}
RAYLEIGH, RICIAN = FADINGS["rayleigh"], FADINGS["rician"]
LIGHT_SPEED = 299_792_458.0  # m/s


def link_budget(sc: Scenario) -> dict[str, float]:
    """The SINR model's numbers in SI units, and the two radii it implies.

    ``budget_range``: the largest distance (m) at which an isolated pair without fading
    links up (SNR = threshold); ``interference_range``: where the mean received power
    falls to ``interference_cutoff`` times the noise floor.
    """
    c = sc.comms
    tx, noise, threshold = to_watts(c.tx_power), to_watts(c.noise_floor), to_ratio(c.sinr_threshold)
    gain = (LIGHT_SPEED / (4 * math.pi * c.frequency)) ** 2  # free-space gain at 1 m
    n = 2.0 if c.path_loss == "free_space" else c.path_loss_exponent

    def reach(ratio: float) -> float:
        return max(1.0, (tx * gain / (ratio * noise)) ** (1.0 / n))

    return {"tx_w": tx, "noise_w": noise, "threshold": threshold, "gain_1m": gain,
            "exponent": n, "budget_range": reach(threshold),
            "interference_range": reach(c.interference_cutoff)}  # fmt: skip


@kernel(inline="always")
def mean_power(m, r):
    """Mean received power (W) at distance r (m)."""
    return m.tx_w * m.gain_1m * max(r, 1.0) ** (-m.exponent)


@kernel(inline="always")
def transmits(m, refresh, sender):
    return m.tx_probability >= 1.0 or hash_uniform(m.tx_key, refresh, sender, 0) < m.tx_probability


@kernel(inline="always")
def fading_gain(m, refresh, receiver, sender):
    """|h|^2 of one link at one refresh: 1, exponential (Rayleigh) or Rician."""
    if m.fading == RAYLEIGH:
        return -np.log(1.0 - hash_uniform(m.fade_key, refresh, receiver, sender))
    if m.fading == RICIAN:
        u1 = 1.0 - hash_uniform(m.fade_key, refresh, receiver, sender)
        u2 = hash_uniform(m.fade_key2, refresh, receiver, sender)
        radius = np.sqrt(-2.0 * np.log(u1))  # Box-Muller: two standard normals
        x, y = radius * np.cos(2 * np.pi * u2), radius * np.sin(2 * np.pi * u2)
        los = np.sqrt(m.rician_k / (m.rician_k + 1.0))
        spread = np.sqrt(0.5 / (m.rician_k + 1.0))
        return (los + spread * x) ** 2 + (spread * y) ** 2
    return 1.0


@kernel(inline="always")
def interference(m, pos, i, cand, count, refresh):
    """Sum (W) of the mean powers at receiver i of the transmitting candidates in range."""
    total = 0.0
    reach2 = m.interference_range * m.interference_range
    for t in range(count):
        j = cand[t]
        r2 = 0.0
        for a in range(pos.shape[1]):
            r2 += wrap_delta(pos[i, a] - pos[j, a], a, m.period) ** 2
        if r2 <= reach2 and transmits(m, refresh, j):
            total += mean_power(m, np.sqrt(r2))
    return total


@kernel(inline="always")
def link_ok(m, r, refresh, receiver, sender, noise_and_interference):
    """True when a message from ``sender`` reaches ``receiver`` (r: true distance, m).

    The caller has already found r <= comm_range; this adds the link model's losses and
    the weather's extra loss (an independent draw with its own key).
    ``noise_and_interference``: N0 + I_receiver in W (used by ``sinr`` only).
    """
    if m.extra_loss > 0.0 and hash_uniform(m.extra_key, refresh, receiver, sender) < m.extra_loss:
        return False
    if m.link == LOSSY and m.loss_p > 0.0:  # (p = 0 with r/r_loss = inf gives 0*inf = nan)
        drop = min(m.loss_p * (r / m.loss_range) ** 2, 1.0)
        return hash_uniform(m.link_key, refresh, receiver, sender) >= drop
    if m.link == SINR:
        if not transmits(m, refresh, sender):
            return False
        own = mean_power(m, r)
        rest = noise_and_interference - (own if r <= m.interference_range else 0.0)
        return own * fading_gain(m, refresh, receiver, sender) >= m.threshold * rest
    return True
