"""Radio links between drones (DESIGN section 2, steps 2 and 3), in four parts:

- ``budget``: whether one link works (disk, lossy, sinr: path loss, fading, interference);
- ``medium``: the medium access that decides who shares a slot (tdma, csma, aloha);
- ``table``: the neighbour table that keeps the last message heard from each sender;
- ``receive``: a receiver's view at a refresh, from the senders it hears and its table;

and ``layer``, the link layer's parameters (``Links``) built from a scenario. Whether receiver
i hears sender j at one refresh is tested on the current true distance r <= comms.range,
then by the link model. Every draw is counter-based on (stream key, refresh index, receiver
or sender, ...): one per link (or per drone) per refresh, independent of threads.
"""

from skyflock.sim.comms.budget import (
    DISK,
    FADINGS,
    LINKS,
    LOSSY,
    RAYLEIGH,
    RICIAN,
    SINR,
    fading_gain,
    link_budget,
    link_ok,
    lossy_links,
    mean_power,
)
from skyflock.sim.comms.layer import Links, params
from skyflock.sim.comms.medium import (
    ALOHA,
    CSMA,
    MACS,
    SILENT,
    TDMA,
    Medium,
    csma_frame,
    medium_params,
    schedule_frame,
    transmits,
)
from skyflock.sim.comms.receive import (
    fill_view,
    hear,
    heard,
    receive,
    receive_indexed,
    scratch,
    sinr_index,
    slot_interference,
)
from skyflock.sim.comms.table import LinkState, new_link_state, update_table, with_capacity

__all__ = ["ALOHA", "CSMA", "DISK", "FADINGS", "LINKS", "LOSSY", "MACS", "RAYLEIGH", "RICIAN",
           "SILENT", "SINR", "TDMA", "LinkState", "Links", "Medium", "csma_frame", "fading_gain",
           "fill_view", "hear", "heard", "link_budget", "link_ok", "lossy_links", "mean_power",
           "medium_params", "new_link_state", "params", "receive", "receive_indexed",
           "schedule_frame", "scratch", "sinr_index", "slot_interference", "transmits",
           "update_table", "with_capacity"]  # fmt: skip
