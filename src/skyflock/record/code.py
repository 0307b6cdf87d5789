"""Which code made a result: a fingerprint of the skyflock sources a process runs.

A sweep row records it, so that a sweep resumed after the code changed can say which of its
results were computed by other code (``sweep.store.stale_ids``), instead of mixing them in
silently. The package version alone does not do it (it changes only at a release).
"""

from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path

RESULT_SUFFIXES = (".py", ".toml")  # the files that decide a result (not the viewer's)


@functools.cache
def fingerprint() -> str:
    """``"skyflock VERSION, sources HASH"``: HASH is the first 12 hex digits of the SHA-256 of
    every ``.py`` and ``.toml`` file of the installed package (relative path and bytes, in
    path order). Any edit changes it, a comment too: equal fingerprints mean the same code,
    different ones only that the results may differ."""
    from skyflock import __version__

    root = Path(__file__).resolve().parents[1]
    files = []
    for folder, subs, names in os.walk(root):
        subs[:] = [s for s in subs if s != "__pycache__"]
        files += [Path(folder, n) for n in names if n.endswith(RESULT_SUFFIXES)]
    digest = hashlib.sha256()
    for path in sorted(files):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return f"skyflock {__version__}, sources {digest.hexdigest()[:12]}"
