"""trajectory.nc is written with h5netcdf directly (record.netcdf), not through xarray: the
file must be the one xarray writes, for ncdump (the netCDF library's own reader) and for
xarray alike; and `skyflock run`, which writes it part by part while streaming its metrics,
must give the file and the summary of the library functions.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from skyflock import simulate
from skyflock.cli import app
from skyflock.metrics import summary
from skyflock.record import save_trajectory

SCENARIOS = {
    "tiny": ("tiny", []),
    # battery, fault estimates (a string coordinate), a moving target
    "rich": ("tiny", ['vehicle.power_model="rotary_wing"', "faults.agents=[1]",
                      "faults.additive=[0.3, 0.0]", 'faults.estimator="rls"',
                      'mission.kind="waypoints"', "mission.waypoints=[[50.0, 0.0], [0.0, 50.0]]",
                      "run.duration=8"]),
    # the links delivered (run.record_links): a per-record int32 array and a "link" dimension
    "links": ("tiny", ["run.duration=3", 'comms.link="lossy"', 'run.record_links="lists"']),
}  # fmt: skip
NCDUMP = shutil.which("ncdump")


def ncdump(path, *flags: str) -> list[str]:
    """ncdump's text of a file, without its first line (which names the file)."""
    out = subprocess.run([NCDUMP, *flags, str(path)], check=True, capture_output=True, text=True)
    return out.stdout.splitlines()[1:]


@pytest.fixture(scope="module", params=list(SCENARIOS))
def files(request, tmp_path_factory):
    """(xarray's file, skyflock's file, the trajectory, the `skyflock run` folder)."""
    preset, sets = SCENARIOS[request.param]
    folder = tmp_path_factory.mktemp(request.param)
    traj = simulate(preset, sets)
    ours = save_trajectory(traj, folder / "ours.nc")
    theirs = folder / "xarray.nc"
    out = traj.copy()
    for name, var in out.data_vars.items():  # what save_trajectory did through xarray
        if var.dtype == bool:
            out[name] = var.astype(np.int8)
            out[name].attrs["skyflock_bool"] = 1
    out.to_netcdf(theirs, engine="h5netcdf")
    args = ["run", preset, "--quiet", "--out", str(folder / "run"),
            *[x for s in sets for x in ("--set", s)]]  # fmt: skip
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    return theirs, ours, traj, folder / "run"


@pytest.mark.skipif(NCDUMP is None, reason="ncdump not installed (Debian: netcdf-bin)")
def test_ncdump_reads_the_files_alike(files):
    theirs, ours, _, run = files
    for flags in ((), ("-s",)):  # the data, then the header with the storage attributes
        assert ncdump(ours, *flags) == ncdump(theirs, *flags)
        assert ncdump(run / "trajectory.nc", *flags) == ncdump(theirs, *flags)


def test_xarray_reads_the_files_alike(files):
    theirs, ours, _, run = files
    with xr.open_dataset(theirs, engine="h5netcdf") as a:
        for path in (ours, run / "trajectory.nc"):
            with xr.open_dataset(path, engine="h5netcdf") as b:
                assert a.identical(b)
                assert list(a.variables) == list(b.variables)


def test_the_command_gives_the_library_summary(files):
    """metrics.json of `skyflock run` (metrics streamed part by part) is summary(simulate())."""
    _, _, traj, run = files
    written = json.loads((run / "metrics.json").read_text())["summary"]
    assert written == json.loads(json.dumps(summary(traj)))


def test_the_command_loads_neither_xarray_nor_matplotlib(tmp_path):
    """`skyflock run` writes its files without xarray, pandas or dask (and draws the figure in
    a second process), nor scipy.linalg (numba's BLAS check); ``import skyflock`` loads none
    of them either."""
    code = (
        "import sys, skyflock\n"
        "heavy = ('xarray', 'pandas', 'dask', 'matplotlib', 'scipy.linalg')\n"
        "assert not [m for m in heavy if m in sys.modules]\n"
        "from skyflock.cli import app\n"
        f"try:\n    app(['run', 'tiny', '--quiet', '--out', {str(tmp_path)!r}])\n"
        "except SystemExit as e:\n    assert e.code in (0, None), e.code\n"
        "print('heavy:' + ','.join(m for m in heavy if m in sys.modules))\n"
        "import numba, numpy\n"  # numba's BLAS check deferred (kernel_cache), not lost
        "assert numba.njit(lambda a: numpy.dot(a, a))(numpy.ones(3)) == 3.0\n"
        "assert 'scipy.linalg' in sys.modules\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=600)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "heavy:"
    assert (tmp_path / "overview.png").stat().st_size > 10_000
