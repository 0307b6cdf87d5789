"""Compile-time dispatch from a controller id to its kernel (see ``base`` for the protocol).

``command`` is an overload resolved for a *literal* controller id, so a compiled time loop
contains only the controller it runs: a run compiles (and caches) just that kernel. Each
controller module makes the id literal in its two entry kernels (``entry_points``), which
pass their module constant ``IDENT`` to ``step.advance`` and ``step.refresh_agents``.
"""

from __future__ import annotations

from numba.core import types
from numba.extending import overload

from skyflock.sim.controllers.base import REGISTRY


def command(ident, own_pos, own_vel, nb_pos, nb_vel, params, arena, mission, out):
    """Run controller ``ident`` (plain Python; compiled code uses the overload below)."""
    spec = next(s for s in REGISTRY.values() if s.ident == ident)
    spec.kernel(own_pos, own_vel, nb_pos, nb_vel, params, arena, mission, out)
    return True


@overload(command)
def _command(ident, own_pos, own_vel, nb_pos, nb_vel, params, arena, mission, out):
    if not isinstance(ident, types.IntegerLiteral):
        return None  # callers pass a literal id (see the module docstring)
    kernel = next(s.kernel for s in REGISTRY.values() if s.ident == ident.literal_value)

    def impl(ident, own_pos, own_vel, nb_pos, nb_vel, params, arena, mission, out):
        kernel(own_pos, own_vel, nb_pos, nb_vel, params, arena, mission, out)
        return True

    return impl
