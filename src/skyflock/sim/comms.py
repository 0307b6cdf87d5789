"""Link models (DESIGN section 2, step 3): whether i hears j at one refresh.

The link is tested on the current true distance. ``disk``: r <= range. ``lossy``: in
range, and kept unless a uniform draw falls below p*(r/r_loss)^2 (capped at 1). The draw
is counter-based on (stream key, refresh index, receiver, sender): one per link per refresh.
``weather.link_loss`` drops any link with a further fixed probability (stream
"weather_links").
"""

from __future__ import annotations

from skyflock.sim.jit import kernel
from skyflock.sim.rngkernel import hash_uniform

LINKS = {"disk": 0, "lossy": 1}
DISK, LOSSY = LINKS["disk"], LINKS["lossy"]


@kernel
def link_ok(m, r, refresh, receiver, sender):
    """True when a message from ``sender`` reaches ``receiver`` (r: true distance, m).

    The caller has already found r <= comm_range; this adds the link model's losses and
    the weather's extra loss (an independent draw with its own key).
    """
    if m.extra_loss > 0.0 and hash_uniform(m.extra_key, refresh, receiver, sender) < m.extra_loss:
        return False
    if m.link == LOSSY and m.loss_p > 0.0:  # (p = 0 with r/r_loss = inf gives 0*inf = nan)
        drop = min(m.loss_p * (r / m.loss_range) ** 2, 1.0)
        return hash_uniform(m.link_key, refresh, receiver, sender) >= drop
    return True
