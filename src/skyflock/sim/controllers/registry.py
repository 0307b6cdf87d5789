"""The one place that turns a controller module into its compiled time loop.

``register(module)`` takes a module that defines ``Params`` (its parameter model) and
``kernel`` (see ``controllers.base`` for the signature), optionally ``pack(params)`` (the
parameter row; default: every number of the model in field order) and ``pack_agents(sc)``
((N, P) rows for controllers whose agents have roles). It derives

- ``ident``: a 60-bit number from the controller's name and its module's source text, so
  an edited controller gets a new compiled loop (and numba's cache a new entry) instead of
  a stale one;
- ``advance`` and ``refresh``: ``loop.advance`` and ``step.refresh_agents`` compiled for
  this controller only. They are closures over ``ident``; numba freezes ``ident`` as a
  literal, so ``controllers.dispatch.command`` resolves the kernel at compile time, and
  numba's cache keys each closure by its ident: built-in and outside controllers are
  cached alike.

Built-in controllers are registered the same way (``skyflock.plugins.BUILTIN``).
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib
import inspect
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from types import ModuleType

import numpy as np

from skyflock import plugins
from skyflock.config.controllers import (
    ControllerConfig,
    RecordedController,
    capabilities,
    outside_model,
)
from skyflock.config.schema import Scenario
from skyflock.errors import ConfigError
from skyflock.geometry.jit import kernel as compiled
from skyflock.geometry.jit import one_line
from skyflock.sim import loop, step
from skyflock.sim.controllers.dispatch import BY_IDENT


@dataclass(frozen=True)
class Controller:
    """One registered controller."""

    name: str
    params: type[ControllerConfig]
    kernel: Callable
    pack: Callable[[ControllerConfig], np.ndarray]
    pack_agents: Callable[[Scenario], np.ndarray] | None
    ident: int
    advance: Callable  # the time loop compiled for this controller (``loop.advance``)
    refresh: Callable  # the refresh of a block of agents (``step.refresh_agents``)
    source: str  # the module's file
    builtin: bool  # part of skyflock (an exception in its kernel is a bug, not the user's)

    @property
    def output(self) -> str:
        """ "velocity" (m/s) or "acceleration" (m/s^2), from the parameter model."""
        return self.params.output


REGISTRY: dict[str, Controller] = {}


def default_pack(cfg: ControllerConfig) -> np.ndarray:
    """Every number (float, int, bool) of the parameter model, in field order."""
    values = [getattr(cfg, f) for f in type(cfg).model_fields if f not in ("name", "module")]
    return np.array([float(v) for v in values if isinstance(v, int | float)], dtype=np.float64)


def ident_of(name: str, module: ModuleType) -> int:
    """60 bits of sha256(name, module source): a new number whenever the module changes."""
    h = hashlib.sha256(name.encode())
    with contextlib.suppress(OSError, TypeError):  # no source: the name alone
        h.update(inspect.getsource(module).encode())
    return int(h.hexdigest()[:15], 16)


def _entry_points(ident: int):
    """``loop.advance`` and ``step.refresh_agents`` with ``ident`` frozen as a literal."""

    @compiled(nogil=True)
    def advance(model, st, link_state, k0, n_steps, params, arena, mission, noise, gps, ii, jj,
                acc, status, sensed, finish, timer):  # fmt: skip
        return loop.advance(ident, model, st, link_state, k0, n_steps, params, arena, mission,
                            noise, gps, ii, jj, acc, status, sensed, finish, timer)  # fmt: skip

    @compiled(nogil=True)
    def refresh(core, links, link_state, st, sent_pos, sent_vel, grid, first, last, index, params,
                arena, mission, cmd):  # fmt: skip
        return step.refresh_agents(ident, core, links, link_state, st, sent_pos, sent_vel, grid,
                                   first, last, index, params, arena, mission, cmd)  # fmt: skip

    return advance, refresh


KERNEL_ARGS = ("own_pos", "own_vel", "nb_pos", "nb_vel", "nb_age", "params", "arena", "mission",
               "ctx", "out")  # fmt: skip


def check_kernel(module: ModuleType) -> None:
    """An outside module defines ``kernel``, a numba kernel whose arguments are named as the
    protocol's (``controllers.base``), in its order: a kernel of the right length with its
    arguments in another order would fly nonsense."""
    where = getattr(module, "__file__", None) or module.__name__
    kern = getattr(module, "kernel", None)
    py = getattr(kern, "py_func", None)
    if py is None:
        raise ConfigError(f"{where}: kernel", type(kern).__name__,
                          "a numba kernel (@skyflock.extend.compiled) with arguments "
                          f"({', '.join(KERNEL_ARGS)})")  # fmt: skip
    names = tuple(inspect.signature(py).parameters)
    if names != KERNEL_ARGS:
        raise ConfigError(f"{where}: kernel {py.__name__}", f"arguments ({', '.join(names)})",
                          f"the {len(KERNEL_ARGS)} arguments, named and ordered as "
                          f"({', '.join(KERNEL_ARGS)})")  # fmt: skip


def probe(module: ModuleType, pack: Callable) -> None:
    """Compile an outside kernel on a 2-D and a 3-D view and check what it writes.

    A kernel that fails to compile (numba's cause in the message; the traceback, with
    numba's whole message, with ``skyflock --debug``), raises, returns a value or leaves
    ``out`` unwritten gets one ConfigError naming its file and function.
    """
    from numba.core.errors import NumbaError

    origin = getattr(module, "__file__", None) or module.__name__
    where = f"{origin}: kernel {module.kernel.py_func.__name__}"
    try:
        prm = np.ascontiguousarray(pack(module.Params()), dtype=np.float64)
    except Exception as exc:
        raise ConfigError(f"{origin}: pack", "an exception", f"a pack(params) that returns the "
                          f"parameter row ({type(exc).__name__}: {exc})") from exc  # fmt: skip
    for dim in (2, 3):
        own, vel = np.zeros(dim), np.eye(dim)[0]
        nb_pos, nb_vel = 10.0 * np.eye(dim)[:1], np.eye(dim)[:1].copy()
        mission = np.zeros(9)
        mission[:4] = [1.0, 10.0, 20.0, 50.0]
        out = np.full(dim, np.nan)
        try:
            ret = module.kernel(own, vel, nb_pos, nb_vel, np.ones(1), prm, np.zeros(3), mission,
                                np.array([0, 0, 1], np.int64), out)  # fmt: skip
        except NumbaError as exc:
            raise ConfigError(where, "a kernel that does not compile",
                              f"one numba compiles (numba: {one_line(exc)}; skyflock --debug "
                              "shows numba's whole message)") from exc  # fmt: skip
        except Exception as exc:
            raise ConfigError(where, f"a kernel that raises {type(exc).__name__}: {exc}",
                              "one that runs on a view") from exc  # fmt: skip
        if ret is not None:
            raise ConfigError(
                where,
                f"a kernel that returns {type(ret).__name__}",
                "one that writes the command into out and returns nothing",
            )
        if not np.isfinite(out).all():
            raise ConfigError(
                where, f"out = {out.tolist()} in {dim}-D", "all D components of out written, finite"
            )


def register(module: ModuleType) -> Controller:
    """Register the controller that ``module`` defines (again: the same entry); an outside
    module's kernel is probed first (see ``probe``)."""
    outside = not module.__name__.startswith("skyflock.")
    if outside:
        outside_model(module, module.__name__)
        check_kernel(module)
    params = module.Params
    name = params.model_fields["name"].default
    ident = ident_of(name, module)
    if name in REGISTRY and REGISTRY[name].ident == ident:  # the same code: the same loop
        source = getattr(module, "__file__", "") or ""
        if REGISTRY[name].source != source:  # a copy elsewhere: provenance names this file
            REGISTRY[name] = replace(REGISTRY[name], source=source)
        return REGISTRY[name]
    if outside:
        probe(module, getattr(module, "pack", default_pack))
    advance, refresh = _entry_points(ident)
    entry = Controller(name=name, params=params, kernel=module.kernel,
                       pack=getattr(module, "pack", default_pack),
                       pack_agents=getattr(module, "pack_agents", None), ident=ident,
                       advance=advance, refresh=refresh,
                       source=getattr(module, "__file__", "") or "",
                       builtin=not outside)  # fmt: skip
    REGISTRY[name] = entry
    BY_IDENT[ident] = entry
    return entry


def get(name: str, module: str | None = None) -> Controller:
    """The controller ``name`` (importing and registering its module the first time)."""
    if name in REGISTRY and not module:
        return REGISTRY[name]
    return register(plugins.module_for(name, module))


def for_scenario(sc: Scenario) -> Controller:
    """The controller of a scenario (not one read from a run without its code)."""
    if isinstance(sc.controller, RecordedController):
        raise ConfigError("controller", sc.controller.name, "a scenario validated with its "
                          "code to run it again (this one was read from a run without it: "
                          "skyflock.config.validate(data) imports the plugin)")  # fmt: skip
    return get(sc.controller.name, sc.controller.module)


def provenance(sc: Scenario) -> dict | None:
    """What a run of an outside controller records so that it is read without the code:
    its name, module spec, source file and that file's sha256, its parameters as plain data
    and its capabilities (``config.controllers.capabilities``); None for a built-in one."""
    spec = for_scenario(sc)
    if spec.builtin:
        return None
    return {"name": spec.name, "module": sc.controller.module or spec.name,
            "file": spec.source, "sha256": source_sha256(spec.source),
            "params": sc.controller.model_dump(mode="json", exclude={"name", "module"}),
            "capabilities": capabilities(sc.controller)}  # fmt: skip


def source_sha256(path: str) -> str:
    """sha256 (hex) of a controller's source file ("" if it cannot be read)."""
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return ""


def agent_params(sc: Scenario) -> np.ndarray:
    """(N, P) parameter rows of the scenario's controller, one per agent."""
    spec = for_scenario(sc)
    if spec.pack_agents is not None:
        return np.ascontiguousarray(spec.pack_agents(sc), dtype=np.float64)
    return np.ascontiguousarray(np.tile(spec.pack(sc.controller), (sc.swarm.count, 1)))


def register_builtins() -> None:
    for path in plugins.BUILTIN.values():
        register(importlib.import_module(path))
