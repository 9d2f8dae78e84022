"""A road composed into a model's DAE at run time, the way the driver is (runtime/driver/closed_loop.py).

`road_model(model, road)` returns a `Model` whose DAE is ``model``'s with:

- friction: each wheel's friction-factor input (``mu_fl`` .. ``mu_rr``, a factor on the
  tyre's own friction) set to mu_road / mu_nominal, mu_road the road's friction at that
  wheel's contact point and mu_nominal the tyre's own friction coefficient: the model's
  parameter ``mu`` for the ``mf`` and ``tanh`` tyres (so the friction at the wheel is
  mu_road), the composed parameter ``road_mu_nominal`` for tyre files (the friction of
  the surface the file was measured on, default 1). A road that sets no friction leaves
  the factor inputs as they are;
- slopes: the model's plane road has the parameters ``alpha_x`` and ``alpha_y`` (positive
  downhill along N.x, N.y); for a road without relief (grade and bank, friction roads)
  they are replaced by -atan(dz/dx) and -atan(dz/dy) of the road at the centre of mass
  (x_c, y_c): the local tangent plane under the car;
- height: for a road with relief (obstacles, sine roads, random profiles, height maps,
  OpenCRG files) each wheel's road inputs ``z_road1..4``, ``sx_road1..4``, ``sy_road1..4``
  (derive/elements/suspension.py: the height along N.z under the wheel and its slopes
  dz/dx, dz/dy) are the road's at that wheel's contact point, so the corner spring (or the
  -hop tyre) deflects over the surface and the contact point follows it. The plane's
  ``alpha_x``, ``alpha_y`` are then the model's parameters (0: level), and the road's
  heights are heights above that plane; the normal loads keep the plane's normal (for
  slopes of a few per cent).

The contact points are the wheel centres' ground projections from the state, x_c, y_c
and yaw psi with the corner positions (a, t_f/2), (a, -t_f/2), (-b, t_r/2), (-b, -t_r/2)
in the body's heading frame (roll and pitch are left out: a few millimetres). The road's
data (`Surface.data`) are the composed model's parameters ``road_0`` ... (`road_parameters`),
after the car's: a new road of the same kind and grid size class (`Surface.key`) compiles
nothing, and the DAE's Jacobians with respect to the data are structural zeros (the data are
read, never differentiated), so derivatives with respect to the car's parameters cost what
they cost without a road.

The composed Functions are MX: they call the car's own SX Functions (with derivatives from
their whole Jacobian) and the look-up `surface.surface_function` at each wheel, which reads
the data in the parameter vector in place; expanding them to SX would copy the data into
every look-up, and CasADi refuses it (the look-up's indexing has no SX form). What is built
on them (runtime/integrate/functions.py, trim.py, the driver's closed loop) builds in MX
too. The outputs gain
``z_road1..4`` and ``mu_road1..4`` under the wheels (1 fl, 2 fr, 3 rl, 4 rr).

A model without the road inputs (a model set of one's own without them) takes no road
with relief; `under_wheels` computes a road's heights and frictions along a run's
trajectory.
"""

from __future__ import annotations

import copy
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from vehicle_eom.derive.corners import WHEEL_SUFFIX
from vehicle_eom.runtime.arguments import check
from vehicle_eom.runtime.errors import ArgumentTypeError, ParameterError
from vehicle_eom.runtime.model import Model
from vehicle_eom.runtime.road.surface import surface_function

if TYPE_CHECKING:  # kinds.py imports this module for Road.under_wheels
    from vehicle_eom.runtime.road.kinds import Road

WHEELS = tuple(WHEEL_SUFFIX.values())
OUTPUTS = {**{f"z_road{i}": ("m", f"road height under wheel {i} ({w})") for i, w in enumerate(WHEELS, 1)},
           **{f"mu_road{i}": ("-", f"road friction coefficient under wheel {i} ({w})")
              for i, w in enumerate(WHEELS, 1)}}  # fmt: skip
RELIEF = ("model {variant} has no road-height inputs ({missing}), so its road is a plane and this {kind} road's "
          "relief cannot enter it; run a package variant (README, Roads), give your model's suspension "
          "element the inputs of derive/elements/suspension.py ROAD_INPUTS, or run a grade or friction road")
#: the road inputs of a wheel (derive/elements/suspension.py ROAD_INPUTS) and the surface's value each takes
ROAD_INPUTS = (("z_road", 0), ("sx_road", 1), ("sy_road", 2))  # fmt: skip


def road_parameters(road: Road) -> dict[str, float]:
    """The composed model's road parameters (``road_0`` ...) of ``road``: its `Surface.data`."""
    return {f"road_{k}": float(v) for k, v in enumerate(road.surface().data())}


def wheel_points(X: dict, P: dict):
    """[(x, y)] of the four contact points (fl, fr, rl, rr) from the state and the corner positions."""
    c, s = ca.cos(X["psi"]), ca.sin(X["psi"])
    corners = ((P["a"], P["t_f"] / 2), (P["a"], -P["t_f"] / 2), (-P["b"], P["t_r"] / 2), (-P["b"], -P["t_r"] / 2))
    return [(X["x_c"] + c * lx - s * ly, X["y_c"] + s * lx + c * ly) for lx, ly in corners]


def _nominal(model: Model, P: dict, extra: dict):
    return P["mu"] if model.spec.get("tyre", "mf") in ("mf", "tanh") and "mu" in P else extra["road_mu_nominal"]


def road_model(model: Model, road: Road) -> Model:
    """``model`` with ``road`` inside its DAE (a new Model; see the module docstring)."""
    check("road_model", "model", model, Model, hint="load it with ve.load_model(VARIANT)")
    if not callable(getattr(road, "surface", None)):  # a `kinds.Road` (kinds imports this module)
        raise ArgumentTypeError(f"road_model: road must be a Road, got {road!r} ({type(road).__name__}); build it "
                                "with ve.Road.of(kind=..., ...) or ve.read_road(FILE)")  # fmt: skip
    surface = road.surface()
    relief = surface.relief
    height_inputs = [f"{n}{i}" for i in range(1, 5) for n, _ in ROAD_INPUTS]
    missing = [n for n in height_inputs if n not in model.input_names]
    if relief and missing:
        raise ParameterError(RELIEF.format(variant=model.variant, missing=", ".join(missing[:3]) + " ...",
                                           kind=road.kind))  # fmt: skip
    if model.variable_dof:
        raise ParameterError(f"a road runs on smooth variants; {model.variant} has variable DOF")
    pn, un = model.parameter_names, model.input_names
    data = road_parameters(road)
    extra_p = ["road_mu_nominal", *data]
    friction = surface.friction
    set_here = ([f"mu_{w}" for w in WHEELS] if friction else []) + (height_inputs if relief else [])
    new_u = [n for n in un if n not in set_here]
    # in MX: the car's own (SX) Functions and the road's look-ups are called, never expanded, so
    # the look-ups read the road's data in the parameter vector in place (surface.py)
    n_car = len(pn) + 1  # the car's parameters and road_mu_nominal
    t, x, z = ca.MX.sym("t"), ca.MX.sym("x", model.nx), ca.MX.sym("z", model.nz)
    u, pc, p = ca.MX.sym("u", len(new_u)), ca.MX.sym("pc", n_car), ca.MX.sym("p", n_car + len(data))
    P = {n: pc[k] for k, n in enumerate(pn)}
    E = {"road_mu_nominal": pc[len(pn)]}
    U = {n: u[k] for k, n in enumerate(new_u)}
    X = {n: x[k] for k, n in enumerate(model.state_names)}
    f = surface_function(*surface.key(), offset=n_car, size=p.numel())
    at = [f(ca.vertcat(px, py), p) for px, py in wheel_points(X, P)]
    cog = f(ca.vertcat(X["x_c"], X["y_c"]), p) if not relief else None
    mu_nom = _nominal(model, P, E)
    values = {f"mu_{w}": at[i][3] / mu_nom for i, w in enumerate(WHEELS)} if friction else {}
    if relief:
        values |= {f"{n}{i + 1}": at[i][k] for i in range(4) for n, k in ROAD_INPUTS}
    uv = ca.vertcat(*[values[n] if n in values else U[n] for n in un])
    slopes = {} if relief else {"alpha_x": -ca.atan(cog[1]), "alpha_y": -ca.atan(cog[2])}
    pv = ca.vertcat(*[slopes.get(n, P[n]) for n in pn])
    mu_out = [a[3] if friction else mu_nom * U[f"mu_{w}"] for a, w in zip(at, WHEELS)]
    inner = [t, x, z, u, pc, p]

    def composed(name, outs, out_names):
        # the car's parameters from a short slice of p, the data read in p itself and not
        # differentiated: the p-Jacobians' data columns are structural zeros, and building
        # them costs what the car's parameters cost
        core = ca.Function(f"{name}_on_road", inner, outs, ["t", "x", "z", "u", "pc", "p"], out_names,
                           {"is_diff_in": [True] * 5 + [False], "jac_penalty": 0})  # fmt: skip
        a = [ca.MX.sym(n, v.sparsity()) for n, v in zip("txzu", (t, x, z, u))] + [ca.MX.sym("p", p.sparsity())]
        return ca.Function(name, a, core.call([*a[:4], a[4][:n_car], a[4]]), ["t", "x", "z", "u", "p"], out_names,
                           {"jac_penalty": 0})  # fmt: skip

    car = {k: _whole_jacobian(getattr(model, k)) for k in ("dae", "outputs", "energy", "steady")}
    ode, alg = car["dae"](t, x, z, uv, pv)
    dae = composed("dae", [ode, alg], ["ode", "alg"])
    outputs = composed("outputs", [ca.vertcat(car["outputs"](t, x, z, uv, pv), *[a[0] for a in at], *mu_out)],
                       ["y"])  # fmt: skip
    energy = composed("energy", list(car["energy"](t, x, z, uv, pv)), list(model.energy.name_out()))
    steady = None
    if model.steady is not None:
        steady = composed("steady", [car["steady"](t, x, z, uv, pv)], ["res"])
    jac = _jacobians(dae, list(model.jac_dae.name_out()))
    variant, manifest = _manifest(model, road, new_u, extra_p, data)
    # a vehicle on a road is still the vehicle that a driver or the chassis controllers compose with
    return Model(variant, model.model_dir, manifest, dae, outputs, energy, jacobians=jac, steady=steady,
                 vehicle=model.vehicle)  # fmt: skip


def _whole_jacobian(fn: ca.Function | None) -> ca.Function | None:
    """``fn`` (SX) whose derivatives in any number of directions come from its whole Jacobian (one
    call, CasADi's ``jac_penalty`` 0), not one sweep per direction: an MX graph calling it then
    differentiates it as cheaply as the car alone."""
    if fn is None or not fn.is_a("SXFunction"):
        return fn
    ins = fn.sx_in()
    return ca.Function(fn.name(), ins, fn.call(ins), fn.name_in(), fn.name_out(), {"jac_penalty": 0})


def _jacobians(dae: ca.Function, out_names: list[str]) -> ca.Function:
    """jac_dae of a composed ``dae``: d(ode, alg)/d(x, z, p)."""
    args = dae.mx_in()
    ode, alg = dae(*args)
    x, z, p = args[1], args[2], args[4]
    return ca.Function("jac_dae", args, [ca.jacobian(ode, x), ca.jacobian(ode, z), ca.jacobian(ode, p),
                                         ca.jacobian(alg, x), ca.jacobian(alg, z), ca.jacobian(alg, p)],
                       dae.name_in(), out_names)  # fmt: skip


def _manifest(model: Model, road: Road, new_u, extra_p, data) -> tuple[str, dict]:
    manifest = copy.deepcopy(model.manifest)
    variant = f"{model.variant}+road({road.kind})"
    info = copy.deepcopy(model.info)
    in_info = {d["name"]: d for d in info.get("inputs", manifest["inputs"])}
    info["inputs"] = [in_info[n] for n in new_u]
    info["outputs"] = info["outputs"] + [{"name": n, "unit": a, "description": d} for n, (a, d) in OUTPUTS.items()]
    info["spec"] = dict(info["spec"], road=road.kind)
    manifest["parameters"].append({"name": "road_mu_nominal", "unit": "-", "default": 1.0, "low": 0.05,
                                   "high": 5.0, "strict_low": True, "source": "runtime/road/compose.py",
                                   "description": "friction coefficient of the surface a tyre file describes"})
    for name, value in data.items():
        manifest["parameters"].append({"name": name, "unit": "-", "default": value, "low": -1e9, "high": 1e9,
                                       "strict_low": False, "source": f"the {road.kind} road's data",
                                       "description": "road grid data (runtime/road/surface.py)"})  # fmt: skip
    manifest["inputs"] = info["inputs"]
    manifest["variants"] = {variant: info}
    # the graph depends on the grid's size too: two grids of one kind are two models (`choice.model_key`)
    manifest["manifest_hash"] = f"{model.manifest.get('manifest_hash')}+road{road.key()}"
    return variant, manifest


def under_wheels(road: Road, solution, params: dict | None = None) -> dict[str, np.ndarray]:
    """``z_road1..4`` (m) and ``mu_road1..4`` (-) along a run: the road at each wheel's contact point.

    ``params``: the corner positions a, b, t_f, t_r (m); by default the run's own
    (``solution.parameters`` when it carries them).
    """
    P = dict(params or {})
    for key in ("a", "b", "t_f", "t_r"):
        if key not in P:
            try:
                P[key] = float(solution.parameters[key])
            except (AttributeError, KeyError, TypeError) as err:
                raise ParameterError(f"under_wheels: give params with {key} (m); the run does not carry it") \
                    from err  # fmt: skip
    X = {n: np.asarray(solution.state(n)) for n in ("x_c", "y_c", "psi")}
    out = {}
    surface = road.surface()
    for i, (px, py) in enumerate(wheel_points(X, P), 1):
        r = surface.at(np.asarray(px, float), np.asarray(py, float))
        out[f"z_road{i}"], out[f"mu_road{i}"] = np.ravel(r["z"]), np.ravel(r["mu"])  # one value per time
    return out
