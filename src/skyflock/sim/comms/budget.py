"""Link budget: whether one link works, by distance, loss model and SINR (DESIGN section 2,
step 3).

The link is tested on the current true distance r <= comms.range, then:

- ``disk``: always kept;
- ``lossy``: kept unless a uniform draw falls below p*(r/r_loss)^2 (capped at 1);
- ``sinr``: kept iff SINR_ij = Pbar_j(r) |h_ij|^2 / (N0 + I_i(s_j) - Pbar_j) >= threshold,
  with the mean received power Pbar(r) = P_t (c / (4 pi f))^2 max(r, 1 m)^(-n) (n = 2 in
  free space), |h|^2 the fading gain (1, Rayleigh: exponential, or Rician with factor K) and
  I_i(s) the sum of the mean powers at i of every drone transmitting in slot s within the
  interference radius, where Pbar falls to ``interference_cutoff`` times the noise floor
  (who transmits in which slot: ``comms.medium``).

``weather.link_loss`` drops any link with a further fixed probability (stream
"weather_links"). Every draw is counter-based on (stream key, refresh index, receiver,
sender): one per link per refresh, independent of threads.
"""

from __future__ import annotations

import math

import numpy as np

from skyflock.config.schema import Scenario
from skyflock.config.units import to_ratio, to_watts
from skyflock.geometry.jit import kernel
from skyflock.geometry.rngkernel import hash_uniform

LINKS = {"disk": 0, "lossy": 1, "sinr": 2}
DISK, LOSSY, SINR = LINKS["disk"], LINKS["lossy"], LINKS["sinr"]
FADINGS = {"none": 0, "rayleigh": 1, "rician": 2}
RAYLEIGH, RICIAN = FADINGS["rayleigh"], FADINGS["rician"]
LIGHT_SPEED = 299_792_458.0  # m/s


def link_budget(sc: Scenario) -> dict[str, float]:
    """The SINR model's numbers in SI units, and the radii they imply.

    ``budget_range``: the largest distance (m) at which an isolated pair without fading
    links up (SNR = threshold); ``interference_range``: where the mean received power
    falls to ``interference_cutoff`` times the noise floor; ``carrier_sense_range``: where
    it falls to the carrier-sense threshold.
    """
    c = sc.comms
    tx, noise, threshold = to_watts(c.tx_power), to_watts(c.noise_floor), to_ratio(c.sinr_threshold)
    gain = (LIGHT_SPEED / (4 * math.pi * c.frequency)) ** 2  # free-space gain at 1 m
    n = 2.0 if c.path_loss == "free_space" else c.path_loss_exponent

    def reach(watts: float) -> float:
        return max(1.0, (tx * gain / watts) ** (1.0 / n))

    return {"tx_w": tx, "noise_w": noise, "threshold": threshold, "gain_1m": gain,
            "exponent": n, "budget_range": reach(threshold * noise),
            "interference_range": reach(c.interference_cutoff * noise),
            "carrier_sense_range": reach(to_watts(c.carrier_sense))}  # fmt: skip


def lossy_links(sc: Scenario) -> bool:
    """True when links can fail (lossy or sinr, or weather loss): the link stages run."""
    return sc.comms.link != "disk" or sc.weather.link_loss > 0.0


@kernel(inline="always")
def mean_power(p, r):
    """Mean received power (W) at distance r (m). ``p``: :class:`Links`."""
    return p.tx_w * p.gain_1m * max(r, 1.0) ** (-p.exponent)


@kernel(inline="always")
def fading_gain(p, refresh, receiver, sender):
    """|h|^2 of one link at one refresh: 1, exponential (Rayleigh) or Rician."""
    if p.fading == RAYLEIGH:
        return -np.log(1.0 - hash_uniform(p.fade_key, refresh, receiver, sender))
    if p.fading == RICIAN:
        u1 = 1.0 - hash_uniform(p.fade_key, refresh, receiver, sender)
        u2 = hash_uniform(p.fade_key2, refresh, receiver, sender)
        radius = np.sqrt(-2.0 * np.log(u1))  # Box-Muller: two standard normals
        x, y = radius * np.cos(2 * np.pi * u2), radius * np.sin(2 * np.pi * u2)
        los = np.sqrt(p.rician_k / (p.rician_k + 1.0))
        spread = np.sqrt(0.5 / (p.rician_k + 1.0))
        return (los + spread * x) ** 2 + (spread * y) ** 2
    return 1.0


@kernel(inline="always")
def link_ok(p, r, refresh, receiver, sender, slot_power):
    """True when a message from ``sender`` reaches ``receiver`` (r: true distance, m).

    The caller has already found r <= comm_range and, for ``sinr``, that the sender
    transmits in a slot the receiver listens to; this adds the link model's losses and
    the weather's extra loss (an independent draw with its own key).
    ``slot_power``: I_receiver(slot of the sender) in W, the summed mean powers of the
    slot's transmitters within r_I, the sender included (``sinr`` only). Its own power is
    taken out before the noise is added, so a sender alone in its slot meets N0 exactly.
    """
    if p.extra_loss > 0.0 and hash_uniform(p.extra_key, refresh, receiver, sender) < p.extra_loss:
        return False
    if p.link == LOSSY and p.loss_p > 0.0:  # (loss_p = 0, r/r_loss = inf: 0*inf = nan)
        drop = min(p.loss_p * (r / p.loss_range) ** 2, 1.0)
        return hash_uniform(p.link_key, refresh, receiver, sender) >= drop
    if p.link == SINR:
        own = mean_power(p, r)
        rest = p.noise_w + (slot_power - own if r <= p.interference_range else slot_power)
        return own * fading_gain(p, refresh, receiver, sender) >= p.threshold * rest
    return True
