"""One set of font sizes for every skyflock figure, applied in a matplotlib rc context so
that a caller's own rcParams are left as they were."""

from __future__ import annotations

import functools

FONTS = {"font.size": 11, "axes.titlesize": 12, "legend.fontsize": 10}


def styled(func):
    """Run a drawing function under FONTS. A returned figure is drawn once inside the
    context, so artists matplotlib creates lazily (tick labels) get the same sizes."""

    @functools.wraps(func)
    def draw(*args, **kwargs):
        import matplotlib
        from matplotlib.figure import Figure

        with matplotlib.rc_context(FONTS):
            out = func(*args, **kwargs)
            if isinstance(out, Figure):
                out.canvas.draw()
        return out

    return draw
