"""Finding controllers: built in, installed (entry points) or named in a scenario.

A controller is one module that defines ``Params`` (its parameter model, a subclass of
``skyflock.config.ControllerConfig``) and ``kernel`` (its compiled kernel, see
``skyflock.sim.controllers.base`` for the signature), optionally ``pack(params)`` and
``pack_agents(scenario)``. It is found

- built in: the modules of ``BUILTIN``;
- installed: an entry point of the group ``skyflock.controllers`` whose name is the
  controller's name and whose value is the module (``my_flock = "my_package.my_flock"``);
  installing a package is the user's choice, so these load without further permission;
- named in a scenario: ``controller.module = "my_flock.py"`` (a file, relative to the working
  folder) or ``"package.module"``. Importing runs the module's code, so a scenario never does
  it by itself: the module must be allowed first, with ``skyflock --plugin SPEC`` on the
  command line or ``skyflock.plugins.allow(SPEC)`` in Python. Allowed modules are also
  listed in the environment variable ``SKYFLOCK_PLUGINS`` (os.pathsep-separated), so that
  worker processes started from this one (a local Dask cluster) inherit the permission.

This module is on the ground floor (it imports nothing of skyflock but ``errors`` and, to
keep a plugin's numba cache fresh, ``kernel_cache``): ``config`` uses it to find a plugin's
parameter model (and checks it: ``config.controllers.outside_model``) and ``sim`` to find its
kernel (``sim.controllers.registry`` checks that), so neither imports the other for this.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import re
import sys
from importlib import metadata
from pathlib import Path
from types import ModuleType

from skyflock.errors import ConfigError

ENTRY_GROUP = "skyflock.controllers"
ENV = "SKYFLOCK_PLUGINS"
BUILTIN = {name: f"skyflock.sim.controllers.{name}" for name in (
    "vasarhelyi", "viragh2014", "viragh_ctt", "olfati_saber", "implicit_leaders", "reynolds",
    "vicsek", "policy")}  # fmt: skip


def is_file(spec: str) -> bool:
    """True for a file spec ('my_flock.py', 'dir/x.py'), False for a module name."""
    return spec.endswith(".py") or os.sep in spec or "/" in spec


def key(spec: str) -> str:
    """The normalised form of a spec: an absolute path for files, the name for modules."""
    return str(Path(spec).expanduser().resolve()) if is_file(spec) else spec.strip()


def allowed() -> set[str]:
    """Normalised specs the user allowed (this process and its parents)."""
    return {s for s in os.environ.get(ENV, "").split(os.pathsep) if s}


def allow(*specs: str) -> None:
    """Allow importing these controller modules (files or module names)."""
    keys = allowed()
    for spec in specs:
        if is_file(spec) and not Path(spec).expanduser().is_file():
            raise ConfigError("--plugin", spec, "an existing Python file or a module name")
        keys.add(key(spec))
    os.environ[ENV] = os.pathsep.join(sorted(keys))


def load(spec: str) -> ModuleType:
    """Import an allowed controller module; a module that fails to import is one ConfigError
    naming the spec and the exception."""
    k = key(spec)
    if k not in allowed():
        raise ConfigError(
            "controller.module", spec,
            f"code you allow: run with --plugin {spec} (Python: skyflock.plugins.allow("
            f"{spec!r})); a scenario file never imports code by itself",
        )  # fmt: skip
    return _import(spec, k)


def _import(spec: str, k: str) -> ModuleType:
    name = plugin_module_name(k) if is_file(spec) else k
    if name in sys.modules:
        loaded = sys.modules[name]
        if is_file(spec) and getattr(loaded, "__file__", k) != k:
            raise ConfigError("controller.module", spec, f"a file whose name differs from "
                              f"{loaded.__file__}, already loaded (rename one)")  # fmt: skip
        return loaded
    from skyflock import kernel_cache

    try:
        origin = k if is_file(spec) else getattr(importlib.util.find_spec(name), "origin", None)
    except (ImportError, ValueError):  # the import below says what is wrong
        origin = None
    if origin and origin.endswith(".py"):
        kernel_cache.ensure_fresh_plugin(origin)
    try:
        if is_file(spec):
            finder = importlib.util.spec_from_file_location(name, k)
            module = importlib.util.module_from_spec(finder)
            sys.modules[name] = module
            finder.loader.exec_module(module)
        else:
            module = importlib.import_module(name)
    except Exception as exc:  # any failure of user code becomes one line
        sys.modules.pop(name, None)
        raise ConfigError(
            "controller.module", spec, f"a module that imports ({type(exc).__name__}: {exc})"
        ) from exc
    return module


def plugin_module_name(path: str) -> str:
    """The module name of a plugin file: ``skyflock_plugin_<stem>``.

    It must not depend on where the file lies: numba's cache beside the file records the
    module name of each kernel and imports it again when it loads the kernel. Two plugin
    files with the same stem cannot be used in one process (``_import`` says so).
    """
    return "skyflock_plugin_" + re.sub(r"\W", "_", Path(path).stem)


def installed(name: str) -> ModuleType | None:
    """The module of the installed entry point ``name`` in ``ENTRY_GROUP``, if any."""
    for ep in metadata.entry_points(group=ENTRY_GROUP):
        if ep.name == name:
            return _import(ep.value, ep.value)
    return None


def installed_names() -> list[str]:
    return sorted(ep.name for ep in metadata.entry_points(group=ENTRY_GROUP))


def module_for(name: str, module: str | None) -> ModuleType:
    """The module that defines controller ``name`` (given ``controller.module`` or not)."""
    if module:
        return load(module)
    if name in BUILTIN:
        return importlib.import_module(BUILTIN[name])
    found = installed(name)
    if found is None:
        raise ConfigError("controller.name", name,
                          f"one of: {', '.join([*BUILTIN, *installed_names()])}, or an outside "
                          "controller named with controller.module")  # fmt: skip
    return found
