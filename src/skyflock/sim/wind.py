"""Wind: a steady mean wind with power-law shear and a frozen Dryden gust field
(DESIGN section 2, step 8; MIL-F-8785C low-altitude model).

Mean wind at height h: W(h) = W_ref (h / h_ref)^alpha along the direction theta, horizontal.
h = weather.altitude (+ z in 3-D, at least 0.1 m).

Gusts. One frozen field per run, advected with the mean wind (Taylor's hypothesis):
the gust at position x and time t is G(s) with s = x . e_w - U t, where e_w is the mean
wind direction and U the mean wind speed at the flight altitude. G = (u, v, w) holds the
longitudinal (along e_w), lateral (horizontal, across) and vertical components, drawn once
on a grid in s with spacing ds by exact discrete updates:

  u: Gauss-Markov, R_u(xi) = sigma_u^2 exp(-xi / L_u);
  v, w: the Dryden second-order shaping filter (1 + sqrt(3) L s) / (1 + L s)^2, whose
        correlation is R(xi) = sigma^2 exp(-xi / L) (1 - xi / (2 L)).

Drones at the same along-wind coordinate feel the same gust, so nearby drones feel
correlated gusts; the field does not vary across the wind (a documented simplification).
The field is linearly interpolated between grid points.

Scales (MIL-F-8785C, h in ft, W20 the mean wind at 20 ft = 6.1 m):
sigma_w = 0.1 W20, sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4,
L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from skyflock import rng as streams
from skyflock.config.schema import Scenario
from skyflock.errors import ConfigError
from skyflock.geometry.jit import kernel
from skyflock.sim.state import Var

STATE = (Var("wind", ("N", "D"), np.float64, 0.0, "m/s, wind at each drone in the last step"),)

FOOT = 0.3048  # m
W20_HEIGHT = 6.1  # m (20 ft)
MAX_GRID = 20_000_000  # gust grid points


class Wind(NamedTuple):
    """Parameters of the wind stage, SI units."""

    dt: float  # s, integration step
    drag: float  # 1/s, k_drag: the push of the wind on the airframe
    speed: float  # m/s, mean wind at the reference height
    ux: float  # direction the wind blows towards (unit vector, x)
    uy: float  # (unit vector, y)
    ref_height: float  # m
    shear: float  # power-law exponent
    altitude: float  # m, height of z = 0 above ground
    advection: float  # m/s, speed the frozen gust field moves with
    gusts: np.ndarray  # (S, 3) m/s, frozen gust field (u, v, w) on a grid in s; S = 0: none
    gust_s0: float  # m, s of the first grid point
    gust_ds: float  # m, grid spacing


def params(sc: Scenario) -> Wind | None:
    """The :class:`Wind` of a scenario; None (the stage is left out) without wind or gusts."""
    w = sc.weather
    gusts, s0, ds = gust_field(sc)
    if w.wind_speed <= 0 and gusts.shape[0] == 0:
        return None
    return Wind(
        dt=sc.run.dt,
        drag=sc.vehicle.drag,
        speed=w.wind_speed,
        ux=float(np.cos(w.wind_direction)),
        uy=float(np.sin(w.wind_direction)),
        ref_height=w.reference_height,
        shear=w.shear_exponent,
        altitude=w.altitude,
        advection=mean_wind_speed(sc, w.altitude),
        gusts=gusts,
        gust_s0=s0,
        gust_ds=ds,
    )


def mean_wind_speed(sc: Scenario, height: float) -> float:
    """Mean wind speed (m/s) at ``height`` (m) by the power law."""
    w = sc.weather
    if w.shear_exponent == 0.0:
        return w.wind_speed
    return w.wind_speed * (max(height, 0.1) / w.reference_height) ** w.shear_exponent


def dryden_scales(altitude: float, w20: float) -> tuple[float, float, float, float, float, float]:
    """(sigma_u, sigma_v, sigma_w) in m/s and (L_u, L_v, L_w) in m at ``altitude`` (m).

    MIL-F-8785C low altitude (10 ft < h < 1000 ft); w20: mean wind speed at 6.1 m, m/s.
    """
    h_ft = altitude / FOOT
    base = 0.177 + 0.000823 * h_ft
    sigma_w = 0.1 * w20
    sigma_u = sigma_w / base**0.4
    length_u = altitude / base**1.2
    return sigma_u, sigma_u, sigma_w, length_u, length_u, altitude


def gauss_markov(gen, n: int, ds: float, length: float, sigma: float) -> np.ndarray:
    """n samples, spacing ds (m), of a stationary process with R = sigma^2 exp(-xi / L)."""
    rho = math.exp(-ds / length)
    noise = gen.standard_normal(n) * sigma * math.sqrt(1 - rho * rho)
    noise[0] = gen.standard_normal() * sigma
    return _ar1(noise, rho)


def dryden_lateral(gen, n: int, ds: float, length: float, sigma: float) -> np.ndarray:
    """n samples of R = sigma^2 exp(-xi/L)(1 - xi/(2L)), exact on the grid (state space).

    State x' = A x + b xi, A = [[0, 1], [-a^2, -2a]], b = (0, 1), a = 1/L, output
    y = (sigma / sqrt(a)) (a^2 x1 + sqrt(3) a x2). Stationary covariance P = diag(1/(4a^3),
    1/(4a)); one step is x <- Phi x + chol(P - Phi P Phi^T) xi with
    Phi = exp(-a ds) [[1 + a ds, ds], [-a^2 ds, 1 - a ds]].
    """
    a = 1.0 / length
    p = np.diag([1 / (4 * a**3), 1 / (4 * a)])
    e = math.exp(-a * ds)
    phi = e * np.array([[1 + a * ds, ds], [-a * a * ds, 1 - a * ds]])
    q = p - phi @ p @ phi.T
    chol = np.linalg.cholesky(q + 1e-300 * np.eye(2))
    kicks = gen.standard_normal((n, 2)) @ chol.T
    kicks[0] = gen.standard_normal(2) @ np.linalg.cholesky(p).T
    states = _linear_chain(kicks, phi)
    return (sigma / math.sqrt(a)) * (a * a * states[:, 0] + math.sqrt(3) * a * states[:, 1])


@kernel
def _ar1(noise, rho):
    out = np.empty_like(noise)
    out[0] = noise[0]
    for k in range(1, noise.shape[0]):
        out[k] = rho * out[k - 1] + noise[k]
    return out


@kernel
def _linear_chain(kicks, phi):
    out = np.empty_like(kicks)
    out[0] = kicks[0]
    for k in range(1, kicks.shape[0]):
        for r in range(2):
            out[k, r] = phi[r, 0] * out[k - 1, 0] + phi[r, 1] * out[k - 1, 1] + kicks[k, r]
    return out


def gust_field(sc: Scenario) -> tuple[np.ndarray, float, float]:
    """The frozen gust grid (S, 3) in m/s, its first coordinate s0 (m) and spacing ds (m).

    Empty (0, 3) without turbulence. The grid covers every s a drone can reach: the
    placement, plus (airframe speed + wind) * duration either way, plus the advection U T.
    """
    w = sc.weather
    if w.turbulence == "none":
        return np.zeros((0, 3)), 0.0, 1.0
    w20 = mean_wind_speed(sc, W20_HEIGHT)
    s_u, s_v, s_w, l_u, l_v, l_w = dryden_scales(w.altitude, w20)
    scale = w.turbulence_scale
    ds = min(1.0, min(l_u, l_v, l_w) / 20.0)
    speed = mean_wind_speed(sc, w.altitude)
    reach = sc.swarm.extent + (sc.vehicle.v_max + 2 * speed) * sc.run.duration + 100.0
    s0 = -reach - speed * sc.run.duration
    n = math.ceil((2 * reach + speed * sc.run.duration) / ds) + 2
    if n > MAX_GRID:
        raise ConfigError("weather.turbulence", w.turbulence,
                          f"'none' for this run: its gust grid needs {n} points "
                          f"(more than {MAX_GRID}); shorten run.duration")  # fmt: skip
    gen = streams.stream(sc.run.seed, "turbulence")
    field = np.stack([
        gauss_markov(gen, n, ds, l_u, s_u * scale),
        dryden_lateral(gen, n, ds, l_v, s_v * scale),
        dryden_lateral(gen, n, ds, l_w, s_w * scale),
    ], axis=1)  # fmt: skip
    return np.ascontiguousarray(field), s0, ds


@kernel(inline="always")
def wind_at(p, pos, t, out):
    """Wind (D,) in m/s at position pos (D,) in m and time t (s): mean wind with shear, plus
    gusts. ``p``: :class:`Wind`."""
    dim = pos.shape[0]
    height = p.altitude + (pos[2] if dim == 3 else 0.0)
    scale = 1.0
    if p.shear > 0.0:
        scale = (max(height, 0.1) / p.ref_height) ** p.shear
    out[0] = p.speed * p.ux * scale
    out[1] = p.speed * p.uy * scale
    if dim == 3:
        out[2] = 0.0
    n = p.gusts.shape[0]
    if n == 0:
        return
    s = pos[0] * p.ux + pos[1] * p.uy - p.advection * t
    f = (s - p.gust_s0) / p.gust_ds
    k = min(max(int(np.floor(f)), 0), n - 2)
    frac = min(max(f - k, 0.0), 1.0)
    g_u = (1.0 - frac) * p.gusts[k, 0] + frac * p.gusts[k + 1, 0]
    g_v = (1.0 - frac) * p.gusts[k, 1] + frac * p.gusts[k + 1, 1]
    out[0] += g_u * p.ux - g_v * p.uy
    out[1] += g_u * p.uy + g_v * p.ux
    if dim == 3:
        out[2] += (1.0 - frac) * p.gusts[k, 2] + frac * p.gusts[k + 1, 2]


@kernel
def apply_wind(p, st, k):
    """Stage of step k: the wind at every active drone into st.wind (N, D), and its push
    k_drag w dt into st.new_vel (N, D), both in m/s. ``p``: :class:`Wind`.

    The drag on the air-relative velocity is -k_drag (v - w); the autopilot's still-air
    feed-forward cancels -k_drag v (it cannot know w), which leaves +k_drag w.
    """
    n, dim = st.pos.shape
    t = k * p.dt
    for i in range(n):
        if st.active[i]:
            wind_at(p, st.pos[i], t, st.wind[i])
            for a in range(dim):
                st.new_vel[i, a] += p.drag * st.wind[i, a] * p.dt
