"""State as arrays per field, apart from the parameters (STYLE 1), declared by each stage.

Every stage module that keeps state declares its arrays next to its kernels, as ``STATE``:
a tuple of :class:`Var` (name, shape, dtype, initial value, unit and meaning, and the
``Recording`` array it is recorded into, if any), and, for values that are not a constant,
``initial_values(sc, model, sizes, made)``. ``step.State`` is composed from those
declarations (``compose``), and so are the initial state (``init.initial_state``), the
memory estimate (``run.memory_needed``) and what the time loop records (``recorded``). A
new stateful stage is one declaration in its own module and its name in ``step.STATEFUL``.

The frozen parameters are one tuple per stage, built next to each stage's kernels and
composed into ``step.Model``.
"""

from __future__ import annotations

import collections
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

# the counter layout lives with the Recording; the kernels read it as ``state.ACC_*``
from skyflock.record.recording import (  # noqa: F401
    ACC_COLL_EVENTS,
    ACC_COLL_STEPS,
    ACC_LINKS_OK,
    ACC_PAIRS_IN_RANGE,
    ACC_REFRESHES,
    ACC_SIZE,
    ACC_VIEW_AGE_STEPS,
    ACC_VIEW_SIZE,
)


class Sizes(NamedTuple):
    """The sizes that state shapes are written in."""

    N: int  # agents
    D: int  # axes
    H: int  # slots of the delay ring (``history_slots``)
    W: int  # steps of the batch fault estimator's window (0 without it)
    R: int  # rows of the RLS covariance: N with the rls estimator, else 0


class Var(NamedTuple):
    """One state array of a stage.

    ``shape``: sizes of :class:`Sizes` ("N", "D", "D+1", ...); ``initial``: a constant it
    starts at, the name of another array it starts as a copy of, a function (sizes, the
    arrays made so far) -> array, or None (the module's ``initial_values`` gives it; those
    are made first); ``record``: the ``Recording`` array it is copied into at every record
    point, when the stage ``stage`` (a ``step.Model`` field; None: always) runs.
    """

    name: str
    shape: tuple[str, ...]
    dtype: type
    initial: float | bool | str | Callable | None
    doc: str  # unit and meaning
    record: str | None = None
    stage: str | None = None

    def shape_in(self, z: Sizes) -> tuple[int, ...]:
        """The shape for these sizes ("D+1" -> z.D + 1)."""
        return tuple(sum(getattr(z, t) if t.isalpha() else int(t) for t in axis.split("+"))
                     for axis in self.shape)  # fmt: skip

    def nbytes(self, z: Sizes) -> int:
        return int(np.prod(self.shape_in(z))) * np.dtype(self.dtype).itemsize


def compose(name: str, module: str, declarations) -> type:
    """The NamedTuple of every declared array, in declaration order; its docstring lists
    them (``module``: where it is defined, so that numba's cache finds it again)."""
    fields = [v.name for v in declarations]
    twice = sorted({f for f in fields if fields.count(f) > 1})
    if twice:
        raise ValueError(f"state arrays declared twice: {twice}")
    cls = collections.namedtuple(name, fields, module=module)
    lines = [f"    {v.name}: ({', '.join(v.shape)}) {np.dtype(v.dtype).name}, {v.doc}"
             for v in declarations]  # fmt: skip
    cls.__doc__ = "Per-agent arrays declared by the stages (``STATE``):\n\n" + "\n".join(lines)
    return cls


def initial_array(var: Var, z: Sizes, made: dict[str, np.ndarray]) -> np.ndarray:
    """A declared array at its constant, copied or computed initial value."""
    if isinstance(var.initial, str):
        return made[var.initial].copy()
    if callable(var.initial):
        return var.initial(z, made)
    return np.full(var.shape_in(z), var.initial, dtype=var.dtype)


def recorded(declarations, model) -> list[Var]:
    """The arrays a run of ``model`` (``step.Model``) records."""
    return [v for v in declarations
            if v.record and (v.stage is None or getattr(model, v.stage) is not None)]  # fmt: skip


def history_slots(delay_steps: int, refresh_steps: int, hold: int = 0) -> int:
    """Ring size: a snapshot is written t_del before the refresh that reads it.

    Only snapshots that some refresh will read are stored: one per refresh, and
    floor(t_del / t_s) + 1 of them are in flight at once. A neighbour table that uses a
    message up to ``hold`` refreshes after it was heard keeps ``hold`` more.
    """
    return delay_steps // refresh_steps + 1 + hold
