"""Compile-time dispatch from a controller id to its kernel (see ``base`` for the protocol).

``command`` is an overload resolved for a *literal* controller id, so a compiled time loop
contains only the controller it runs: a run compiles (and caches) just that kernel. The
entry points of ``registry`` freeze the id as a literal.
"""

from __future__ import annotations

from numba.core import types
from numba.extending import overload

BY_IDENT: dict = {}  # controller id -> registry.Controller (filled by registry.register)


def command(ident, own_pos, own_vel, nb_pos, nb_vel, nb_age, params, arena, mission, ctx, out):
    """Run controller ``ident`` (plain Python; compiled code uses the overload below)."""
    BY_IDENT[ident].kernel(own_pos, own_vel, nb_pos, nb_vel, nb_age, params, arena, mission, ctx,
                           out)  # fmt: skip
    return True


@overload(command)
def _command(ident, own_pos, own_vel, nb_pos, nb_vel, nb_age, params, arena, mission, ctx, out):
    if not isinstance(ident, types.IntegerLiteral):
        return None  # callers pass a literal id (see the module docstring)
    kernel = BY_IDENT[ident.literal_value].kernel

    def impl(ident, own_pos, own_vel, nb_pos, nb_vel, nb_age, params, arena, mission, ctx, out):
        kernel(own_pos, own_vel, nb_pos, nb_vel, nb_age, params, arena, mission, ctx, out)
        return True

    return impl
