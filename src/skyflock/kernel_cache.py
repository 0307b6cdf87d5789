"""Keep numba's on-disk cache consistent with the kernel sources.

numba checks only the file that defines a cached function, not the files of the kernels
it calls, so an edit to ``neighbors.py`` would leave a stale ``step.py`` kernel in the
cache. Before any kernel is loaded, we hash every kernel source file of the package and,
when the hash differs from the one recorded beside the cache, delete skyflock's cache
files so that everything is compiled afresh.
"""

from __future__ import annotations

import hashlib
import os
from contextlib import suppress
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
# every folder whose kernels are, or call, simulation kernels (record: the counter layout)
KERNEL_DIRS = ("geometry", "sim", "sim/comms", "sim/controllers", "metrics", "record", "envs")


def _source_hash() -> str:
    h = hashlib.sha256()
    for folder in KERNEL_DIRS:
        for path in sorted((PACKAGE / folder).glob("*.py")):
            h.update(path.name.encode())
            h.update(path.read_bytes())
    return h.hexdigest()


def _cache_dirs() -> list[Path]:
    """Folders that may hold skyflock's numba cache files (and only skyflock's)."""
    custom = os.environ.get("NUMBA_CACHE_DIR")
    if custom:  # numba mirrors the source tree below it: keep to skyflock's own folders
        return [p for p in Path(custom).rglob("*") if p.is_dir() and "skyflock" in p.parts]
    return [PACKAGE / folder / "__pycache__" for folder in KERNEL_DIRS]


def ensure_fresh() -> None:
    """Drop stale numba cache files of skyflock (cheap: one hash of ~20 files); and
    ``defer_blas_check``, before any kernel is loaded."""
    defer_blas_check()
    digest = _source_hash()
    stamp = PACKAGE / "sim" / "__pycache__" / "skyflock-kernels.sha256"
    if os.environ.get("NUMBA_CACHE_DIR"):
        stamp = Path(os.environ["NUMBA_CACHE_DIR"]) / "skyflock-kernels.sha256"
    try:
        if stamp.exists() and stamp.read_text() == digest:
            return
        for folder in _cache_dirs():
            if folder.is_dir():
                for f in folder.glob("*.nb[ic]"):
                    if f.name.split(".")[0] in _module_names():
                        f.unlink(missing_ok=True)
        stamp.parent.mkdir(parents=True, exist_ok=True)
        stamp.write_text(digest)
    except OSError:  # read-only install: numba then uses its own user cache folder
        pass


def defer_blas_check() -> None:
    """Spare every run the import of all of scipy.linalg (0.15 s of CPU idle, ~1.3 s of wall
    on a loaded machine) that numba's CPU target does when it first loads a kernel: importing
    ``numba.np.arraymath`` checks for a BLAS by importing ``scipy.linalg.cython_blas``,
    though no skyflock kernel calls BLAS. The check is answered yes while that module is
    imported (scipy is a dependency); a kernel that does use ``np.dot`` still runs numba's
    own check when it is compiled. Left alone if numba's internals are not as expected."""
    try:
        from numba.core import cpu
    except ImportError:
        return
    load = getattr(cpu.CPUContext, "load_additional_registries", None)
    if load is None or getattr(load, "skyflock_deferred", False):
        return

    def load_additional_registries(self):
        linalg = None
        with suppress(ImportError):
            from numba.np import linalg
        real = getattr(linalg, "ensure_blas", None)
        if real is None:
            return load(self)
        linalg.ensure_blas = lambda: None
        try:
            from numba.np import arraymath  # its _HAVE_BLAS is computed now
        finally:
            linalg.ensure_blas = real
        arraymath.ensure_blas = real  # it imported the stand-in by name
        return load(self)

    load_additional_registries.skyflock_deferred = True
    cpu.CPUContext.load_additional_registries = load_additional_registries


def _module_names() -> set[str]:
    names = set()
    for folder in KERNEL_DIRS:
        names.update(p.stem for p in (PACKAGE / folder).glob("*.py"))
    return names


def is_warm() -> bool:
    """True when the main time-loop kernel is already in numba's on-disk cache."""
    return any(any(d.glob("loop.advance-*.nbi")) for d in _cache_dirs() if d.is_dir())


def ensure_fresh_plugin(source: str | Path) -> None:
    """Drop an outside controller's numba cache when skyflock's kernels changed since it was
    made: numba checks only the plugin's own file, but its cached kernels inline skyflock's
    helpers (and record their module paths). A stamp beside the cache keeps skyflock's hash."""
    source = Path(source)
    custom = os.environ.get("NUMBA_CACHE_DIR")
    folder = (Path(custom) / source.parent.relative_to(source.anchor) if custom
              else source.parent / "__pycache__")  # fmt: skip
    stamp = folder / f"{source.stem}.skyflock-kernels.sha256"
    digest = _source_hash()
    try:
        if stamp.exists() and stamp.read_text() == digest:
            return
        for f in folder.glob(f"{source.stem}.*.nb[ic]"):
            f.unlink(missing_ok=True)
        folder.mkdir(parents=True, exist_ok=True)
        stamp.write_text(digest)
    except OSError:  # a read-only folder: numba then caches elsewhere or not at all
        pass
