"""Analysis: closed forms and numerical checks that do not need the simulator's time loop
(they may use its geometry kernels and its controllers' force laws). The experiments compare
them with simulation.

- ``stability``: the delayed agent pair with inertia and delayed friction (docs/stability.md).
- ``delay``: delay margins of first-order consensus and of the Olfati-Saber pair.
- ``lyapunov``: Algorithm 1 linearised about an alpha-lattice; the Lyapunov equation.
- ``poisson``: neighbours within range, the paper's Eq. 1 and the exact mean with borders.
- ``centroid``: the geometric median (against the centroid, the paper's Eq. 6).
"""
