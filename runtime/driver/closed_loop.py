"""A closed-loop driver composed with a vehicle variant in CasADi at load time.

`closed_loop_model` returns a `Model` whose DAE is the vehicle's with the driver's inputs
computed from the state, so every part of vehicle-eom (Simulator, compiled mode,
sensitivities, fits) runs it unchanged. The driver (the README's "Driver and test
procedures"):

- lateral, when a path is given: a preview point at distance L_p = sqrt((v T_p)^2 + L_min^2)
  ahead on the body's heading; road-wheel command delta = ff kappa (L + ff_us K_us v^2) - k e_p
  with e_p the point's lateral offset from the path less kappa L_p^2 / 2 (the offset a car on
  the path sees where the path curves), kappa the path curvature there, L the wheelbase,
  K_us the understeer gradient of the car's own linear single-track model
  (`chassis.understeer_gradient`, the ESC's) and k = 4 zeta^2 L / L_p^2 (the damping zeta of
  the kinematic single-track model's offset dynamics under this law). With ff_us = 0 the
  feedforward is the kinematic steer; with ff_us = 1 it is the linear model's steady-state
  steer at the path's lateral acceleration v^2 kappa, which the kinematic steer misses by
  K_us v^2 kappa (a quarter of the steer at 0.7 g and 60 km/h on the default car), an offset
  the feedback must first build up. The steering wheel follows i_s delta through a
  neuromuscular lag tau_n (state ``drv_delta_sw``);
- longitudinal, with speed control: u = K_p (v_ref - v) + I, saturated smoothly to
  s = tanh(u) in [-1, 1]; s > 0 is pedal phi_max s, s < 0 brake M_b,max (-s) (a smooth
  split); dI/dt = K_i (v_ref - v) + (s - u) / T_aw (back-calculation anti-windup; state
  ``drv_speed_int``). The target speed ``v_ref`` is an input (a maneuver of time), and
  so is ``drive_release`` (1 releases pedal and brake, as a test procedure may ask);
- clutch, with clutch control: the clutch input becomes the driver's command (1 to drive,
  0 held open, e.g. for a shift), and the clutch closes with the engine speed,
  clutch = command (1 + tanh((n_d - n_engage) / n_width)) / 2: it opens when braking
  pulls the engine down towards idle and closes smoothly to drive off as the engine
  speeds up (the engine-speed-controlled engagement of an automated clutch); shifts are
  the procedures' (the gear and clutch command as inputs);
- traction, with traction control: the pedal is scaled by (1 - tanh((kappa - kappa_max) /
  kappa_width)) / 2 with kappa the mean slip ratio of the driven wheels, as a driver (or a
  traction control) eases off a spinning launch.

The driver's gains are parameters (``drv_*``, with defaults from the vehicle's own
parameters), so they can be changed, swept and differentiated like any other. The
trimmed start holds the lag at its command and the integrator at the value for which
the speed does not change (dv/dt = 0).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from vehicle_eom.derive.corners import WHEELS
from vehicle_eom.runtime.driver.chassis import OUTPUT_INFO as CHASSIS_OUTPUTS
from vehicle_eom.runtime.driver.chassis import (
    WHEEL_SUFFIX,
    chassis_defaults,
    chassis_laws,
    controller_parameters,
    probe_stiffness,
    tyre_friction,
    understeer_gradient,
)
from vehicle_eom.runtime.driver.paths import Path
from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.integrate.trim import driven_wheels
from vehicle_eom.runtime.model import Model, symbolic

SMOOTH = 1e-3  # width of the smooth split between pedal and brake (of the command in [-1, 1])


@dataclass(frozen=True)
class DriverParameter:
    name: str
    unit: str
    description: str
    low: float
    high: float


DRIVER_PARAMETERS = (
    DriverParameter("drv_T_p", "s", "driver: preview time", 0.05, 5.0),
    DriverParameter("drv_L_min", "m", "driver: least preview distance", 0.5, 50.0),
    DriverParameter("drv_zeta", "-", "driver: damping of the path-offset dynamics the gain is set for", 0.1, 3.0),
    DriverParameter("drv_tau_n", "s", "driver: neuromuscular lag of the steering wheel", 0.01, 1.0),
    DriverParameter("drv_ff", "-", "driver: weight of the path-curvature feedforward (1: kinematic)", 0.0, 2.0),
    DriverParameter("drv_ff_us", "-", "driver: weight of the understeer K_us v^2 in the feedforward (1: steady state)",
                    0.0, 2.0),
    DriverParameter("drv_K_p", "s/m", "driver: proportional gain of the speed control", 0.0, 20.0),
    DriverParameter("drv_K_i", "1/m", "driver: integral gain of the speed control", 0.0, 20.0),
    DriverParameter("drv_T_aw", "s", "driver: anti-windup time constant of the speed control", 0.01, 100.0),
    DriverParameter("drv_phi_max", "rad", "driver: full pedal", 0.01, 1.0),
    DriverParameter("drv_M_b_max", "N*m", "driver: full brake torque (total)", 10.0, 1e5),
    DriverParameter("drv_steer_gain", "-", "factor on a steering-wheel input the driver does not compute", 0.0, 10.0),
    DriverParameter("drv_brake_gain", "-", "factor on a brake-torque input the driver does not compute", 0.0, 10.0),
    DriverParameter("drv_n_engage", "rpm", "driver: engine speed at which the clutch is half closed", 100.0, 6000.0),
    DriverParameter("drv_n_width", "rpm", "driver: engine-speed width of the clutch's engagement", 1.0, 2000.0),
    DriverParameter("drv_kappa_max", "-", "driver: driven-wheel slip ratio the traction control holds", 0.01, 1.0),
    DriverParameter("drv_kappa_width", "-", "driver: slip-ratio width of the traction control", 0.001, 0.5),
)


def default_driver_parameters(vehicle: dict[str, float]) -> dict[str, float]:
    """Driver gains from the vehicle's parameters.

    Preview 0.6 s (at least 5 m), damping 0.7, lag 0.1 s, the kinematic feedforward (drv_ff_us
    0: on a steady circle the feedback makes up the understeer with a small offset); the speed loop has a crossover of
    about 2 rad/s: K_p = 2 m / F_ref with F_ref the drive force of 200 N m in 3rd gear, and
    K_i = 0.3 K_p per second (a 2 m/s step: 1 % overshoot, 90 % in 1.6 s); full brake is
    the torque that locks all four wheels at mu g. The clutch is half closed 400 rpm above
    idle, over +-80 rpm (open to 5e-5 at idle). The traction control holds the driven
    wheels near a slip ratio of 0.1, about the peak of the default tyre's force.
    """
    P = vehicle
    gear = 3 if "i_g3" in P else 1
    f_ref = 200.0 * P[f"i_g{gear}"] * P["i_0"] / P["r_w"]
    kp = 2.0 * P["m"] / f_ref
    return {
        "drv_T_p": 0.6,
        "drv_L_min": 5.0,
        "drv_zeta": 0.7,
        "drv_tau_n": 0.1,
        "drv_ff": 1.0,
        "drv_ff_us": 0.0,
        "drv_K_p": kp,
        "drv_K_i": 0.3 * kp,
        "drv_T_aw": 1.0,
        "drv_phi_max": 0.35,
        "drv_M_b_max": P["mu"] * P["g"] * P["m"] * P["r_w"],
        "drv_steer_gain": 1.0,
        "drv_brake_gain": 1.0,
        "drv_n_engage": P.get("n_idle", 800.0) + 400.0,
        "drv_n_width": 80.0,
        "drv_kappa_max": 0.1,
        "drv_kappa_width": 0.05,
    }


EXTRA_OUTPUTS = {
    "e_path": ("m", "lateral offset of the centre of mass from the path (left positive)"),
    "e_preview": ("m", "lateral offset of the driver's preview point from the path"),
    "v_ref": ("m/s", "target speed of the speed control"),
    "M_b": ("N*m", "total brake torque"),
    "drive_command": ("-", "speed-control command in [-1, 1]: pedal > 0, brake < 0"),
}


@dataclass(frozen=True)
class ClosedLoop:
    """What the driver does: follow ``path`` (None: the steering wheel stays an input), hold
    the target speed ``v_ref`` (``speed_control``; otherwise pedal and brake stay inputs),
    work the clutch (``clutch_control``; otherwise the clutch input is the clutch) and ease
    off a spinning launch (``traction_control``)."""

    path: Path | None = None
    speed_control: bool = True
    clutch_control: bool = False
    traction_control: bool = False
    #: the chassis controllers (runtime/driver/chassis.py)
    abs: bool = False
    esc: bool = False
    tcs: bool = False

    @property
    def controllers(self) -> bool:
        """True when a chassis controller is on."""
        return self.abs or self.esc or self.tcs

    def tag(self) -> str:
        parts = []
        if self.path is not None:
            parts.append(f"path-{self.path.kind}")
        if self.speed_control:
            parts.append("speed")
        if self.clutch_control:
            parts.append("clutch")
        if self.traction_control:
            parts.append("traction")
        parts += [name for name in ("abs", "esc", "tcs") if getattr(self, name)]
        return "+driver(" + ",".join(parts) + ")"

    def key(self) -> tuple:
        """What the composed model's graph depends on: the switches and the path's kind, not its
        numbers (those are the composed model's ``path_*`` parameters; `path_parameters`)."""
        path = None if self.path is None else self.path.key()
        return (path, self.speed_control, self.clutch_control, self.traction_control, self.abs, self.esc, self.tcs)

    def path_parameters(self) -> dict[str, float]:
        """The path's geometry, the values of the composed model's ``path_*`` parameters."""
        return {} if self.path is None else self.path.parameters()


def _pos(a):
    return 0.5 * (a + ca.sqrt(a * a + SMOOTH * SMOOTH))


def _passive(loop: ClosedLoop) -> bool:
    """True when ``loop`` computes nothing (the model stays as it is)."""
    return loop.path is None and not (loop.speed_control or loop.clutch_control or loop.traction_control
                                      or loop.controllers)  # fmt: skip


def closed_loop_model(model: Model, loop: ClosedLoop) -> Model:
    """``model`` with the driver of ``loop`` inside its DAE (a new Model; see the module docstring)."""
    if model.variable_dof:
        raise ParameterError(f"the closed-loop driver runs on smooth variants; {model.variant} has variable DOF")
    if _passive(loop):
        return model
    sym = _Symbols.of(model, loop)
    laws = _driver_laws(model, loop, sym)
    dae, outputs, energy, steady, jac = _composed_functions(model, loop, sym, laws)
    variant, manifest = closed_loop_manifest(model, loop)
    return Model(variant, model.model_dir, manifest, dae, outputs, energy, jacobians=jac, steady=steady, vehicle=model)


def _names(model: Model, loop: ClosedLoop) -> tuple[list, list, list]:
    """(the driver's states, the composed model's inputs, the driver's and controllers' parameters) of ``loop``."""
    drv_p = [d.name for d in DRIVER_PARAMETERS] + [c.name for c in controller_parameters(loop.abs, loop.esc,
                                                                                           loop.tcs)]  # fmt: skip
    drv_p += list(loop.path_parameters())
    drv_x = (["drv_delta_sw"] if loop.path is not None else []) + (["drv_speed_int"] if loop.speed_control else [])
    computed = (["delta_sw"] if loop.path is not None else []) + (["phi_p", "M_b"] if loop.speed_control else [])
    new_u = [n for n in model.input_names if n not in computed]
    new_u += ["v_ref", "drive_release"] if loop.speed_control else []
    return drv_x, new_u, drv_p


@dataclass(frozen=True)
class _Symbols:
    """The composed model's symbols (t, x, z, u, p) and their named parts."""

    drv_x: list  # the driver's states, after the vehicle's
    new_u: list  # the composed model's inputs
    t: ca.SX
    x: ca.SX
    z: ca.SX
    u: ca.SX
    p: ca.SX
    xv: ca.SX  # the vehicle's states
    pv: ca.SX  # the vehicle's parameters
    P: dict  # vehicle parameters by name
    D: dict  # driver and controller parameters by name
    U: dict  # inputs by name
    X: dict  # vehicle states by name
    XD: dict  # driver states by name
    v: ca.SX  # the speed (m/s), regularised at rest

    @classmethod
    def of(cls, model: Model, loop: ClosedLoop) -> _Symbols:
        pn = model.parameter_names
        drv_x, new_u, drv_p = _names(model, loop)
        S = symbolic(model.dae)  # MX: a car on a road (runtime/road/compose.py)
        t = S.sym("t")
        x = S.sym("x", model.nx + len(drv_x))
        z = S.sym("z", model.nz)
        u = S.sym("u", len(new_u))
        p = S.sym("p", len(pn) + len(drv_p))
        xv, xd = x[: model.nx], x[model.nx :]
        pv = p[: len(pn)]
        X = {n: xv[k] for k, n in enumerate(model.state_names)}
        return cls(
            drv_x=drv_x,
            new_u=new_u,
            t=t,
            x=x,
            z=z,
            u=u,
            p=p,
            xv=xv,
            pv=pv,
            P={n: pv[k] for k, n in enumerate(pn)},
            D={n: p[len(pn) + k] for k, n in enumerate(drv_p)},
            U={n: u[k] for k, n in enumerate(new_u)},
            X=X,
            XD={n: xd[k] for k, n in enumerate(drv_x)},
            v=ca.sqrt(X["x_c_dot"] ** 2 + X["y_c_dot"] ** 2 + 1e-6),
        )


@dataclass
class _DriverLaws:
    """What the driver computes: its states' ode, the vehicle inputs it sets, and its outputs."""

    ode: list
    values: dict  # vehicle input name -> its value
    e_path: ca.SX
    e_prev: ca.SX
    command: ca.SX  # the speed control's command s in [-1, 1]
    chassis: dict = field(default_factory=dict)  # the chassis controllers' outputs by name
    K_us: ca.SX | None = None  # the understeer gradient of the feedforward, when it has one

    def vehicle_inputs(self, model: Model, sym: _Symbols):
        return ca.vertcat(*[self.values[n] if n in self.values else sym.U[n] for n in model.input_names])


def _driver_laws(model: Model, loop: ClosedLoop, sym: _Symbols) -> _DriverLaws:
    """The lateral, longitudinal, clutch and traction laws of the module docstring."""
    t, P, D, U, X, XD = sym.t, sym.P, sym.D, sym.U, sym.X, sym.XD
    v = sym.v
    laws = _DriverLaws([], {}, 0 * t, 0 * t, 0 * t)
    values = laws.values
    if loop.path is not None:
        L = P["a"] + P["b"]
        Lp = ca.sqrt((v * D["drv_T_p"]) ** 2 + D["drv_L_min"] ** 2)
        px, py = X["x_c"] + Lp * ca.cos(X["psi"]), X["y_c"] + Lp * ca.sin(X["psi"])
        q = {n: D[n] for n in loop.path_parameters()}  # the path's geometry: parameters, not constants
        e_prev, kappa = loop.path.offset_curvature(px, py, q)
        laws.e_path, _ = loop.path.offset_curvature(X["x_c"], X["y_c"], q)
        k_lat = 4 * D["drv_zeta"] ** 2 * L / Lp**2
        # a car on a curved path, heading along it, sees the path curve away by kappa Lp^2 / 2
        # at its preview point: that part of the offset is not an error
        laws.e_prev = e_prev + 0.5 * kappa * Lp**2
        steer_length = L  # road-wheel angle per unit curvature
        if loop.path.kind != "straight":  # a straight line has no curvature to steer for
            laws.K_us = _understeer(model, sym)
            steer_length = L + D["drv_ff_us"] * laws.K_us * v**2
        cmd = P["i_s"] * (D["drv_ff"] * kappa * steer_length - k_lat * laws.e_prev)
        laws.ode.append((cmd - XD["drv_delta_sw"]) / D["drv_tau_n"])
        values["delta_sw"] = XD["drv_delta_sw"]
    if loop.speed_control:
        err = U["v_ref"] - v
        cmd_u = D["drv_K_p"] * err + XD["drv_speed_int"]
        s = laws.command = ca.tanh(cmd_u)
        laws.ode.append(D["drv_K_i"] * err + (s - cmd_u) / D["drv_T_aw"])
        engaged = 1 - U["drive_release"]
        values["phi_p"] = engaged * D["drv_phi_max"] * _pos(s)
        values["M_b"] = engaged * D["drv_M_b_max"] * _pos(-s)
    if loop.clutch_control:
        n_d = X["phi_d_dot"] * 30 / np.pi
        values["clutch"] = U["clutch"] * 0.5 * (1 + ca.tanh((n_d - D["drv_n_engage"]) / D["drv_n_width"]))
    if loop.path is None:
        # an open-loop steering input, scaled: the derivative of a result with respect to the
        # steering amplitude (a procedure's amplitude search, differentiated implicitly)
        values["delta_sw"] = D["drv_steer_gain"] * U["delta_sw"]
    if not loop.speed_control:
        # likewise the brake torque of an open-loop brake input (a procedure's brake setting)
        values["M_b"] = D["drv_brake_gain"] * U["M_b"]
    if loop.traction_control:
        # slip ratios are functions of the state alone: any inputs do to read them
        y0 = model.outputs(t, sym.xv, sym.z, laws.vehicle_inputs(model, sym), sym.pv)
        left, right = driven_wheels(model)
        on = model.output_names
        kappa = (y0[on.index(f"kappa{left}")] + y0[on.index(f"kappa{right}")]) / 2
        ease = 0.5 * (1 - ca.tanh((kappa - D["drv_kappa_max"]) / D["drv_kappa_width"]))
        values["phi_p"] = ease * values.get("phi_p", U.get("phi_p", 0 * t))
    if loop.controllers:
        _apply_chassis(model, loop, sym, laws)
    return laws


def _understeer(model: Model, sym: _Symbols):
    """K_us (rad s^2/m) of the car's linear single-track model: from the mf or tanh law's own
    stiffness, another law's read from the model at the static loads (`probe_stiffness`)."""
    tyre = model.spec.get("tyre", "mf")
    stiffness = None if tyre in ("mf", "tanh") else probe_stiffness(model, sym.pv)
    return understeer_gradient(sym.P, tyre, stiffness)


def _apply_chassis(model: Model, loop: ClosedLoop, sym: _Symbols, laws: _DriverLaws) -> None:
    """The chassis controllers' changes of the wheels' brake demands and of the pedal (chassis.py)."""
    values, U, P = laws.values, sym.U, sym.P
    # slips, yaw rate and sideslip are functions of the state alone: any inputs do to read them
    y0 = model.outputs(sym.t, sym.xv, sym.z, laws.vehicle_inputs(model, sym), sym.pv)
    Y = {n: y0[k] for k, n in enumerate(model.output_names)}
    vin = {n: values[n] if n in values else U[n] for n in model.input_names}
    demand = {i: (P["brake_front"] / 2 if i in (1, 2) else (1 - P["brake_front"]) / 2) * vin["M_b"]
              + vin[f"M_b_{w}"] for i, w in WHEEL_SUFFIX.items()}  # fmt: skip
    tyre = model.spec.get("tyre", "mf")
    K_us = 0 * sym.t
    if loop.esc:  # the driver's, when its feedforward has it (one probe of another tyre law)
        K_us = laws.K_us if laws.K_us is not None else _understeer(model, sym)
    mu_y = tyre_friction(P, tyre)[1] if loop.esc else None
    ch = chassis_laws(loop, K_us, P, sym.D, Y, vin, sym.v, demand, driven_wheels(model), mu_y)
    for i, w in WHEEL_SUFFIX.items():
        values[f"M_b_{w}"] = vin[f"M_b_{w}"] + ch.brake[i]
    values["phi_p"] = ch.pedal * vin["phi_p"]
    laws.chassis = ch.outputs


def _call(fn: ca.Function, *args) -> list:
    """``fn(*args)``, inlined in MX (a car on a road): the road's data then reach its look-ups as
    slices of one parameter vector, and derivatives seed only the entries they need."""
    return fn.call(list(args), isinstance(args[0], ca.MX), False)


def _composed_functions(model: Model, loop: ClosedLoop, sym: _Symbols, laws: _DriverLaws):
    """The composed model's (dae, outputs, energy, steady, jac_dae) Functions."""
    t, x, z, xv, pv, X, U = sym.t, sym.x, sym.z, sym.xv, sym.pv, sym.X, sym.U
    uv = laws.vehicle_inputs(model, sym)
    ode, alg = _call(model.dae, t, xv, z, uv, pv)
    y = _call(model.outputs, t, xv, z, uv, pv)[0]
    brake = laws.values.get("M_b", U.get("M_b", 0 * t))
    extra_y = [laws.e_path, laws.e_prev, U.get("v_ref", 0 * t), brake, laws.command, *laws.chassis.values()]
    E = _call(model.energy, t, xv, z, uv, pv)
    # the steady rows of the driver's states for the trim: lag at its command, dv/dt = 0
    zi = {n: k for k, n in enumerate(model.algebraic_names)}
    steady = [ode[2 * len(model.coordinates) :]]
    if loop.path is not None:
        steady.append(laws.ode[0])
    if loop.speed_control:
        steady.append((X["x_c_dot"] * z[zi["x_c_ddot"]] + X["y_c_dot"] * z[zi["y_c_ddot"]]) / sym.v)

    args = [t, x, z, sym.u, sym.p]
    names = ["t", "x", "z", "u", "p"]
    # MX (a car on a road): derivatives in many directions from the whole Jacobian, one call
    opts = {"jac_penalty": 0} if isinstance(t, ca.MX) else {}
    dae = ca.Function("dae", args, [ca.vertcat(ode, *laws.ode), alg], names, ["ode", "alg"], opts)
    outputs = ca.Function("outputs", args, [ca.vertcat(y, *extra_y)], names, ["y"], opts)
    energy = ca.Function("energy", args, list(E), names, list(model.energy.name_out()), opts)
    steady_fn = ca.Function("steady", args, [ca.vertcat(*steady)], names, ["res"], opts)
    ode_all, alg_all = dae(*args)
    jac = ca.Function(
        "jac_dae",
        args,
        [
            ca.jacobian(ode_all, x),
            ca.jacobian(ode_all, z),
            ca.jacobian(ode_all, sym.p),
            ca.jacobian(alg_all, x),
            ca.jacobian(alg_all, z),
            ca.jacobian(alg_all, sym.p),
        ],  # fmt: skip
        names,
        list(model.jac_dae.name_out()),
    )
    return dae, outputs, energy, steady_fn, jac


def closed_loop_manifest(model: Model, loop: ClosedLoop) -> tuple[str, dict]:
    """(variant, manifest) of ``closed_loop_model(model, loop)``: the driver's states, inputs, outputs and
    parameters added, without building its CasADi functions (the parameter table a resolution needs)."""
    if _passive(loop):
        return model.variant, model.manifest
    drv_x, new_u, _ = _names(model, loop)
    pn = model.parameter_names
    manifest = copy.deepcopy(model.manifest)
    variant = model.variant + loop.tag()
    info = copy.deepcopy(model.info)
    units = {"drv_delta_sw": ("rad", "driver: steering-wheel angle (lagged command)"),
             "drv_speed_int": ("-", "driver: integral state of the speed control")}  # fmt: skip
    info["states"] = info["states"] + [{"name": n, "unit": units[n][0], "description": units[n][1]} for n in drv_x]
    in_info = {d["name"]: d for d in info.get("inputs", manifest["inputs"])}
    in_info["v_ref"] = {"name": "v_ref", "unit": "m/s", "description": "target speed of the driver's speed control"}
    release = "0: the speed control works pedal and brake; 1: both released"
    in_info["drive_release"] = {"name": "drive_release", "unit": "-", "description": release}
    if loop.clutch_control:
        command = "driver's clutch command: 1 drive (closing with engine speed), 0 held open"
        in_info["clutch"] = {"name": "clutch", "unit": "-", "description": command}
    info["inputs"] = [in_info[n] for n in new_u]
    info["outputs"] = info["outputs"] + [
        {"name": n, "unit": unit, "description": d} for n, (unit, d) in EXTRA_OUTPUTS.items()
    ]
    info["outputs"] += [{"name": n, "unit": CHASSIS_OUTPUTS[n][0], "description": CHASSIS_OUTPUTS[n][1]}
                        for n in chassis_output_names(loop)]  # fmt: skip
    info["spec"] = dict(info["spec"], driver=loop.tag())
    defaults = default_driver_parameters({n: float(p_["default"]) for n, p_ in zip(pn, manifest["parameters"])})
    for d in DRIVER_PARAMETERS:
        manifest["parameters"].append(
            {
                "name": d.name,
                "unit": d.unit,
                "description": d.description,
                "default": float(defaults[d.name]),
                "source": "driver model default (runtime/driver/closed_loop.py)",
                "low": d.low,
                "high": d.high,
                "strict_low": False,
            }  # fmt: skip
        )
    car = {n: float(p_["default"]) for n, p_ in zip(pn, manifest["parameters"])}
    ctrl = chassis_defaults(car, model.spec.get("tyre", "mf"))
    for c in controller_parameters(loop.abs, loop.esc, loop.tcs):
        manifest["parameters"].append({"name": c.name, "unit": c.unit, "description": c.description,
                                       "default": float(ctrl[c.name]), "source": c.source, "low": c.low,
                                       "high": c.high, "strict_low": False})  # fmt: skip
    info_path = loop.path.parameter_info() if loop.path is not None else {}
    for name, value in loop.path_parameters().items():
        unit, description, low, high = info_path[name]
        manifest["parameters"].append({"name": name, "unit": unit, "description": description, "default": value,
                                       "source": "the driver's path (runtime/driver/paths.py)", "low": low,
                                       "high": high, "strict_low": False})  # fmt: skip
    manifest["inputs"] = info["inputs"]
    manifest["variants"] = {variant: info}
    return variant, manifest


def chassis_output_names(loop: ClosedLoop) -> list[str]:
    """The outputs the chassis controllers of ``loop`` add, in the composed model's order."""
    names = ["yaw_rate_ref", "esc_request", "K_us"] if loop.esc else []
    names += [f"abs_release{i}" for i in WHEELS] if loop.abs else []
    return names + ([f"M_b_ctrl{i}" for i in WHEELS] if loop.controllers else [])


def driver_defaults(model: Model) -> dict[str, float]:
    """The drv_* parameters of a closed-loop model at their defaults."""
    return {p["name"]: float(p["default"]) for p in model.manifest["parameters"] if p["name"].startswith("drv_")}


def gear_for_speed(params: dict[str, float], speed: float, target_rpm: float = 2500.0) -> int:
    """The gear whose engine speed at ``speed`` (m/s, rolling) is nearest ``target_rpm``."""
    gears = sorted(int(n[3:]) for n in params if n.startswith("i_g") and n[3:].isdigit())
    rpm = {g: speed / params["r_w"] * params[f"i_g{g}"] * params["i_0"] * 60 / (2 * np.pi) for g in gears}
    return min(gears, key=lambda g: abs(rpm[g] - target_rpm))
