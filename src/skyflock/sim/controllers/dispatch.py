"""Compiled dispatch from a controller id to its kernel (see ``base`` for the protocol)."""

from __future__ import annotations

from skyflock.sim.controllers import implicit_leaders, olfati_saber, vasarhelyi
from skyflock.sim.jit import kernel


@kernel
def command(ident, own_pos, own_vel, nb_pos, nb_vel, params, arena, mission, out):
    """Run controller ``ident``; returns False when ``ident`` is unknown."""
    if ident == vasarhelyi.IDENT:
        vasarhelyi.desired_velocity(own_pos, own_vel, nb_pos, nb_vel, params, arena, mission, out)
        return True
    if ident == olfati_saber.IDENT:
        olfati_saber.acceleration(own_pos, own_vel, nb_pos, nb_vel, params, arena, mission, out)
        return True
    if ident == implicit_leaders.IDENT:
        implicit_leaders.acceleration(own_pos, own_vel, nb_pos, nb_vel, params, arena, mission,
                                      out)  # fmt: skip
        return True
    return False


DISPATCHED = {vasarhelyi.IDENT, olfati_saber.IDENT, implicit_leaders.IDENT}
