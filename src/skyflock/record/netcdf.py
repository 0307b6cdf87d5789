"""NetCDF-4 files written with h5netcdf directly (no xarray, pandas or dask on the way).

The file is the one ``xarray.Dataset.to_netcdf(engine="h5netcdf")`` writes for the same
variables, call for call: global attributes, the dimensions in order of first appearance,
then each variable in order (floating-point ones with ``_FillValue`` NaN, as xarray's CF
encoding gives them), its attributes, its data. ``tests/test_netcdf.py`` checks that
``ncdump`` and xarray read the two files alike. A variable whose data is None is created
empty and filled afterwards (``Writer.fill``), so a trajectory larger than memory can be
written part by part.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import NamedTuple

import numpy as np

from skyflock.errors import FileError


class Variable(NamedTuple):
    """One variable of a file: its dimensions, data (or None: filled later, then ``dtype``
    and ``shape`` are needed) and attributes."""

    name: str
    dims: tuple[str, ...]
    data: np.ndarray | None
    attrs: dict
    dtype: np.dtype | None = None  # of data when data is given
    shape: tuple[int, ...] | None = None


def _dtype(var: Variable) -> np.dtype:
    return np.asarray(var.data).dtype if var.data is not None else np.dtype(var.dtype)


def _shape(var: Variable) -> tuple[int, ...]:
    return np.shape(var.data) if var.data is not None else tuple(var.shape)


def nbytes(variables: list[Variable]) -> int:
    """Bytes of the variables' data (strings counted at 8 bytes each)."""
    return sum(int(np.prod(_shape(v), dtype=np.int64)) * max(_dtype(v).itemsize, 1)
               for v in variables)  # fmt: skip


class Writer:
    """An open NetCDF-4 file being written (see the module docstring); a context manager."""

    def __init__(self, path: str | Path, variables: list[Variable], attrs: dict):
        import h5netcdf
        import h5py

        self.file = h5netcdf.File(path, "w")
        for key, value in attrs.items():
            self.file.attrs[key] = value
        dims: dict[str, int] = {}
        for var in variables:
            dims |= {d: n for d, n in zip(var.dims, _shape(var), strict=True) if d not in dims}
        for dim, length in dims.items():
            self.file.dimensions[dim] = length
        self.vars = {}
        for var in variables:
            dtype = _dtype(var)
            if dtype.kind in "OU":
                dtype = h5py.special_dtype(vlen=str)
            fill = np.nan if dtype.kind == "f" else None
            nc = self.file.create_variable(var.name, dimensions=var.dims, dtype=dtype,
                                           fillvalue=fill)  # fmt: skip
            for key, value in var.attrs.items():
                nc.attrs[key] = value
            if var.data is not None:
                data = np.asarray(var.data)
                nc[...] = data.astype(object) if data.dtype.kind == "U" else data
            self.vars[var.name] = nc

    def fill(self, name: str, index, data: np.ndarray) -> None:
        """Write ``data`` into ``name[index]`` (e.g. a block of records)."""
        self.vars[name][index] = data

    def close(self) -> None:
        self.file.close()

    def __enter__(self) -> Writer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write(path: str | Path, variables: list[Variable], attrs: dict) -> Path:
    """Write a whole file (every variable's data given)."""
    with Writer(path, variables, attrs):
        pass
    return Path(path)


def check_space(folder: Path, nbytes: int) -> None:
    """Raise a FileError when ``folder``'s file system has less than ``nbytes`` (plus 5 %
    and 1 MiB for the NetCDF headers) free.

    Checked before writing, because HDF5 cannot clean up a file whose write failed on a full
    disk: h5py then crashes the interpreter at exit instead of raising.
    """
    need = int(1.05 * nbytes) + 2**20
    free = shutil.disk_usage(folder).free
    if free < need:
        cause = f"no space left for the trajectory: it needs {need / 2**20:.1f} MiB"
        raise FileError(folder, f"{cause}, {free / 2**20:.1f} MiB are free")
