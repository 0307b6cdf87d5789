"""The scenario schema: one typed, versioned, validated description of a run.

Every field states its unit (SI) and allowed range. Unknown keys are errors.
Cross-field rules (whole numbers of steps, arena containing the placement) are checked
in :class:`Scenario` after the fields themselves.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    Field,
    SerializeAsAny,
    StrictInt,
    ValidationInfo,
    field_validator,
    model_validator,
)

from skyflock.config.controllers import (
    CONTROLLERS,
    ControllerConfig,
    RecordedController,
    Vasarhelyi,
    controller_model,
    is_outside,
)
from skyflock.config.rules import (
    check_classic,
    check_energy,
    check_faults,
    check_gps_stable,
    check_informed,
    check_obstacles,
    check_periodic,
    check_record_links,
    check_route,
    check_waypoint_box,
    check_whole_steps,
    placement_half_diagonal,
)
from skyflock.config.section import Section, _CrossError
from skyflock.config.units import to_ratio, to_watts

SCHEMA_VERSION = 1
GPS_NOISE_MIN = 1e-12  # m^2/s^2; below, the stationary GPS spread underflows to 0 (singular)


def _off_or_resolved(noise: float) -> float:
    """A GPS noise strength: 0 (off) or at least GPS_NOISE_MIN."""
    if 0 < noise < GPS_NOISE_MIN:
        raise ValueError(f"0 (no GPS error) or >= {GPS_NOISE_MIN:g} m^2/s^2")
    return noise


GpsNoise = Annotated[float, AfterValidator(_off_or_resolved)]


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
    gps_noise: GpsNoise = Field(
        0.005,
        ge=0,
        description="sigma_gps: noise strength of the GPS error process, in m^2/s^2 "
        "(the stationary variance of the velocity error per axis in the continuous limit); "
        "0 or at least 1e-12.",
    )
    gps_damping: float = Field(
        0.1, ge=1e-6, description="lambda: damping of the GPS error rate, in 1/s (>= 1e-6: "
        "below, the stationary spread that starts the process is lost to rounding).",
    )  # fmt: skip
    gps_spring: float = Field(
        0.005, ge=1e-9, description="k: weak spring pulling the GPS position error to 0, in "
        "1/s^2 (>= 1e-9, as gps_damping).",
    )  # fmt: skip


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
        ge=1e-12,
        le=1,
        description="sinr: interferers whose mean received power is below this fraction of the "
        "noise floor are left out (bounds the interference sum), 1e-12 to 1.",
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
    gps_noise_extra: GpsNoise = Field(
        0.0, ge=0, description="Added to sensing.gps_noise, in m^2/s^2; 0 or at least 1e-12."
    )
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

    dt: float = Field(0.01, ge=1e-6, le=1.0, description="Integration step, in s (1 us to 1 s).")
    duration: float = Field(600.0, gt=0, description="Simulated time, in s.")
    seed: StrictInt = Field(0, ge=0, description="Root seed: it determines the whole run.")
    record_interval: float = Field(1.0, gt=0, description="Time between recorded snapshots, in s.")
    dims: Literal[2, 3] = Field(2, description="Spatial dimensions.")
    record_energy: bool = Field(
        False,
        description="Add the Lyapunov energy H(t) = V(q) + 1/2 sum |p_i - p_r|^2 + U_gamma of an "
        "Olfati-Saber flock (olfati_saber, implicit_leaders) to the record, in m^2/s^2.",
    )
    record_links: Literal["none", "counts", "lists"] = Field(
        "none",
        description="Record the links the link model delivered at the last refresh before each "
        "record (the viewer's 'delivered' links, docs/viewer.md): counts, the senders each "
        "drone heard (4 bytes per drone and record); lists, also who (4 bytes more per "
        "delivered link and record). Needs a neighbour table: lossy or sinr links (or "
        "weather.link_loss > 0) with comms.max_age >= sensing.refresh_period.",
    )
    mode: Literal["realistic", "classic"] = Field(
        "realistic",
        description="realistic: the full agent model; classic: ideal discrete-time agents "
        "(the velocity becomes the command in one step, no inertia, acceleration or speed "
        "limit), as in Vicsek et al. 1995. classic requires comms.delay = 0, "
        "sensing.refresh_period = run.dt, sensing.gps_noise = 0, noise.outer = 0 and disk links.",
    )


class Reward(Section):
    """The learning environments' reward (skyflock.envs, docs/learning.md).

    form = "product" (the default): r_i = f_speed^w_speed f_coll^w_coll f_disc^w_disc
    f_wall^w_walls f_corr^w_corr + w_target_distance target_distance + w_arrival arrival,
    the factors in [0, 1] after the Vasarhelyi et al. 2018 fitness (a zero factor zeroes
    the step: flying fast, or straight into a wall, does not pay). form = "sum": r_i = the
    weighted sum of the terms. Then a drone's reward is (1 - shared) r_i + shared mean_j
    r_j. The simulator itself does not use this section.
    """

    form: Literal["product", "sum"] = Field(
        "product",
        description="product: the weights are exponents of the factors f in [0, 1] "
        "(f_speed = max(0, 1 - | |v| - v_flock | / v_flock), f_coll = 1 / (1 + drones closer "
        "than vehicle.collision_distance), f_disc = 0 alone else 1, f_wall = exp(-(d_out / "
        "10 m)^2), f_corr = (1 + mean cos) / 2), target terms added; sum: weighted sum.",
    )
    speed: float = Field(
        1.0,
        ge=-1e6,
        le=1e6,
        description="Weight of the speed term -| |v| - v_flock | / v_flock "
        "(v_flock: reward.preferred_speed); product form: >= 0.",
    )
    collisions: float = Field(
        1.0, ge=0, le=1e6, description="Weight of the collision term, per drone closer than "
        "vehicle.collision_distance.",
    )  # fmt: skip
    disconnection: float = Field(
        1.0, ge=0, le=1e6, description="Weight of the disconnection term (no flying drone "
        "within comms.range).",
    )  # fmt: skip
    walls: float = Field(
        1.0, ge=0, le=1e6, description="Weight of the walls term: sum form in 1/m (per m "
        "outside the wall), product form the exponent of f_wall.",
    )  # fmt: skip
    correlation: float = Field(
        1.0, ge=-1e6, le=1e6, description="Weight of the velocity correlation term (mean cosine "
        "with the drones within comms.range); product form: >= 0.",
    )  # fmt: skip
    target_distance: float = Field(
        0.0, ge=-1e6, le=1e6, description="Weight of the target distance term "
        "-|x - x_target| / arena.size (added in both forms).",
    )  # fmt: skip
    arrival: float = Field(
        0.0, ge=-1e6, le=1e6, description="Weight of the arrival term (1 within the mission's "
        "radius of the target; added in both forms).",
    )  # fmt: skip
    preferred_speed: float = Field(
        4.0, gt=0, le=100, description="v_flock of the speed term, in m/s."
    )
    shared: float = Field(
        0.0, ge=0, le=1, description="Team share of each drone's reward, in [0, 1] (1: one "
        "team reward).",
    )  # fmt: skip

    @model_validator(mode="after")
    def _exponents(self) -> Reward:
        if self.form == "product":
            for name in ("speed", "correlation"):
                if getattr(self, name) < 0:
                    allowed = ">= 0 with reward.form = 'product' (an exponent)"
                    raise _CrossError(f"reward.{name}", getattr(self, name), allowed)
        return self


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
    reward: Reward = Reward()

    @field_validator("controller", mode="before")
    @classmethod
    def _pick_controller(cls, value: Any, info: ValidationInfo) -> Any:
        if isinstance(value, ControllerConfig):
            return value
        if not isinstance(value, dict):
            raise _CrossError("controller", value, "a table with a 'name' key")
        context = info.context or {}
        if not context.get("code", True) and is_outside(value):  # reading a run: no import
            return RecordedController.of(value, context.get("recorded"))
        name, module = value.get("name", "vasarhelyi"), value.get("module")
        model = controller_model(value)
        if module or name not in CONTROLLERS:  # an installed or a named outside controller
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
        if run.record_links != "none":
            check_record_links(self)
        check_faults(self)  # also without faulty drones: the arrays are built all the same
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
