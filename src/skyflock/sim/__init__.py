"""The simulation core: state arrays, the step pipeline and ``run``.

Nothing here imports from a layer above (metrics, viz, experiments).
"""

from skyflock.kernel_cache import ensure_fresh

ensure_fresh()
