"""The link layer's parameters (``Links``): the link budget's numbers, the stream keys of its
draws and the medium access, built once per scenario."""

from __future__ import annotations

from typing import NamedTuple

from skyflock import rng
from skyflock.config.schema import Scenario
from skyflock.sim.comms.budget import FADINGS, LINKS, link_budget, lossy_links
from skyflock.sim.comms.medium import Medium, medium_params


class Links(NamedTuple):
    """Parameters of the link layer (lossy or sinr links, or weather loss), SI units.

    The range, delay and refresh timing that every link model shares are in ``step.Core``.
    """

    link: int  # LINKS code
    loss_p: float  # lossy: drop probability at r = loss_range
    loss_range: float  # m
    link_key: int  # stream key of the lossy draws
    tx_w: float  # W, sinr transmit power
    noise_w: float  # W, noise floor
    threshold: float  # linear SINR threshold
    gain_1m: float  # free-space power gain at 1 m
    exponent: float  # path-loss exponent
    interference_range: float  # m, r_I
    fading: int  # FADINGS code
    rician_k: float  # Rician factor K
    tx_probability: float  # a drone takes part in a frame with this probability
    tx_key: int  # stream key of those draws
    fade_key: int  # stream keys of the fading draws
    fade_key2: int
    extra_loss: float  # weather: extra drop probability per link and refresh
    extra_key: int  # stream key of those draws
    medium: Medium  # medium access and neighbour table


def params(sc: Scenario) -> Links | None:
    """The :class:`Links` of a scenario; None (the link stages are left out: every link
    within range works) for disk links without weather loss."""
    if not lossy_links(sc):
        return None
    c, budget = sc.comms, link_budget(sc)
    return Links(
        link=LINKS[c.link],
        loss_p=c.loss_probability,
        loss_range=c.loss_range,
        link_key=rng.stream_key(sc.run.seed, "links"),
        tx_w=budget["tx_w"],
        noise_w=budget["noise_w"],
        threshold=budget["threshold"],
        gain_1m=budget["gain_1m"],
        exponent=budget["exponent"],
        interference_range=budget["interference_range"],
        fading=FADINGS[c.fading],
        rician_k=c.rician_k,
        tx_probability=c.tx_probability,
        tx_key=rng.stream_key(sc.run.seed, "transmit"),
        fade_key=rng.stream_key(sc.run.seed, "fading"),
        fade_key2=rng.stream_key(sc.run.seed, "fading2"),
        extra_loss=sc.weather.link_loss,
        extra_key=rng.stream_key(sc.run.seed, "weather_links"),
        medium=medium_params(sc),
    )
