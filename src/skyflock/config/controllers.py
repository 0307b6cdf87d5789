"""Controller parameter models: one pydantic model per controller, with its capabilities.

Built-in controllers are listed in ``CONTROLLERS``; outside ones are found by
``skyflock.plugins`` (docs/controllers.md). Each model states its ``output``, whether it
``avoids_obstacles``, its ``interaction_range`` and its own cross-field ``check``.
"""

from __future__ import annotations

import inspect
import math
import re
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any, ClassVar, Literal

import numpy as np
from pydantic import ConfigDict, Field, PrivateAttr, field_validator, model_validator

from skyflock import plugins
from skyflock.config.section import Section, _CrossError
from skyflock.errors import ConfigError

if TYPE_CHECKING:
    from skyflock.config.schema import Scenario


class ControllerConfig(Section):
    """Base of every controller's parameters; ``name`` selects the controller.

    A controller's capabilities live on its parameter model (class attributes), not in
    lists elsewhere: ``output`` ("velocity": the kernel returns a desired velocity in m/s;
    "acceleration": in m/s^2, applied as v_d = v_meas + tau u), ``avoids_obstacles`` (it
    reads ``arena.obstacles``), ``interaction_range`` (m, the farthest neighbour it uses,
    which must be within ``comms.range``; None: any it hears), ``preferred_speed`` (m/s, the
    flocking speed the Vásárhelyi fitness scores the flock against; None: the controller has
    none, and that fitness is not defined for it) and ``check(scenario)`` for its own
    cross-field rules. Outside controllers subclass this model (docs/controllers.md).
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

    @property
    def preferred_speed(self) -> float | None:
        """The flock's preferred speed in m/s, which the Vásárhelyi fitness scores against
        (``metrics.summary.fitness``); None: the controller has none."""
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

    @property
    def preferred_speed(self) -> float:
        """v_flock, in m/s."""
        return self.v_flock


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

    @property
    def preferred_speed(self) -> float:
        """v_flock (``viragh_ctt``: the tracking speed v0), in m/s."""
        return self.v_flock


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

    @property
    def preferred_speed(self) -> float:
        """v0, in m/s."""
        return self.v0


N_FEATURES, N_SCALARS = 6, 7  # the policy's vector features and scalars


class Policy(ControllerConfig):
    """A learned policy: a tiny MLP on the observation of skyflock.envs (docs/learning.md)."""

    name: Literal["policy"] = "policy"
    weights: str | None = Field(
        None,
        description="A .npz weights file: the equivariant MLP (w1, b1, w2, b2), or any MLP "
        "exported by skyflock.envs.export_policy (format = 'mlp'); None: the default linear law.",
    )
    neighbours: int = Field(8, ge=1, le=256, description="K, neighbour slots observed (count).")
    v_max: float = Field(6.0, gt=0, le=100, description="Cap on the desired speed, in m/s.")
    r_rep: float = Field(25.0, gt=0, description="Scale of the repulsion feature, in m.")
    r_wall: float = Field(30.0, gt=0, description="Scale of the wall feature, in m.")
    v_flock: float = Field(
        4.0,
        gt=0,
        le=100,
        description="The preferred speed the fitness (metrics.summary) "
        "scores the flock against, in m/s; the policy itself does not read it.",
    )

    @property
    def preferred_speed(self) -> float:
        """v_flock, in m/s."""
        return self.v_flock

    @field_validator("weights")
    @classmethod
    def _readable(cls, value: str | None) -> str | None:
        if value is not None:
            load_weights(value)
        return value


def load_weights(path: str | Path) -> dict[str, np.ndarray]:
    """The arrays of a weights file, checked (a _CrossError naming controller.weights): the
    equivariant MLP's w1, b1, w2, b2, or an exported MLP (``format`` = "mlp", ``check_mlp``)."""
    try:
        with np.load(path) as f:
            if "format" in f.files:
                return check_mlp({key: np.asarray(f[key]) for key in f.files}, path)
            w = {key: np.asarray(f[key], dtype=np.float64) for key in ("w1", "b1", "w2", "b2")}
    except (OSError, KeyError, ValueError) as exc:
        raise _CrossError("controller.weights", str(path), f"a readable .npz with w1, b1, w2, "
                          f"b2 ({type(exc).__name__}: {exc})") from None  # fmt: skip
    h = w["b1"].shape[0] if w["b1"].ndim == 1 else -1
    shapes = {"w1": (h, N_SCALARS), "b1": (h,), "w2": (N_FEATURES, h), "b2": (N_FEATURES,)}
    bad = [key for key, shape in shapes.items() if w[key].shape != shape]
    if bad or not all(np.isfinite(v).all() for v in w.values()):
        raise _CrossError("controller.weights", str(path), f"finite arrays of shapes {shapes} "
                          f"with H = len(b1) (wrong: {bad or 'non-finite values'})")  # fmt: skip
    return w


MLP_ACTIVATIONS = ("identity", "tanh", "relu")  # the codes of an exported MLP's ``act``


def check_mlp(w: dict[str, np.ndarray], path) -> dict[str, np.ndarray]:
    """An exported MLP (``skyflock.envs.export``), its arrays checked: ``neighbours`` K and
    ``dims`` D (the observation has S = 3D + 3 + K (2D + 2) floats), the input map
    x = clip(clip(obs obs_mul, obs_low, obs_high) - obs_mean) / obs_std, +-obs_clip) (S,),
    ``layers`` L, W{i} (out, in), b{i} (out,), ``act`` (L,) codes of MLP_ACTIVATIONS (after
    each layer),
    the action u = clip(y, +-out_clip) out_mul, ``action`` 0 velocity / 1 acceleration."""

    def fail(what: str):
        raise _CrossError("controller.weights", str(path), f"an MLP file of export_policy ({what})")

    if str(w["format"]) != "mlp":
        fail(f"format = 'mlp', not {w['format']!s}")
    try:
        k, dim, layers = int(w["neighbours"]), int(w["dims"]), int(w["layers"])
        size = 3 * dim + 3 + k * (2 * dim + 2)
        out = {"format": "mlp", "neighbours": k, "dims": dim, "layers": layers,
               "action": int(w["action"]), "act": np.asarray(w["act"], dtype=np.int64)}  # fmt: skip
        for key in ("obs_mul", "obs_low", "obs_high", "obs_mean", "obs_std", "obs_clip",
                    "out_clip", "out_mul"):  # fmt: skip
            out[key] = np.asarray(w[key], dtype=np.float64)
        for i in range(layers):
            out[f"W{i}"] = np.asarray(w[f"W{i}"], dtype=np.float64)
            out[f"b{i}"] = np.asarray(w[f"b{i}"], dtype=np.float64)
    except (KeyError, TypeError, ValueError) as exc:
        fail(f"{type(exc).__name__}: {exc}")
    if dim not in (2, 3) or k < 1 or layers < 1 or out["action"] not in (0, 1):
        fail("dims 2 or 3, neighbours >= 1, layers >= 1, action 0 or 1")
    if out["act"].shape != (layers,) or not np.isin(out["act"], [0, 1, 2]).all():
        fail(f"act: {layers} codes of {MLP_ACTIVATIONS}")
    n_in = size
    for i in range(layers):
        if out[f"W{i}"].ndim != 2 or out[f"W{i}"].shape[1] != n_in or \
                out[f"b{i}"].shape != (out[f"W{i}"].shape[0],):  # fmt: skip
            fail(f"W{i} ({out[f'W{i}'].shape[0] if out[f'W{i}'].ndim else '?'}, {n_in}) and "
                 f"b{i}: layer {i} takes {n_in} inputs")  # fmt: skip
        n_in = out[f"W{i}"].shape[0]
    if n_in != dim:
        fail(f"the last layer has {n_in} outputs, not D = {dim}")
    for key in ("obs_mul", "obs_low", "obs_high", "obs_mean", "obs_std"):
        if out[key].shape != (size,):
            fail(f"{key} of shape ({size},)")
    if not all(np.isfinite(v).all() for v in out.values() if isinstance(v, np.ndarray)) or \
            (out["obs_std"] <= 0).any():  # fmt: skip
        fail("finite arrays, obs_std > 0")
    return out


CONTROLLERS: dict[str, type[ControllerConfig]] = {
    "vicsek": Vicsek,
    "reynolds": Reynolds,
    "vasarhelyi": Vasarhelyi,
    "viragh2014": Viragh2014,
    "viragh_ctt": ViraghCTT,
    "olfati_saber": OlfatiSaber,
    "implicit_leaders": ImplicitLeaders,
    "policy": Policy,
}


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


def controller_model(section: dict[str, Any]) -> type[ControllerConfig]:
    """The parameter model of a scenario's controller section (``name``, ``module``): a
    built-in model, or the ``Params`` of an installed or named outside controller (imported
    through ``skyflock.plugins``, which needs the user's permission for a named one)."""
    name, module = section.get("name", "vasarhelyi"), section.get("module")
    if not module and name in CONTROLLERS:
        return CONTROLLERS[name]
    spec = module or name
    return outside_model(plugins.module_for(name, module), spec)


def outside_model(module: ModuleType, spec: str) -> type[ControllerConfig]:
    """The checked ``Params`` of an outside controller module (``spec``: how it was named).

    Every error names the module's file: Params must be a ControllerConfig subclass whose
    ``name`` has a default (the controller's name, not a built-in one) and whose numbers
    state their units.
    """
    where = getattr(module, "__file__", None) or spec
    params = getattr(module, "Params", None)
    if not (inspect.isclass(params) and issubclass(params, ControllerConfig)):
        raise ConfigError(f"{where}: Params", params, "a subclass of "
                          "skyflock.extend.ControllerConfig (docs/controllers.md)")  # fmt: skip
    name = params.model_fields["name"].default
    if not isinstance(name, str) or not name:
        raise ConfigError(f"{where}: Params.name", "no default", "a default naming the "
                          "controller: name: Literal[\"my_flock\"] = \"my_flock\"")  # fmt: skip
    if name in CONTROLLERS or name in plugins.BUILTIN:
        raise ConfigError(f"{where}: Params.name", name, "a name that is not a built-in "
                          f"controller's ({', '.join(CONTROLLERS)})")  # fmt: skip
    check_units(params, where)
    return params


# a unit: m, m/s, m/s^2, 1/s, m^2/s^3, rad, J, W, dBm, ... (products and quotients of these)
_ATOM = r"(?:k?m|cm|mm|s|ms|min|h|kg|g|rad|deg|J|W|Hz|N|K|Pa|dB|dBm|1)"
_UNIT = rf"{_ATOM}(?:\^-?\d+|²|³)?(?:\s?[*/·]\s?{_ATOM}(?:\^-?\d+|²|³)?)*"
UNIT = re.compile(
    rf"\bin\s+\[|\bin\s+{_UNIT}(?![\w/^])|\({_UNIT}\)|\[{_UNIT}\]|,\s*{_UNIT}\s*(?:[.;)]|$)"
    r"|dimensionless|\bfraction\b|\bcount\b|\bratio\b|%"
)


def states_unit(description: str | None) -> bool:
    """The description states a unit: "in m/s", "(m)", "[m/s]", ", m", "in [0, 1]",
    "(dimensionless)", "a fraction", "a count"."""
    return bool(description and UNIT.search(description))


def check_units(params: type[ControllerConfig], where: str) -> None:
    """Every number of a parameter model states its unit in its description."""
    for field, info in params.model_fields.items():
        if field in ("name", "module"):
            continue
        kind = info.annotation
        numeric = kind in (float, int) or (getattr(kind, "__args__", None) and any(
            a in (float, int) for a in kind.__args__))  # fmt: skip
        if numeric and not states_unit(info.description):
            raise ConfigError(f"{where}: Params.{field}", info.description,
                              "a description that states the unit ('..., in m/s', '(m)', "
                              "'[m/s]', ', m', '(dimensionless)', 'in [0, 1]')")  # fmt: skip


def is_outside(section: dict[str, Any]) -> bool:
    """The section names an outside controller (a module, or a name that is not built in)."""
    return bool(section.get("module")) or section.get("name", "vasarhelyi") not in CONTROLLERS


def capabilities(cfg: ControllerConfig) -> dict[str, Any]:
    """What reading a run needs to know of its controller, as plain data."""
    return {"output": cfg.output, "avoids_obstacles": cfg.avoids_obstacles,
            "interaction_range": cfg.interaction_range,
            "preferred_speed": cfg.preferred_speed}  # fmt: skip


class RecordedController(ControllerConfig):
    """An outside controller as a run recorded it, read without its code: its parameters as
    plain data (any keys) and the capabilities the run stored (``capabilities``).

    Reading a run (``record.scenario_of``: plot, view, animate, summary) validates its
    scenario with this model instead of importing the plugin, so a result stays readable
    after the plugin moved, changed or was deleted. Its rules were checked when it ran.
    """

    model_config = ConfigDict(extra="allow", frozen=True, allow_inf_nan=False)
    avoids_obstacles: ClassVar[bool] = True  # it ran with these obstacles
    _recorded: dict[str, Any] = PrivateAttr(default_factory=dict)

    @classmethod
    def of(cls, section: dict[str, Any], recorded: dict[str, Any] | None) -> RecordedController:
        out = cls.model_validate(section)
        out._recorded = dict((recorded or {}).get("capabilities") or {})
        return out

    @property
    def interaction_range(self) -> float | None:
        return self._recorded.get("interaction_range")

    @property
    def preferred_speed(self) -> float | None:
        return self._recorded.get("preferred_speed")
