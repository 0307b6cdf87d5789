"""The interactive viewer: one self-contained HTML file per run (or two runs on one clock).

``payload`` turns a trajectory into the documented data (docs/viewer.md), ``page`` inlines it
with the script and style of ``static/`` into the page, ``serve`` serves a page on
127.0.0.1, ``sweep_task`` finds (or re-runs) one task of a sweep.
"""

from skyflock.viewer.page import write_page, write_viewer

__all__ = ["write_page", "write_viewer"]
