"""The viewer page: the template with its script, style and data inlined, in one HTML file.

The static files (``static/template.html``, ``viewer.css``, ``gl.js``, ``viewer.js``) are
package data; the page needs no network and no build step.
"""

from __future__ import annotations

import json
import re
from importlib import resources
from pathlib import Path

from skyflock.errors import ConfigError, FileError
from skyflock.record.atomic import write_atomic
from skyflock.viewer.payload import document, encode_run

TRAJECTORY = "trajectory.nc"
DATA_OPEN = '<script id="skyflock-data" type="application/json">'
SCRIPTS = ("gl.js", "viewer.js")  # inlined in this order


def static_text(name: str) -> str:
    """The text of a file in ``skyflock/viewer/static``."""
    return resources.files("skyflock.viewer").joinpath("static", name).read_text(encoding="utf-8")


def _script_safe(text: str) -> str:
    """Text that cannot close the <script> or <style> element it is inlined in."""
    return text.replace("</", "<\\/")


def render(doc: dict, title: str) -> str:
    """The HTML page of a viewer document (``payload.document``)."""
    from html import escape

    values = {
        "title": escape(title),
        "style": _script_safe(static_text("viewer.css")),
        "script": _script_safe("\n".join(static_text(name) for name in SCRIPTS)),
        "data": _script_safe(json.dumps(doc, separators=(",", ":"), allow_nan=False)),
    }
    # one pass, so that nothing inlined is searched for placeholders again
    return re.sub(r"\{\{(\w+)\}\}", lambda m: values[m.group(1)], static_text("template.html"))


def read_document(page: str | Path) -> dict:
    """The data object of a viewer page written by :func:`render` (``payload.unblob`` decodes
    its arrays)."""
    text = Path(page).read_text(encoding="utf-8")
    start = text.index(DATA_OPEN) + len(DATA_OPEN)
    return json.loads(text[start : text.index("</script>", start)])


def run_name(path: str | Path) -> str:
    """A run's label: its folder's name (for RUN/trajectory.nc too), else the file's stem."""
    path = Path(path).resolve()
    if path.is_dir():
        return path.name
    return path.parent.name if path.name == TRAJECTORY else path.stem


def default_output(paths: list[Path]) -> Path:
    """RUN/view.html for one run (beside a .nc file), RUN_A/view-vs-NAME_B.html for two."""
    first = Path(paths[0])
    folder = first if first.is_dir() else first.parent
    if len(paths) == 1:
        return folder / "view.html"
    return folder / f"view-vs-{run_name(paths[1])}.html"


def load(path: str | Path):
    """The trajectory of a run folder or a trajectory file (``record.load_trajectory``)."""
    from skyflock.record import load_trajectory

    path = Path(path)
    try:
        return load_trajectory(path / TRAJECTORY if (path / TRAJECTORY).is_file() else path)
    except FileNotFoundError:
        raise FileError(path, "no such run folder or trajectory file") from None


def write_page(runs: list[tuple[object, str]], out: str | Path, every: int | None = None) -> Path:
    """Write the viewer of one or two (trajectory, name) pairs to ``out``; returns the path."""
    if not 1 <= len(runs) <= 2:
        raise ConfigError("view", len(runs), "one or two runs")
    doc = document([encode_run(traj, name, every) for traj, name in runs])
    title = " vs ".join(name for _, name in runs)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    return write_atomic(out, render(doc, f"skyflock: {title}"))


def write_viewer(
    paths: list[str | Path], out: str | Path | None = None, every: int | None = None
) -> Path:
    """Write the viewer of one or two runs (folders or trajectory files); returns its path.

    ``out`` defaults to :func:`default_output`; ``every``: keep every k-th record and the
    last (None: all of them unless the page would be large, ``payload.auto_every``).
    """
    paths = [Path(p) for p in paths]
    if not 1 <= len(paths) <= 2:
        raise ConfigError("view", [str(p) for p in paths], "one or two runs")
    runs = [(load(p), run_name(p)) for p in paths]
    return write_page(runs, out or default_output(paths), every)
