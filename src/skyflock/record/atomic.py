"""Files replaced atomically: written to a temporary name in the same folder, then renamed.

A process killed while writing leaves the old file (or none) and at worst a hidden
``.NAME.tmpPID`` beside it, never a half-written file under the real name
(``os.replace`` is atomic within one file system). The file and the folder are synced
before and after the rename, so a machine that goes down keeps the old or the new file too.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_path(path: str | Path, keep_suffix: bool = False) -> Iterator[Path]:
    """A temporary path to write ``path``'s new content to; renamed onto ``path`` when the
    block ends without an exception, removed otherwise.

    The temporary name is ``.NAME.tmpPID``, which no ``*.SUFFIX`` pattern takes for a
    finished file; with ``keep_suffix`` it is ``.STEM.tmpPID.SUFFIX``, for writers that
    choose the format from the suffix (matplotlib).
    """
    path = Path(path)
    name = f".{path.stem}.tmp{os.getpid()}{path.suffix}" if keep_suffix else (
        f".{path.name}.tmp{os.getpid()}")  # fmt: skip
    tmp = path.with_name(name)
    try:
        yield tmp
        _sync(tmp)  # the data are on disk before the name points to them
        os.replace(tmp, path)
        _sync(path.parent)  # and so is the new name
    finally:
        tmp.unlink(missing_ok=True)


def _sync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path: str | Path, data: bytes | str) -> Path:
    """Write ``data`` (text as UTF-8) to ``path`` atomically; returns the path."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data.encode() if isinstance(data, str) else data)
    return Path(path)
