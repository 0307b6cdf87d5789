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
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
KERNEL_DIRS = ("sim", "sim/controllers", "metrics", "record")  # record: the counter layout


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
    """Drop stale numba cache files of skyflock (cheap: one hash of ~20 files)."""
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


def _module_names() -> set[str]:
    names = set()
    for folder in KERNEL_DIRS:
        names.update(p.stem for p in (PACKAGE / folder).glob("*.py"))
    return names


def is_warm() -> bool:
    """True when the main time-loop kernel is already in numba's on-disk cache."""
    return any(any(d.glob("step.advance-*.nbi")) for d in _cache_dirs() if d.is_dir())
