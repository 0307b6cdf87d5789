"""Analysis: closed forms and numerical checks that do not need the simulator.

``stability``: the delayed agent pair with inertia and delayed friction (docs/stability.md).
"""
