"""The scenario schema: one typed, versioned, validated description of a run.

Every field states its unit (SI) and allowed range. Unknown keys are errors.
Cross-field rules (whole numbers of steps, arena containing the placement) are checked
in :class:`Scenario` after the fields themselves.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, ClassVar, Literal

import annotated_types
import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    SerializeAsAny,
    StrictInt,
    field_validator,
    model_validator,
)

SCHEMA_VERSION = 1


class Section(BaseModel):
    """Base of every config section: frozen, no unknown keys, no NaN or infinity."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


Pos = Annotated[float, Field(gt=0)]
NonNeg = Annotated[float, Field(ge=0)]


class Swarm(Section):
    """Who flies and where they start."""

    count: StrictInt = Field(100, gt=0, le=10_000_000, description="Number of drones N.")
    placement: Literal["square", "disc", "grid"] = Field(
        "square",
        description="Initial positions: uniform in a square (cube in 3-D) or a disc (ball), "
        "or a jittered grid, centred on the origin.",
    )
    extent: float = Field(
        200.0, gt=0, description="Side of the square/grid or diameter of the disc, in m."
    )
    min_separation: float = Field(
        5.0, ge=0, description="Smallest initial distance between two drones, in m."
    )
    speed: float = Field(1.0, ge=0, description="Initial speed of every drone, in m/s.")
    heading: Literal["random", "aligned"] = Field(
        "random", description="Initial velocity directions: uniform random or all along +x."
    )


class Obstacle(Section):
    """A round obstacle: a disc in 2-D; a ball or an infinite vertical cylinder in 3-D."""

    shape: Literal["sphere", "cylinder"] = Field(
        "sphere", description="sphere: a ball (a disc in 2-D); cylinder: vertical, unbounded in z."
    )
    centre: tuple[float, ...] = Field(
        ..., description="Centre, in m: run.dims coordinates (a cylinder takes x, y only)."
    )
    radius: float = Field(..., gt=0, description="Radius, in m.")


class Arena(Section):
    """Horizontal boundary of the flight area (walls act through shill agents) and obstacles."""

    shape: Literal["none", "square", "circle", "periodic"] = Field(
        "none",
        description="Arena shape; in 3-D the walls are vertical, z is unbounded. periodic: a "
        "square box [-size/2, size/2) in x and y that wraps around (no walls, minimum-image "
        "distances), as in Vicsek et al. 1995.",
    )
    size: float = Field(
        460.0, gt=0, description="Side of the square or box, or diameter of the circle, in m."
    )

    obstacles: tuple[Obstacle, ...] = Field(
        (),
        description="Round obstacles, sensed exactly by every drone; only the olfati_saber and "
        "implicit_leaders controllers avoid them (as beta-agents).",
    )

    @property
    def period(self) -> float:
        """Side of the periodic box in m, 0 unless the shape is periodic."""
        return self.size if self.shape == "periodic" else 0.0


class Sensing(Section):
    """Sensor refresh and the GPS error process (DESIGN section 2, steps 1 and 4)."""

    refresh_period: float = Field(
        0.2, gt=0, description="t_s: the view and command are recomputed every t_s, in s."
    )
    gps_noise: float = Field(
        0.005,
        ge=0,
        description="sigma_gps: noise strength of the GPS error process, in m^2/s^2 "
        "(the stationary variance of the velocity error per axis in the continuous limit).",
    )
    gps_damping: float = Field(
        0.1, gt=0, description="lambda: damping of the GPS error rate, in 1/s."
    )
    gps_spring: float = Field(
        0.005, gt=0, description="k: weak spring pulling the GPS position error to 0, in 1/s^2."
    )


class Comms(Section):
    """Inter-drone links (DESIGN section 2, steps 2 and 3)."""

    range: float = Field(100.0, gt=0, description="c_r: communication range, in m.")
    delay: float = Field(
        1.0, ge=0, description="t_del: age of neighbours' data when it is used, in s."
    )
    link: Literal["disk", "lossy", "sinr"] = Field(
        "disk",
        description="disk: link iff distance <= range; lossy: also dropped with probability "
        "loss_probability*(r/loss_range)^2 (capped at 1), one draw per link per refresh; "
        "sinr: within range, the link works iff its SINR >= sinr_threshold.",
    )
    loss_probability: float = Field(
        0.5, ge=0, le=1, description="p of the lossy link model (dimensionless)."
    )
    loss_range: float = Field(100.0, gt=0, description="r_loss of the lossy link model, in m.")
    tx_power: str = Field(
        "20 dBm", description="sinr: transmit power with its unit ('20 dBm', '100 mW', '0.1 W')."
    )
    noise_floor: str = Field(
        "-95 dBm", description="sinr: receiver noise power with its unit ('-95 dBm', 'W')."
    )
    sinr_threshold: str = Field(
        "10 dB", description="sinr: least SINR for a working link, with its unit ('10 dB', '10 x')."
    )
    frequency: float = Field(2.4e9, gt=1e6, le=1e12, description="sinr: carrier frequency, Hz.")
    path_loss: Literal["free_space", "log_distance"] = Field(
        "log_distance",
        description="sinr: free space (Friis, exponent 2) or log-distance from free space at "
        "1 m with path_loss_exponent; distances below 1 m count as 1 m.",
    )
    path_loss_exponent: float = Field(
        2.7, ge=1.5, le=6, description="sinr: log-distance path-loss exponent n."
    )
    fading: Literal["none", "rayleigh", "rician"] = Field(
        "rayleigh", description="sinr: small-scale fading of the signal, one draw per link per "
        "refresh (interference uses mean powers).",
    )  # fmt: skip
    rician_k: float = Field(
        5.0, ge=0, le=1000, description="sinr: Rician K-factor (linear; 0 is Rayleigh)."
    )
    mac: Literal["tdma", "csma", "aloha"] = Field(
        "tdma",
        description="sinr: medium access; each sensing.refresh_period is one frame. tdma: "
        "a frame of `slots` slots, drone i broadcasts once per frame in slot i mod slots; "
        "csma: each drone "
        "draws a start slot and a backoff and sends in the first slot from its start where "
        "it senses no carrier >= carrier_sense, else skips the frame; aloha: one shared slot "
        "(each drone sends with tx_probability). tdma and csma are half-duplex. Ignored by "
        "disk and lossy links, which have no interference.",
    )
    slots: StrictInt = Field(
        400,
        ge=1,
        le=100_000,
        description="sinr, tdma and csma: slots per frame, 1 to 100000 (400: slots of 0.5 ms "
        "in the default 0.2 s frame, a 50-byte state message at 2 Mbit/s with preamble and "
        "guard time). Ignored by aloha.",
    )
    carrier_sense: str = Field(
        "-82 dBm",
        description="sinr, csma: carrier-sense threshold with its unit ('-82 dBm', 'W'); a "
        "drone finds a slot busy when an earlier transmission in it reaches the drone with "
        "at least this mean power.",
    )
    tx_probability: float = Field(
        1.0,
        gt=0,
        le=1,
        description="sinr: chance that a drone takes part in a frame, in (0, 1] (aloha's "
        "transmit probability; tdma and csma drones skip the frame otherwise).",
    )
    max_age: float = Field(
        1.0,
        ge=0,
        le=3600,
        description="Lossy links (lossy, sinr, weather.link_loss > 0): a receiver keeps the "
        "last message of each neighbour and uses it until it was heard more than max_age "
        "ago, in s, 0 to 3600; the data are then comms.delay plus the time since reception "
        "old. Below sensing.refresh_period: only this refresh's messages (no table).",
    )
    interference_cutoff: float = Field(
        0.1,
        gt=0,
        le=1,
        description="sinr: interferers whose mean received power is below this fraction of the "
        "noise floor are left out (bounds the interference sum).",
    )

    @field_validator("tx_power", "noise_floor", "carrier_sense", mode="before")
    @classmethod
    def _power_unit(cls, value: Any) -> str:
        to_watts(value)
        return value

    @field_validator("sinr_threshold", mode="before")
    @classmethod
    def _ratio_unit(cls, value: Any) -> str:
        to_ratio(value)
        return value


POWER_UNITS = {"W": 1.0, "mW": 1e-3, "uW": 1e-6}


def _split_unit(value: Any, example: str) -> tuple[float, str]:
    """('20 dBm') -> (20.0, 'dBm'); a bare number or junk is an error naming an example."""
    parts = value.split() if isinstance(value, str) else []
    try:
        number = float(parts[0])
        if len(parts) != 2 or not math.isfinite(number):
            raise ValueError
    except (ValueError, IndexError):
        raise ValueError(f"a number and its unit as a string, e.g. '{example}'") from None
    return number, parts[1]


def to_watts(value: Any) -> float:
    """A power string ('20 dBm', '100 mW', '0.1 W') in W."""
    number, unit = _split_unit(value, "20 dBm")
    if unit == "dBm":
        return 1e-3 * 10 ** (number / 10)
    if unit not in POWER_UNITS or number <= 0:
        raise ValueError("a positive power in W, mW or uW, or any power in dBm, e.g. '20 dBm'")
    return number * POWER_UNITS[unit]


def to_ratio(value: Any) -> float:
    """A power ratio string ('10 dB' or '10 x') as a linear ratio."""
    number, unit = _split_unit(value, "10 dB")
    if unit == "dB":
        return 10 ** (number / 10)
    if unit != "x" or number <= 0:
        raise ValueError("a ratio in dB, or a positive linear ratio marked 'x', e.g. '10 dB'")
    return number


class Vehicle(Section):
    """Inertia and limits of one drone (DESIGN section 2, step 6)."""

    tau: float = Field(1.0, gt=0, description="Velocity time constant tau, in s.")
    a_max: float = Field(6.0, gt=0, description="Maximum acceleration magnitude, in m/s^2.")
    v_max: float = Field(12.0, gt=0, le=200, description="Maximum speed of the airframe, in m/s.")
    collision_distance: float = Field(
        3.0, gt=0, description="r_coll: two drones closer than this collide, in m."
    )
    collisions: Literal["count", "crash"] = Field(
        "count",
        description="count: collisions are only counted; crash: both drones of a colliding pair "
        "become inactive.",
    )
    preset: Literal["none", "zeng2019", "quad_1kg"] = Field(
        "none",
        description="Fills the power-model and battery fields not given explicitly "
        "(skyflock presets lists them).",
    )
    drag: float = Field(
        0.3, ge=0, description="k_drag: linear drag on the air-relative velocity, in 1/s."
    )
    integral_gain: float = Field(
        0.0,
        ge=0,
        description="k_i: integral action on the velocity error (rejects steady wind; "
        "anti-windup at a_max), in 1/s^2.",
    )
    power_model: Literal["none", "rotary_wing"] = Field(
        "none",
        description="none: no battery; rotary_wing: the battery drains by the Zeng, Xu and Zhang "
        "2019 power P(airspeed) / efficiency and an empty drone lands.",
    )
    profile_power: float = Field(79.86, gt=0, description="P0: blade profile power in hover, W.")
    induced_power: float = Field(88.63, gt=0, description="P_i: induced power in hover, in W.")
    tip_speed: float = Field(120.0, gt=0, description="U_tip: rotor blade tip speed, in m/s.")
    hover_induced_velocity: float = Field(
        4.03, gt=0, description="v0: mean rotor induced velocity in hover, in m/s."
    )
    fuselage_drag_ratio: float = Field(0.6, ge=0, description="d0: fuselage drag ratio.")
    air_density: float = Field(1.225, gt=0, description="rho: air density, in kg/m^3.")
    rotor_solidity: float = Field(0.05, gt=0, le=1, description="s: rotor solidity.")
    rotor_area: float = Field(0.503, gt=0, description="A: rotor disc area, in m^2.")
    efficiency: float = Field(
        1.0, gt=0, le=1, description="Battery-to-propulsion efficiency (battery power P / eff)."
    )
    battery_energy: float = Field(3.6e5, gt=0, description="Usable battery energy at start, in J.")
    battery_reserve: float = Field(
        0.0, ge=0, description="Energy at which a drone lands (leaves the flock), in J."
    )

    @model_validator(mode="after")
    def _battery(self) -> Vehicle:
        if self.battery_reserve >= self.battery_energy:
            raise _CrossError(
                "vehicle.battery_reserve",
                self.battery_reserve,
                f"< vehicle.battery_energy = {self.battery_energy} J",
            )
        return self


class Weather(Section):
    """Wind, turbulence and the weather's toll on sensors and links (DESIGN section 2, step 8)."""

    preset: Literal["none", "calm", "breeze", "windy", "storm", "rain"] = Field(
        "none",
        description="Fills the weather fields not given explicitly (skyflock presets lists them).",
    )
    wind_speed: float = Field(
        0.0, ge=0, le=60, description="Mean wind speed at reference_height, in m/s."
    )
    wind_direction: float = Field(
        0.0, ge=-2 * math.pi, le=2 * math.pi,
        description="Direction the wind blows towards, from +x counter-clockwise, in rad.",
    )  # fmt: skip
    reference_height: float = Field(
        6.1, gt=0, description="Height of the wind_speed measurement above ground, in m."
    )
    shear_exponent: float = Field(
        0.0, ge=0, le=1, description="Power-law shear: W(h) = W_ref (h / h_ref)^exponent."
    )
    altitude: float = Field(
        50.0,
        ge=3.048,
        le=304.8,
        description="Height of the plane z = 0 above ground, in m (the MIL-F-8785C low-altitude "
        "range 10-1000 ft); sets shear and turbulence scales.",
    )
    turbulence: Literal["none", "dryden"] = Field(
        "none", description="Gusts: none, or a frozen Dryden (MIL-F-8785C) field."
    )
    turbulence_scale: float = Field(
        1.0, ge=0, le=10, description="Multiplies the Dryden intensities (dimensionless)."
    )
    gps_noise_extra: float = Field(0.0, ge=0, description="Added to sensing.gps_noise, in m^2/s^2.")
    outer_noise_extra: float = Field(0.0, ge=0, description="Added to noise.outer, in m^2/s^3.")
    link_loss: float = Field(
        0.0, ge=0, le=1,
        description="Extra drop probability of every link per refresh (any link model).",
    )  # fmt: skip

    @property
    def active(self) -> bool:
        """True when the weather changes anything."""
        return (self.wind_speed > 0 or self.turbulence != "none" or self.gps_noise_extra > 0
                or self.outer_noise_extra > 0 or self.link_loss > 0)  # fmt: skip


class Faults(Section):
    """Actuator faults and their online estimation (DESIGN section 2, step 7)."""

    agents: tuple[StrictInt, ...] = Field(
        (), description="Indices of the faulty drones (0 .. swarm.count - 1)."
    )
    start: float = Field(0.0, ge=0, description="Time the faults switch on, in s.")
    additive: tuple[float, ...] = Field(
        (), description="alpha_f: additive fault, run.dims components in m/s^2 (empty: zero)."
    )
    multiplicative: float = Field(
        1.0, gt=0, le=10, description="beta_f: multiplicative fault (dimensionless, 1: none)."
    )
    estimator: Literal["none", "batch", "rls"] = Field(
        "none",
        description="Every drone estimates its own alpha_f and beta_f: none, batch least squares "
        "over a sliding window, or recursive least squares with forgetting.",
    )
    window: float = Field(10.0, gt=0, description="batch: length of the sliding window, in s.")
    forgetting: float = Field(
        0.998, gt=0.5, le=1, description="rls: forgetting factor per step (dimensionless)."
    )
    compensate: bool = Field(
        False, description="Send (a - alpha_hat) / beta_hat to the actuators (needs an estimator)."
    )
    min_excitation: float = Field(
        0.01,
        ge=0,
        description="Least variance of the commanded acceleration for an estimate, in (m/s^2)^2; "
        "below it the estimate is NaN (not identifiable).",
    )

    @property
    def active(self) -> bool:
        """True when faults are injected or estimated."""
        return bool(self.agents) or self.estimator != "none"


class Noise(Section):
    """Outer noise: velocity diffusion from the environment (DESIGN section 2, step 8)."""

    outer: float = Field(
        0.2,
        ge=0,
        description="sigma_out: v += sqrt(2*sigma_out*dt)*xi per axis, in m^2/s^3.",
    )


class Mission(Section):
    """What the flock is asked to do."""

    kind: Literal["none", "target", "waypoints", "random_waypoint"] = Field(
        "none",
        description="none: free flocking; target: fly to a fixed point and hold there; "
        "waypoints: track a target that flies the ordered list mission.waypoints; "
        "random_waypoint: track a target moving by the random waypoint model.",
    )
    target: tuple[float, ...] = Field(
        (0.0, 0.0), description="Target point, in m (2 or 3 coordinates, as run.dims)."
    )
    radius: float = Field(
        10.0, ge=0, description="R of the smooth cut-off s(x, R, d): speed is 0 within R, in m."
    )
    slowdown: float = Field(
        50.0, gt=0, description="d of s(x, R, d): width of the slow-down band, in m."
    )
    region_low: tuple[float, ...] = Field(
        (-200.0, -200.0), description="random_waypoint: lower corner of the waypoint box, in m."
    )
    region_high: tuple[float, ...] = Field(
        (200.0, 200.0), description="random_waypoint: upper corner of the waypoint box, in m."
    )
    start: tuple[float, ...] = Field(
        (),
        description="random_waypoint: the target's first waypoint, in m (run.dims coordinates; "
        "empty: drawn in the box like the others).",
    )
    speed_min: float = Field(1.0, gt=0, description="random_waypoint: slowest leg, in m/s.")
    speed_max: float = Field(2.0, gt=0, description="random_waypoint: fastest leg, in m/s.")
    pause: float = Field(
        0.0, ge=0, description="waypoints, random_waypoint: wait at each waypoint, in s."
    )
    waypoints: tuple[tuple[float, ...], ...] = Field(
        (),
        description="waypoints: the ordered route, in m (run.dims coordinates each); the target "
        "starts at the first and stays at the last.",
    )
    target_speed: float = Field(
        2.0, gt=0, description="waypoints: speed of the target along the route, in m/s."
    )
    known_by: Literal["all", "informed"] = Field(
        "all",
        description="Who knows the target: every drone (the paper's destination stored in "
        "memory) or only the informed drones (the others fly without a mission).",
    )
    informed_fraction: float = Field(
        0.1, ge=0, le=1, description="known_by = informed: fraction of informed drones."
    )
    informed_count: int | None = Field(
        None, ge=0, description="known_by = informed: number of informed drones (overrides "
        "informed_fraction).",
    )  # fmt: skip
    informed_selection: Literal["random", "index"] = Field(
        "random",
        description="known_by = informed: drawn at random (stream 'roles') or the first drones.",
    )

    @property
    def has_target(self) -> bool:
        """True when the mission has a (static or moving) target."""
        return self.kind != "none"


class Run(Section):
    """Time stepping, recording and randomness."""

    dt: float = Field(0.01, gt=0, le=1.0, description="Integration step, in s.")
    duration: float = Field(600.0, gt=0, description="Simulated time, in s.")
    seed: StrictInt = Field(0, ge=0, description="Root seed: it determines the whole run.")
    record_interval: float = Field(1.0, gt=0, description="Time between recorded snapshots, in s.")
    dims: Literal[2, 3] = Field(2, description="Spatial dimensions.")
    record_energy: bool = Field(
        False,
        description="Add the Lyapunov energy H(t) = V(q) + 1/2 sum |p_i - p_r|^2 + U_gamma of an "
        "Olfati-Saber flock (olfati_saber, implicit_leaders) to the record, in m^2/s^2.",
    )
    mode: Literal["realistic", "classic"] = Field(
        "realistic",
        description="realistic: the full agent model; classic: ideal discrete-time agents "
        "(the velocity becomes the command in one step, no inertia, acceleration or speed "
        "limit), as in Vicsek et al. 1995. classic requires comms.delay = 0, "
        "sensing.refresh_period = run.dt, sensing.gps_noise = 0, noise.outer = 0 and disk links.",
    )


class ControllerConfig(Section):
    """Base of every controller's parameters; ``name`` selects the controller.

    A controller's capabilities live on its parameter model (class attributes), not in
    lists elsewhere: ``output`` ("velocity": the kernel returns a desired velocity in m/s;
    "acceleration": in m/s^2, applied as v_d = v_meas + tau u), ``avoids_obstacles`` (it
    reads ``arena.obstacles``), ``interaction_range`` (m, the farthest neighbour it uses,
    which must be within ``comms.range``; None: any it hears) and ``check(scenario)`` for
    its own cross-field rules. Outside controllers subclass this model (docs/controllers.md).
    """

    output: ClassVar[Literal["velocity", "acceleration"]] = "velocity"
    avoids_obstacles: ClassVar[bool] = False

    name: str
    module: str | None = Field(
        None,
        description="An outside controller: a Python file ('my_flock.py') or an importable "
        "module ('package.module') that defines it; imported only when allowed (--plugin).",
    )

    @property
    def interaction_range(self) -> float | None:
        """The farthest neighbour the controller uses, in m (None: every one it hears)."""
        return None

    def check(self, scenario: Scenario) -> None:
        """Cross-field rules of this controller (raise a ConfigError-like _CrossError)."""


class Vasarhelyi(ControllerConfig):
    """Parameters of the Vásárhelyi et al. 2018 flocking model (Sci. Robot. 3:eaat3536)."""

    name: Literal["vasarhelyi"] = "vasarhelyi"
    v_flock: float = Field(4.0, gt=0, le=100, description="Preferred flocking speed, in m/s.")
    r0_rep: float = Field(25.0, gt=0, description="Repulsion range, in m.")
    p_rep: float = Field(0.13, ge=0, description="Repulsion gain, in 1/s.")
    v_rep_max: float = Field(10.0, gt=0, description="Cap on one pair's repulsion, in m/s.")
    r0_frict: float = Field(
        85.3, ge=0, description="Alignment (friction) range, an absolute distance, in m."
    )
    c_frict: float = Field(0.05, ge=0, description="Alignment gain C_frict (dimensionless).")
    v_frict: float = Field(0.63, ge=0, description="Velocity slack of alignment, in m/s.")
    p_frict: float = Field(3.2, gt=0, description="Braking-curve gain of alignment, in 1/s.")
    a_frict: float = Field(
        4.16, gt=0, description="Braking-curve acceleration of alignment, in m/s^2."
    )
    r0_shill: float = Field(0.3, ge=0, description="Wall (shill) slack distance, in m.")
    v_shill: float = Field(13.6, ge=0, description="Speed of the shill agents, in m/s.")
    p_shill: float = Field(3.55, gt=0, description="Braking-curve gain of walls, in 1/s.")
    a_shill: float = Field(3.02, gt=0, description="Braking-curve acceleration of walls, in m/s^2.")
    v_max: float = Field(6.0, gt=0, le=100, description="Cap on the desired speed, in m/s.")
    speed_limit: Literal["cap", "normalize"] = Field(
        "cap",
        description="cap: |v_d| <= v_max (2018 paper); normalize: |v_d| = the preferred speed "
        "(v_flock, times s(x, R, d) near a target; cap at v_max where that is 0), as the "
        "authors' reference code does.",
    )


class Viragh2014(ControllerConfig):
    """Virágh et al. 2014 self-propelled flocking (Bioinspir. Biomim. 9:025012), reconstructed.

    The paper's full text was not at hand: the terms are read from its abstract, later
    implementations of the model family and DESIGN section 3 (docs/model.md section 9e says
    which choice comes from where). With a mission target, self-propulsion points to it with
    speed v_flock s(x, R, d), as in ``vasarhelyi``. The defaults are round, untuned values;
    the ``viragh2014`` preset carries the parameters tuned by CMA-ES.
    """

    name: Literal["viragh2014"] = "viragh2014"
    v_flock: float = Field(4.0, gt=0, le=100, description="Self-propulsion speed, in m/s.")
    r0_rep: float = Field(28.0, gt=0, description="Repulsion range r0, in m.")
    p_rep: float = Field(0.2, ge=0, description="Repulsion gain D (linear half-spring), in 1/s.")
    r_rep_max: float = Field(
        20.0, gt=0, description="Cap on the compression r0 - r_ij of one pair, in m."
    )
    c_frict: float = Field(
        400.0,
        ge=0,
        description="C_f of the viscous-friction alignment C_f sum (v_j - v_i)/r^2, in m^2.",
    )
    r_frict_min: float = Field(
        20.0, gt=0, description="r_min: distances below it count as r_min in 1/r^2, in m."
    )
    r_frict_offset: float = Field(
        0.0,
        ge=0,
        description="Offset variant of the friction law: 1/max(r_min, r - offset)^2, in m "
        "(0: the plain 1/r^2 law).",
    )
    alignment_weight: float = Field(
        1.0, ge=0, le=1, description="Weight alpha of the friction (alignment) term, in [0, 1]."
    )
    wall_gain: float = Field(
        1.0,
        ge=0,
        description="C_w of the shill wall C_w s(delta, R_w - d_w, d_w)(v n_in - v_i) "
        "(dimensionless).",
    )
    wall_width: float = Field(
        60.0, gt=0, description="d_w: width of the band inside the wall where it acts, in m."
    )
    v_max: float = Field(6.0, gt=0, le=100, description="Cap on the desired speed, in m/s.")


class ViraghCTT(Viragh2014):
    """Virágh et al. 2014 collective target tracking, reconstructed (docs/model.md section 9e).

    No self-propulsion: each agent steers its own least-squares estimate c_i of the flock
    centre (Eq. 6: the mean of its own and its received neighbours' positions) towards the
    target, v0 s(|x_T - c_i|, R, d)(x_T - c_i)/|x_T - c_i| (Eq. 8 cut-off; R = mission.radius,
    d = mission.slowdown), weighted by beta; plus repulsion, the viscous-friction alignment
    (weighted by alpha), the shill walls at speed v0 and an optional shape term towards c_i.
    Agents that do not know the target (mission.known_by) follow through the friction term.
    """

    name: Literal["viragh_ctt"] = "viragh_ctt"
    v_flock: float = Field(
        2.0,
        gt=0,
        le=100,
        description="v0: tracking speed far from the target (times tracking_weight), in m/s.",
    )
    tracking_weight: float = Field(
        1.0, ge=0, le=1, description="Weight beta of the target-tracking term, in [0, 1]."
    )
    v_shape: float = Field(
        0.0, ge=0, description="Speed of the shape term towards c_i (0: off), in m/s."
    )
    r_shape: float = Field(
        30.0, ge=0, description="Distance to c_i within which the shape term is 0, in m."
    )
    shape_width: float = Field(
        20.0, gt=0, description="Width of the shape term's cut-off band, in m."
    )


class OlfatiSaber(ControllerConfig):
    """Parameters of Olfati-Saber 2006 flocking (IEEE TAC 51(3):401-420, Algorithms 1 and 2).

    The gamma (navigational) term acts only with a mission target; without one this is
    Algorithm 1. Alpha-lattice values follow the paper's simulations (a = b = 5, eps = 0.1,
    h = 0.2, d = 7 m, r = 1.2 d).
    """

    output: ClassVar[Literal["velocity", "acceleration"]] = "acceleration"
    avoids_obstacles: ClassVar[bool] = True

    name: Literal["olfati_saber"] = "olfati_saber"
    a: float = Field(5.0, gt=0, description="Action function parameter a, in m/s^2.")
    b: float = Field(5.0, gt=0, description="Action function parameter b (b >= a), in m/s^2.")
    epsilon: float = Field(0.1, gt=0, lt=1, description="sigma-norm parameter (dimensionless).")
    h: float = Field(0.2, gt=0, lt=1, description="Bump function plateau h (dimensionless).")
    d: float = Field(7.0, gt=0, description="Desired inter-agent distance d, in m.")
    r: float = Field(8.4, gt=0, description="Interaction range r > d, in m (1.2 d in the paper).")
    c1: float = Field(0.2, ge=0, description="Navigational position gain c1, in 1/s^2.")
    c2: float | None = Field(
        None, ge=0, description="Navigational velocity gain c2, in 1/s (default 2 sqrt(c1))."
    )
    gamma: Literal["linear", "bounded"] = Field(
        "linear",
        description="Navigational feedback: -c1 (q - q_r) (linear) or -c1 sigma_1(q - q_r) "
        "(bounded, sigma_1(z) = z / sqrt(1 + |z|^2)).",
    )
    alignment_weight: float = Field(
        1.0, ge=0, le=1, description="Weight alpha of velocity consensus, in [0, 1]."
    )
    c1_beta: float = Field(
        10.0, ge=0, description="Obstacle (beta-agent) repulsion gain c1_beta, in m/s^2."
    )
    c2_beta: float | None = Field(
        None, ge=0, description="Obstacle damping gain c2_beta, in 1/s (default 2 sqrt(c1_beta))."
    )
    d_beta: float | None = Field(
        None, gt=0, description="Obstacle clearance d', in m (default 0.6 d); sensed within 1.2 d'."
    )
    tracking_weight: float = Field(
        1.0, ge=0, le=1, description="Weight beta of the navigational (gamma) term, in [0, 1]."
    )

    @model_validator(mode="after")
    def _lattice(self) -> OlfatiSaber:
        if self.b < self.a:
            raise _CrossError("controller.b", self.b, f">= controller.a = {self.a}")
        if self.r <= self.d:
            raise _CrossError("controller.r", self.r, f"> controller.d = {self.d} m")
        return self

    @property
    def interaction_range(self) -> float:
        """r, in m."""
        return self.r

    @property
    def velocity_gain(self) -> float:
        """c2, defaulting to 2 sqrt(c1) (critical damping of the gamma term)."""
        return self.c2 if self.c2 is not None else 2.0 * math.sqrt(self.c1)

    @property
    def obstacle_damping(self) -> float:
        """c2_beta, defaulting to 2 sqrt(c1_beta)."""
        return self.c2_beta if self.c2_beta is not None else 2.0 * math.sqrt(self.c1_beta)

    @property
    def obstacle_clearance(self) -> float:
        """d' in m, defaulting to 0.6 d (Olfati-Saber 2006, Sec. VIII)."""
        return self.d_beta if self.d_beta is not None else 0.6 * self.d


class ImplicitLeaders(OlfatiSaber):
    """Multiple implicit leaders (Su, Wang and Lin 2009, IEEE TAC 54(2):293-307).

    Every agent runs the Olfati-Saber alpha-lattice and consensus terms; only the informed
    agents add the navigational (gamma) term towards their group's target. Messages carry
    position and velocity only, so nothing marks an informed agent to the others.
    """

    name: Literal["implicit_leaders"] = "implicit_leaders"
    informed_fraction: float = Field(
        0.1, ge=0, le=1, description="Fraction of informed agents (used when no count is given)."
    )
    informed_count: int | None = Field(
        None, ge=0, description="Number of informed agents, a count (overrides informed_fraction)."
    )
    selection: Literal["random", "index"] = Field(
        "random", description="Informed agents drawn at random (stream 'roles') or the first ones."
    )
    leader_targets: tuple[tuple[float, ...], ...] = Field(
        (),
        description="Targets of the leader groups, in m; informed agents are dealt to the groups "
        "in turn. Empty: every informed agent tracks mission.target.",
    )

    def check(self, scenario: Scenario) -> None:
        check_leaders(scenario)


class Reynolds(ControllerConfig):
    """Reynolds 1987 boids (separation, alignment, cohesion) as a desired-velocity law."""

    name: Literal["reynolds"] = "reynolds"
    r_sep: float = Field(15.0, gt=0, description="Separation radius, in m.")
    r_align: float = Field(25.0, gt=0, description="Alignment radius, in m.")
    r_coh: float = Field(40.0, gt=0, description="Cohesion radius, in m.")
    k_sep: float = Field(20.0, ge=0, description="Separation gain, in m/s.")
    w_align: float = Field(0.5, ge=0, le=1, description="Alignment weight (dimensionless).")
    w_coh: float = Field(0.02, ge=0, description="Cohesion gain, in 1/s.")
    k_target: float = Field(2.0, ge=0, description="Speed of target seeking, in m/s.")
    v_min: float = Field(1.0, ge=0, description="Lowest desired speed (cruise), in m/s.")
    v_max: float = Field(5.0, gt=0, le=100, description="Highest desired speed, in m/s.")

    @model_validator(mode="after")
    def _speeds(self) -> Reynolds:
        if self.v_min > self.v_max:
            raise _CrossError("controller.v_min", self.v_min, f"<= controller.v_max = {self.v_max}")
        return self


class Vicsek(ControllerConfig):
    """Vicsek et al. 1995 (Phys. Rev. Lett. 75:1226) in the realistic agent model."""

    name: Literal["vicsek"] = "vicsek"
    v0: float = Field(2.0, gt=0, le=100, description="Constant desired speed, in m/s.")
    eta: float = Field(
        0.0,
        ge=0,
        le=2 * math.pi,
        description="Width of the uniform heading noise, [-eta/2, eta/2], in rad.",
    )


CONTROLLERS: dict[str, type[ControllerConfig]] = {
    "vicsek": Vicsek,
    "reynolds": Reynolds,
    "vasarhelyi": Vasarhelyi,
    "viragh2014": Viragh2014,
    "viragh_ctt": ViraghCTT,
    "olfati_saber": OlfatiSaber,
    "implicit_leaders": ImplicitLeaders,
}


class Scenario(Section):
    """A complete run description (schema version 1)."""

    version: Literal[1] = Field(SCHEMA_VERSION, description="Schema version.")
    swarm: Swarm = Swarm()
    arena: Arena = Arena()
    sensing: Sensing = Sensing()
    comms: Comms = Comms()
    vehicle: Vehicle = Vehicle()
    weather: Weather = Weather()
    faults: Faults = Faults()
    noise: Noise = Noise()
    controller: SerializeAsAny[ControllerConfig] = Vasarhelyi()
    mission: Mission = Mission()
    run: Run = Run()

    @field_validator("controller", mode="before")
    @classmethod
    def _pick_controller(cls, value: Any) -> Any:
        if isinstance(value, ControllerConfig):
            return value
        if not isinstance(value, dict):
            raise _CrossError("controller", value, "a table with a 'name' key")
        name, module = value.get("name", "vasarhelyi"), value.get("module")
        model = None if module else CONTROLLERS.get(name)
        if model is None:  # an installed or a named outside controller (skyflock.plugins)
            from skyflock import plugins

            model = plugins.module_for(name, module).Params
            own = model.model_fields["name"].default
            if "name" not in value:
                value = {**value, "name": own}
            elif own != name:
                raise _CrossError("controller.name", name, f"{own!r}, the controller that "
                                  f"{module or 'the installed module'} defines")  # fmt: skip
        return model.model_validate(value)

    @model_validator(mode="after")
    def _cross_checks(self) -> Scenario:
        run = self.run
        check_whole_steps("sensing.refresh_period", self.sensing.refresh_period, run.dt)
        check_whole_steps("comms.delay", self.comms.delay, run.dt, minimum=0)
        check_whole_steps("run.record_interval", run.record_interval, run.dt)
        check_whole_steps("run.duration", run.duration, run.dt)
        check_whole_steps("run.duration", run.duration, run.record_interval, "run.record_interval")
        if self.comms.delay > run.duration:
            raise _CrossError(
                "comms.delay", self.comms.delay, f"<= run.duration = {run.duration} s"
            )
        if run.mode == "classic":
            check_classic(self)
        elif run.dt > self.vehicle.tau:
            raise _CrossError(
                "run.dt", run.dt, f"<= vehicle.tau = {self.vehicle.tau} s (stable inertia update)"
            )
        check_gps_stable(self.sensing)
        self.controller.check(self)
        reach = self.controller.interaction_range
        if reach is not None and reach > self.comms.range:
            raise _CrossError(
                "controller.r", reach, f"<= comms.range = {self.comms.range} m (who can be heard)"
            )
        if self.mission.kind == "random_waypoint":
            check_waypoint_box(self.mission, run.dims)
        if self.mission.kind == "waypoints":
            check_route(self.mission, run.dims)
        if self.mission.known_by == "informed":
            check_informed(self)
        if self.mission.kind == "target" and len(self.mission.target) != run.dims:
            raise _CrossError(
                "mission.target", self.mission.target, f"{self.run.dims} coordinates (run.dims)"
            )
        if self.arena.shape == "periodic":
            check_periodic(self)
        if self.arena.obstacles:
            check_obstacles(self)
        if run.record_energy:
            check_energy(self)
        if self.faults.active:
            check_faults(self)
        half_reach = placement_half_diagonal(self.swarm.placement, self.swarm.extent)
        if self.arena.shape in ("square", "periodic") and self.swarm.extent > self.arena.size:
            raise _CrossError(
                "arena.size",
                self.arena.size,
                f">= swarm.extent = {self.swarm.extent} m (the placement must fit inside)",
            )
        if self.arena.shape == "circle" and 2 * half_reach > self.arena.size:
            raise _CrossError(
                "arena.size",
                self.arena.size,
                f">= {2 * half_reach:.6g} m, the diameter that holds the "
                f"{self.swarm.placement} placement of extent {self.swarm.extent} m",
            )
        return self

    @property
    def gps_noise(self) -> float:
        """sigma_gps in use: sensing.gps_noise plus the weather's extra, in m^2/s^2."""
        return self.sensing.gps_noise + self.weather.gps_noise_extra

    @property
    def outer_noise(self) -> float:
        """sigma_out in use: noise.outer plus the weather's extra, in m^2/s^3."""
        return self.noise.outer + self.weather.outer_noise_extra

    @property
    def steps(self) -> int:
        """Number of integration steps."""
        return round(self.run.duration / self.run.dt)


class _CrossError(ValueError):
    """A cross-field rule failed; carries the field path for the error message."""

    def __init__(self, field: str, value: object, allowed: str):
        self.field, self.value, self.allowed = field, value, allowed
        super().__init__(f"{field}: got {value!r}; allowed: {allowed}")


def check_leaders(sc: Scenario) -> None:
    """Informed agents need somewhere to go, in the run's dimensions."""
    c = sc.controller
    if not c.leader_targets and not sc.mission.has_target:
        raise _CrossError(
            "controller.leader_targets",
            c.leader_targets,
            "at least one target, or a mission with a target",
        )
    for point in c.leader_targets:
        if len(point) != sc.run.dims:
            raise _CrossError(
                "controller.leader_targets", point, f"{sc.run.dims} coordinates (run.dims)"
            )
    if c.informed_count is not None and c.informed_count > sc.swarm.count:
        raise _CrossError(
            "controller.informed_count", c.informed_count, f"<= swarm.count = {sc.swarm.count}"
        )


def check_classic(sc: Scenario) -> None:
    """The classic (ideal, discrete-time) mode has no delay, sensor lag or noise sources."""
    if sc.weather.active:
        raise _CrossError("weather", sc.weather.preset, "no weather in run.mode = 'classic'")
    rules = (
        ("comms.delay", sc.comms.delay, sc.comms.delay == 0, "0"),
        ("sensing.refresh_period", sc.sensing.refresh_period,
         math.isclose(sc.sensing.refresh_period, sc.run.dt), f"run.dt = {sc.run.dt} s"),
        ("sensing.gps_noise", sc.sensing.gps_noise, sc.sensing.gps_noise == 0, "0"),
        ("noise.outer", sc.noise.outer, sc.noise.outer == 0, "0"),
        ("comms.link", sc.comms.link, sc.comms.link == "disk", "'disk'"),
    )  # fmt: skip
    for field, value, ok, allowed in rules:
        if not ok:
            raise _CrossError(field, value, f"{allowed} in run.mode = 'classic'")


def check_periodic(sc: Scenario) -> None:
    """Minimum-image distances need ranges below half the box; a torus has no target."""
    half = 0.5 * sc.arena.size
    if sc.comms.range >= half:
        raise _CrossError(
            "comms.range", sc.comms.range, f"< arena.size / 2 = {half} m in a periodic arena"
        )
    if sc.mission.has_target:
        raise _CrossError("mission.kind", sc.mission.kind, "'none' in a periodic arena")


def check_faults(sc: Scenario) -> None:
    """Faulty drones exist, the fault has the run's dimensions, the window whole steps."""
    f = sc.faults
    for agent in f.agents:
        if not 0 <= agent < sc.swarm.count:
            raise _CrossError("faults.agents", agent, f"0 .. {sc.swarm.count - 1} (swarm.count)")
    if f.additive and len(f.additive) != sc.run.dims:
        raise _CrossError("faults.additive", f.additive, f"{sc.run.dims} components (run.dims)")
    if f.compensate and f.estimator == "none":
        raise _CrossError("faults.compensate", True, "false, or an estimator ('batch', 'rls')")
    if f.estimator == "batch":
        check_whole_steps("faults.window", f.window, sc.run.dt)
        if round(f.window / sc.run.dt) < 2:
            raise _CrossError("faults.window", f.window, f">= 2 steps of run.dt = {sc.run.dt} s")


def check_energy(sc: Scenario) -> None:
    """H(t) is the Olfati-Saber lattice energy, for one static target or none."""
    if not isinstance(sc.controller, OlfatiSaber):
        raise _CrossError(
            "run.record_energy", True, f"false with controller {sc.controller.name!r} (H is "
            "defined for the Olfati-Saber family: olfati_saber, implicit_leaders)",
        )  # fmt: skip
    if sc.mission.kind not in ("none", "target"):
        raise _CrossError("run.record_energy", True, "false with a moving target")
    if isinstance(sc.controller, ImplicitLeaders) and sc.controller.leader_targets:
        raise _CrossError("run.record_energy", True, "false with controller.leader_targets")


def check_obstacles(sc: Scenario) -> None:
    """Obstacles need a controller that avoids them, and centres in the run's dimensions."""
    if not sc.controller.avoids_obstacles:
        avoiders = [name for name, m in CONTROLLERS.items() if m.avoids_obstacles]
        raise _CrossError(
            "arena.obstacles",
            f"{len(sc.arena.obstacles)} obstacle(s)",
            f"none with controller {sc.controller.name!r} (obstacles are avoided by: "
            f"{', '.join(avoiders)})",
        )
    if sc.arena.shape == "periodic":
        raise _CrossError("arena.obstacles", "obstacles", "none in a periodic arena")
    for k, ob in enumerate(sc.arena.obstacles):
        want = 2 if ob.shape == "cylinder" else sc.run.dims
        if len(ob.centre) != want:
            raise _CrossError(
                f"arena.obstacles[{k}].centre", ob.centre, f"{want} coordinates for a {ob.shape}"
            )


def check_route(mission: Mission, dims: int) -> None:
    """A waypoint route needs at least one point, each in the run's dimensions."""
    if not mission.waypoints:
        raise _CrossError("mission.waypoints", mission.waypoints, "at least one point")
    for point in mission.waypoints:
        if len(point) != dims:
            raise _CrossError("mission.waypoints", point, f"{dims} coordinates (run.dims)")


def check_informed(sc: Scenario) -> None:
    """Informed-only targets need a target, a count that fits, and not implicit_leaders."""
    m = sc.mission
    if not m.has_target:
        raise _CrossError("mission.known_by", m.known_by, "'all' when mission.kind = 'none'")
    if isinstance(sc.controller, ImplicitLeaders):
        raise _CrossError(
            "mission.known_by",
            m.known_by,
            "'all' with implicit_leaders (its informed agents are set by controller.informed_*)",
        )
    if m.informed_count is not None and m.informed_count > sc.swarm.count:
        raise _CrossError(
            "mission.informed_count", m.informed_count, f"<= swarm.count = {sc.swarm.count}"
        )


def check_waypoint_box(mission: Mission, dims: int) -> None:
    """The random waypoint box and speed range must make sense."""
    for name in ("region_low", "region_high"):
        if len(getattr(mission, name)) != dims:
            raise _CrossError(f"mission.{name}", getattr(mission, name), f"{dims} coordinates")
    if any(lo >= hi for lo, hi in zip(mission.region_low, mission.region_high, strict=True)):
        raise _CrossError("mission.region_high", mission.region_high, "> mission.region_low")
    if mission.speed_min > mission.speed_max:
        raise _CrossError(
            "mission.speed_min", mission.speed_min, f"<= mission.speed_max = {mission.speed_max}"
        )
    if mission.start and len(mission.start) != dims:
        raise _CrossError("mission.start", mission.start, f"{dims} coordinates or empty")


def placement_half_diagonal(placement: str, extent: float) -> float:
    """Largest horizontal distance from the centre to a placed drone, in m."""
    return extent / 2 if placement == "disc" else extent * math.sqrt(2) / 2


def bounds(info) -> list[tuple[str, float]]:
    """The (symbol, limit) pairs of a field's gt/ge/lt/le constraints, e.g. [(">", 0)]."""
    kinds = ((annotated_types.Gt, "gt", ">"), (annotated_types.Ge, "ge", ">="),
             (annotated_types.Lt, "lt", "<"), (annotated_types.Le, "le", "<="))  # fmt: skip
    return [(sym, getattr(m, attr)) for kind, attr, sym in kinds for m in info.metadata
            if isinstance(m, kind)]  # fmt: skip


def gps_transition(h: float, damping: float, spring: float) -> np.ndarray:
    """A of one GPS error step [err, rate] <- A [err, rate] + b xi (DESIGN section 2 step 4)."""
    return np.array(
        [[1.0 - spring * h * h, h * (1.0 - damping * h)], [-spring * h, 1.0 - damping * h]]
    )


def check_gps_stable(sensing: Sensing) -> None:
    """Raise unless the discrete GPS error process (stepped every t_s) is stable."""
    h, lam, k = sensing.refresh_period, sensing.gps_damping, sensing.gps_spring
    if np.abs(np.linalg.eigvals(gps_transition(h, lam, k))).max() >= 1.0:
        raise _CrossError(
            "sensing.gps_damping",
            lam,
            f"a value for which the GPS error process is stable at refresh_period = {h} s "
            f"(roughly gps_damping * refresh_period < 2 and gps_spring * refresh_period^2 "
            f"small)",
        )


def check_whole_steps(
    field: str, value: float, dt: float, unit: str = "run.dt", minimum: int = 1
) -> None:
    """Raise unless ``value`` is a whole number (>= ``minimum``) of steps of length ``dt``."""
    steps = value / dt
    if abs(steps - round(steps)) > 1e-6 or round(steps) < minimum:
        least = ", at least one" if minimum else ""
        raise _CrossError(field, value, f"a whole multiple of {unit} = {dt} s{least}")
