"""Draw overview.png in a second process, so that ``skyflock run`` does not wait for
matplotlib (about a second of imports and drawing) on its own core.

``Drawer()`` starts ``python -m skyflock.viz.drawer`` at once (``skyflock run`` starts it first
thing, :func:`prestart`, and its runner takes it, :func:`take`). The child imports matplotlib
and the figure code while the run goes (and, if nothing has arrived yet, does the first
drawing's one-off work: ``viz.overview.warm_up``), then reads one pickled
``(OverviewData, path)`` from its stdin, draws it (``viz.overview.draw_overview``), writes
the PNG atomically and exits; on an empty stdin (the command failed) it exits without
drawing.
The scenario travels as plain data (``scene``): the figure reads only a few of its fields,
and an outside controller's parameter model need not be importable in the child.
"""

from __future__ import annotations

import json
import os
import pickle
import select
import subprocess
import sys
import threading
from pathlib import Path
from types import SimpleNamespace

import skyflock

CHILD = ["-m", "skyflock.viz.drawer"]  # the drawing process's arguments to python
OS_ERROR = 3  # its exit code when writing failed with an OSError (a full disk); its last
# line on stderr is then "errno strerror"


def scene(sc) -> dict:
    """The scenario as plain data (nested dicts and lists), for the drawing process."""
    return json.loads(sc.model_dump_json())


def _namespace(value):
    if isinstance(value, dict):
        return SimpleNamespace(**{k: _namespace(v) for k, v in value.items()})
    if isinstance(value, list):
        return [_namespace(v) for v in value]
    return value


class Drawer:
    """The drawing process of one run's overview (see the module docstring)."""

    def __init__(self):
        src = str(Path(skyflock.__file__).resolve().parents[1])  # the same skyflock
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(
            [src, *filter(None, [os.environ.get("PYTHONPATH")])])}  # fmt: skip
        self.proc = subprocess.Popen([sys.executable, *CHILD], env=env,
                                     stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.PIPE)  # fmt: skip
        self.sent = False

    def draw(self, data, path: Path) -> None:
        """Send the figure's data (``viz.figure_data.OverviewData``) and its file; returns
        at once (:meth:`wait` for the file)."""
        payload = pickle.dumps((data._replace(sc=scene(data.sc)), str(path)))
        # written from a thread: the child may still be importing, and a pipe holds 64 KiB
        self.writer = threading.Thread(target=self._send, args=(payload,), daemon=True)
        self.writer.start()
        self.sent = True

    def _send(self, payload: bytes) -> None:
        try:
            self.proc.stdin.write(payload)
            self.proc.stdin.close()
        except BrokenPipeError:  # the child died: wait() reports why
            pass

    def wait(self) -> None:
        """Wait for the file. The child's OSError (a full disk: the user's to fix) is raised
        again here, as an OSError with its errno; any other failure is a RuntimeError with
        the child's message."""
        self.writer.join()
        err = self.proc.stderr.read().decode(errors="replace")
        self.proc.stderr.close()
        code = self.proc.wait()
        if code == OS_ERROR:
            number, _, message = err.rstrip().splitlines()[-1].partition(" ")
            raise OSError(int(number), message)
        if code != 0:
            raise RuntimeError(f"drawing the overview failed:\n{err}")

    def close(self) -> None:
        """End the child without a drawing if none was sent (the run failed)."""
        if not self.sent and self.proc.poll() is None:
            self.proc.stdin.close()
            self.proc.wait()
        for pipe in (self.proc.stdin, self.proc.stderr):
            if pipe is not None and not pipe.closed:
                pipe.close()


_READY: Drawer | None = None  # started by prestart, not yet taken by a run


def prestart() -> None:
    """Start the drawing process now, for the next run of this process to :func:`take`."""
    global _READY
    if _READY is None or _READY.proc.poll() is not None:
        _READY = Drawer()


def take() -> Drawer:
    """The prestarted drawing process (a new one if there is none)."""
    global _READY
    drawer, _READY = _READY, None
    return drawer if drawer is not None and drawer.proc.poll() is None else Drawer()


def main() -> None:  # pragma: no cover (run in the child process)
    """The child: import the figure code, then draw what the parent sends (nothing on EOF)."""
    import matplotlib

    from skyflock.record.atomic import atomic_path
    from skyflock.viz.overview import draw_overview, warm_up
    from skyflock.viz.style import FONTS

    if not select.select([sys.stdin], [], [], 0)[0]:  # the run goes on: time to spare
        with matplotlib.rc_context(FONTS):
            warm_up()
    payload = sys.stdin.buffer.read()
    if not payload:
        return
    data, path = pickle.loads(payload)
    try:
        with atomic_path(path, keep_suffix=True) as tmp, matplotlib.rc_context(FONTS):
            # drawn once, by savefig (``styled`` would draw it again for its caller)
            draw_overview.__wrapped__(data._replace(sc=_namespace(data.sc)), tmp)
    except OSError as exc:
        if not exc.errno:
            raise
        print(f"{exc.errno} {exc.strerror}", file=sys.stderr)  # for Drawer.wait
        sys.exit(OS_ERROR)


if __name__ == "__main__":  # pragma: no cover
    main()
