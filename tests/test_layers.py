"""The layers of skyflock: every module imports only from its own floor and the floors below.

Floors, low to high (README, "Development"; issue 12):

    0  errors, rng, kernel_cache, geometry,       no skyflock imports but among themselves
       plugins                                    (plugins: finding controllers' modules)
    1  config                                     scenario schema, presets, parameter models
    2  record                                     what a run records; trajectory files
    3  sim, extend                                the simulator and the kernel API of controllers
    4  metrics, analysis                          functions of trajectories; closed forms
    5  viz, api, runner, testing                  figures; simulate(); a run's folder
    6  sweep, optimize, viewer                    many runs on Dask; the browser viewer
    7  experiments                                the paper's figures and the theory checks
    8  cli                                        the command line

How imports are read (statically, with ``ast``; nothing is imported):

- every import statement counts, wherever it stands: at the top of a module, inside a function
  (a lazy import defers the dependency, it does not remove it) and under ``TYPE_CHECKING``
  (a type from a higher floor ties the module to that floor's names all the same);
- ``from package import name`` is an import of ``package.name`` if that is a module, else of
  the module the package re-exports ``name`` from (so ``from skyflock.record import
  load_trajectory`` imports ``skyflock.record.trajectory``);
- the top-level package ``skyflock`` is a facade (``__version__`` and lazy names): its own lazy
  imports are not checked, and importing a name from it counts as importing the module the
  name comes from.

EXCEPTIONS lists the imports allowed against these rules, each with its reason. It is empty:
keep it as short as possible, and a listed import that no longer exists fails the test.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from collections import Counter
from functools import cache
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "skyflock"

FLOORS = {
    "errors": 0, "rng": 0, "kernel_cache": 0, "geometry": 0,
    "plugins": 0,  # finds and imports a controller's module; config and sim check what it has
    "config": 1,
    "record": 2,
    "sim": 3, "extend": 3,  # extend: what an outside controller imports (config, sim kernels)
    "metrics": 4, "analysis": 4,
    "viz": 5, "api": 5, "runner": 5, "testing": 5,
    "envs": 5,  # learning environments: sim stepped by refresh, rewards (issue 15)
    "sweep": 6, "optimize": 6, "viewer": 6,  # viewer: pages of runs and of a sweep's tasks
    "experiments": 7,
    "cli": 8,
}  # fmt: skip
FACADE = "skyflock"  # the top-level package: importing it costs nothing, its names are lazy

# issue 12's rules, stated on their own so that a change of FLOORS cannot drop them:
# (importing room, imported module or room, why)
RULES = [
    ("sim", "skyflock.record.trajectory", "sim writes a Recording; reading files is above it"),
    ("sim", "skyflock.viz", "the simulator draws nothing"),
    ("sim", "skyflock.sweep", "the simulator runs one scenario"),
    ("sim", "skyflock.optimize", "the simulator runs one scenario"),
    ("sim", "skyflock.experiments", "the simulator knows no experiment"),
    ("sim", "skyflock.cli", "the simulator knows no command line"),
    ("config", "skyflock.sim", "a scenario is validated without loading the simulator"),
    ("record", "skyflock.sim", "reading a trajectory file must not load numba"),
    ("metrics", "skyflock.viz", "metrics are numbers, figures come after them"),
]

# (importing module, imported module): reason. Allowed against FLOORS and RULES.
EXCEPTIONS: dict[tuple[str, str], str] = {}

# module names used in two places for one concept (the theory and the experiment that checks
# it; the mission and its metrics; the sweep package and its command)
SAME_CONCEPT = {
    "delay": "analysis/delay.py: the margins; experiments/delay.py: their check",
    "lyapunov": "analysis/lyapunov.py: the linearisation; experiments/lyapunov.py: its check",
    "poisson": "analysis/poisson.py: Eq. 1 and the counts; experiments/poisson.py: the check",
    "centroid": "analysis/centroid.py: the median; experiments/centroid.py: the comparison",
    "mission": "sim/mission.py: the target's path; metrics/mission.py: how the flock followed",
    "sweep": "sweep/: the sweeps; cli/sweep.py: the skyflock sweep command",
    "controllers": "config/controllers.py: their parameter models; sim/controllers/: kernels",
}


def module_name(path: Path) -> str:
    parts = ("skyflock", *path.relative_to(PACKAGE).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def room(module: str) -> str:
    """The top-level part of skyflock a module belongs to ("sim" for skyflock.sim.step)."""
    return module.split(".")[1] if module.count(".") else FACADE


def is_package(module: str) -> bool:
    return MODULES[module].name == "__init__.py"


def _absolute(node: ast.ImportFrom, module: str) -> str:
    if not node.level:
        return node.module or ""
    base = module.split(".")[: None if is_package(module) else -1]
    base = base[: len(base) - node.level + 1]
    return ".".join(base + ([node.module] if node.module else []))


_READING: set[str] = set()  # packages whose re-exports are being read (a cycle stops there)


@cache
def reexports(package: str) -> dict[str, str]:
    """name -> module it comes from, for the names a package's __init__ imports (anywhere)."""
    _READING.add(package)
    out = {}
    for node in ast.walk(ast.parse(MODULES[package].read_text())):
        if isinstance(node, ast.ImportFrom):
            source = _absolute(node, package)
            for alias in node.names:
                out[alias.asname or alias.name] = resolve(source, alias.name)
    _READING.discard(package)
    return out


def resolve(source: str, name: str) -> str:
    """The module that ``from source import name`` depends on."""
    if f"{source}.{name}" in MODULES:
        return f"{source}.{name}"
    if source in MODULES and is_package(source) and source not in _READING:
        return reexports(source).get(name, source)
    return source


@cache
def imports(module: str) -> frozenset[tuple[str, int]]:
    """(imported skyflock module, line) for every import statement of ``module``."""
    out = set()
    for node in ast.walk(ast.parse(MODULES[module].read_text())):
        if isinstance(node, ast.Import):
            out |= {(a.name, node.lineno) for a in node.names if a.name.startswith("skyflock")}
        elif isinstance(node, ast.ImportFrom):
            source = _absolute(node, module)
            if source == "skyflock" or source.startswith("skyflock."):
                out |= {(resolve(source, a.name), node.lineno) for a in node.names}
    return frozenset(out)


def edges():
    """(importer, imported, line) over the package, the facade's own imports left out."""
    for module in MODULES:
        if module == FACADE:
            continue
        for target, line in sorted(imports(module)):
            yield module, target, line


def floor(module: str) -> int:
    """The module's floor; -1 for the facade (and for a part with no floor yet, which
    test_every_room_has_a_floor reports)."""
    return -1 if module == FACADE else FLOORS.get(room(module), -1)


def within(module: str, prefix: str) -> bool:
    return module == prefix or module.startswith(prefix + ".")


def test_every_room_has_a_floor():
    rooms = {room(m) for m in MODULES} - {FACADE}
    missing = sorted(rooms - set(FLOORS))
    assert not missing, f"give these parts of skyflock a floor in FLOORS: {missing}"


def test_no_module_imports_a_higher_floor():
    bad = [
        f"{src} (line {line}) imports {dst}: floor {floor(src)} ({room(src)}) -> "
        f"{floor(dst)} ({room(dst)})"
        for src, dst, line in edges()
        if floor(dst) > floor(src) and (src, dst) not in EXCEPTIONS
    ]
    assert not bad, "imports that climb a floor:\n" + "\n".join(bad)


def test_issue_12_rules():
    bad = [
        f"{src} (line {line}) imports {dst}: {why}"
        for src, dst, line in edges()
        for importer, forbidden, why in RULES
        if room(src) == importer and within(dst, forbidden) and (src, dst) not in EXCEPTIONS
    ]
    assert not bad, "forbidden imports:\n" + "\n".join(bad)


def test_exceptions_are_still_needed():
    present = {(src, dst) for src, dst, _ in edges()}
    stale = sorted(set(EXCEPTIONS) - present)
    assert not stale, f"these EXCEPTIONS no longer happen; remove them: {stale}"


def test_the_import_reader_sees_lazy_and_reexported_imports():
    """Guard the reader itself: a lazy import inside a function, a name that a package
    re-exports, and a submodule imported by name."""
    runner = {dst for dst, _ in imports("skyflock.runner")}
    assert "skyflock.metrics.summary" in runner  # inside a method
    assert "skyflock.viz.drawer" in runner  # from skyflock.viz import drawer
    assert "skyflock.kernel_cache" in runner  # from skyflock import kernel_cache
    api = {dst for dst, _ in imports("skyflock.api")}
    assert "skyflock.record.trajectory" in api  # from skyflock.record import to_trajectory
    assert resolve("skyflock", "simulate") == "skyflock.api"


def test_module_names_are_not_used_twice_for_two_concepts():
    names = Counter(m.rsplit(".", 1)[-1] for m in MODULES if m != FACADE)
    twice = sorted(n for n, count in names.items() if count > 1 and n not in SAME_CONCEPT)
    assert not twice, (
        f"modules of the same name in two places: {twice}; rename one, or, if it is one "
        "concept, say so in SAME_CONCEPT"
    )
    stale = sorted(n for n in SAME_CONCEPT if names[n] < 2)
    assert not stale, f"SAME_CONCEPT lists names used once: {stale}"


def _loaded_after(code: str) -> set[str]:
    probe = code + "\nimport sys\nprint(' '.join(sorted(sys.modules)))"
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          timeout=120)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return set(proc.stdout.split())


@pytest.mark.parametrize(
    "code",
    [
        "import skyflock.record",
        "from skyflock.record import (Trajectory, load_trajectory, save_trajectory, "
        "scenario_of, to_trajectory)",
    ],
)
def test_reading_trajectories_loads_neither_numba_nor_the_simulator(code):
    loaded = _loaded_after(code)
    assert "numba" not in loaded
    assert not [m for m in loaded if within(m, "skyflock.sim")]


def test_help_of_every_command_loads_nothing_heavy():
    """The CLI is thin: ``skyflock [COMMAND] --help`` loads no numba, xarray or matplotlib."""
    commands = ["", "run", "presets", "sweep", "optimize", "experiment", "experiment list",
                "experiment run", "experiment report", "validate", "plot", "animate",
                "view"]  # fmt: skip
    code = (
        "from skyflock.cli import app\n"
        f"for command in {commands!r}:\n"
        "    try:\n"
        "        app([*command.split(), '--help'], prog_name='skyflock')\n"
        "    except SystemExit as done:\n"
        "        assert done.code == 0, command\n"
    )
    loaded = _loaded_after(code)
    heavy = sorted(m for m in ("numba", "xarray", "matplotlib", "dask", "pandas") if m in loaded)
    assert not heavy, f"skyflock --help loaded {heavy}"


def test_the_kernel_cache_hash_covers_every_folder_with_kernels():
    """numba checks only a cached kernel's own file, not the kernels it calls: the source
    hash of ``kernel_cache`` must cover every folder that defines kernels (envs/ was once
    missing, so an edit to sim/ could leave stale environment kernels cached)."""
    import re

    from skyflock.kernel_cache import KERNEL_DIRS

    decorated = re.compile(r"^\s*@(kernel|compiled|njit)\b", re.MULTILINE)
    folders = {path.parent.relative_to(PACKAGE).as_posix() for path in PACKAGE.rglob("*.py")
               if decorated.search(path.read_text())}  # fmt: skip
    assert folders and not folders - set(KERNEL_DIRS), sorted(folders - set(KERNEL_DIRS))
