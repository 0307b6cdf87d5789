"""``skyflock view``: write a run's interactive viewer (one HTML file) and optionally serve it."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from skyflock.cli import files
from skyflock.errors import ConfigError, FileError

PortOption = Annotated[
    int | None,
    typer.Option(help="--serve: port on 127.0.0.1 (default 8000, or a free one if taken; 0: any)."),
]
OpenOption = Annotated[
    bool, typer.Option("--open/--no-open", help="--serve: open the page in a browser.")
]
EveryOption = Annotated[
    int | None,
    typer.Option(
        help="Keep every k-th record and the last (a smaller page); default: every record, "
        "or every k-th so that the page's arrays stay below 120 MB (the page says which)."
    ),
]


def view(
    runs: Annotated[
        list[Path],
        typer.Argument(help="A run folder or trajectory.nc; two of them play side by side."),
    ],
    out: Annotated[
        Path | None,
        typer.Option(help="The HTML file (default: RUN/view.html, RUN_A/view-vs-B.html)."),
    ] = None,
    serve: Annotated[bool, typer.Option(help="Serve the page on 127.0.0.1 until Ctrl-C.")] = False,
    port: PortOption = None,
    open_: OpenOption = True,
    every: EveryOption = None,
) -> None:
    """Write an interactive viewer of one run (or two on one clock): a self-contained
    view.html that works offline (docs/viewer.md)."""
    from skyflock.viewer.page import default_output, run_name, write_page
    from skyflock.viewer.payload import auto_every

    if len(runs) > 2:
        raise ConfigError("view", [str(r) for r in runs], "one or two runs")
    if every is not None and every < 1:
        raise ConfigError("--every", every, "an integer >= 1")
    target = out or default_output(runs)
    server = None
    if serve:  # a bad or taken port is refused before anything is written
        from skyflock.viewer.serve import open_server

        server = open_server(target, port)
    try:
        pairs = [(read(path), run_name(path)) for path in runs]
        page = write_page(pairs, target, every)
        for traj, name in pairs:
            kept = every or auto_every(*(traj.sizes[d] for d in ("time", "agent", "axis")))
            if kept > 1:
                typer.echo(f"{name}: every {kept}th record of {traj.sizes['time']} (and the last) "
                           "is in the page (--every 1 keeps all)")  # fmt: skip
        show(page, serve, port, open_, server)
    finally:
        if server is not None:
            server.server_close()


def read(path: Path):
    """The trajectory of a run folder (checked by ``files.read_run``), of a trajectory file,
    or of a killed run's folder (its records so far); a FileError names what is wrong."""
    from skyflock.record import load_trajectory

    if path.is_dir() and (path / "trajectory.nc").is_file():
        return files.read_run(path)
    if path.name == "trajectory.nc" and path.is_file():
        return files.read_run(path.parent)
    try:
        traj = load_trajectory(path)  # a killed run's folder or parts too
    except FileNotFoundError:
        raise FileError(path, "no such run folder or trajectory file") from None
    except files.UNREADABLE as exc:
        if path.is_dir():
            raise FileError(path, "holds no trajectory (not a folder written by `skyflock "
                            "run`)") from exc  # fmt: skip
        raise FileError(path, f"not a skyflock trajectory ({files.one_line(exc)})") from exc
    if any(v not in traj for v in files.TRAJECTORY_VARIABLES) or "scenario" not in traj.attrs:
        raise FileError(path, "not a skyflock trajectory (no positions or scenario)")
    return traj


def show(
    page: Path,
    serve: bool = False,
    port: int | None = None,
    open_browser: bool = True,
    server=None,
) -> None:
    """Print the page's path; with ``serve``, serve it until Ctrl-C (on ``server`` if
    given)."""
    typer.echo(f"view: {page}")
    if serve:
        from skyflock.viewer.serve import serve as serve_page

        serve_page(page, port, open_browser, echo=typer.echo, server=server)
