"""The model's inputs and the descriptions of its output vocabulary (the columns of every CSV).

SymPy-free: the runtime's scenarios check input names against `INPUTS`, and it reads the
descriptions from the manifest (CF ``long_name`` attributes).
"""

from __future__ import annotations

#: Inputs u(t) given by the driver or the test programme: (name, unit, description).
INPUTS: tuple[tuple[str, str, str], ...] = (
    ("delta_sw", "rad", "steering-wheel angle"),
    ("phi_p", "rad", "fuel-control pedal angle"),
    ("M_b", "N*m", "total brake torque, split by brake_front"),
    ("gear", "-", "selected gear, 1..5 (piecewise constant)"),
    ("clutch", "-", "clutch command, 0 open .. 1 closed (sets the clutch capacity)"),
    ("M_b_fl", "N*m", "brake torque demand of the front-left wheel, on top of its share of M_b"),
    ("M_b_fr", "N*m", "brake torque demand of the front-right wheel, on top of its share of M_b"),
    ("M_b_rl", "N*m", "brake torque demand of the rear-left wheel, on top of its share of M_b"),
    ("M_b_rr", "N*m", "brake torque demand of the rear-right wheel, on top of its share of M_b"),
    ("mu_fl", "-", "friction factor of the road under the front-left wheel (multiplies mu; default 1)"),
    ("mu_fr", "-", "friction factor of the road under the front-right wheel (multiplies mu; default 1)"),
    ("mu_rl", "-", "friction factor of the road under the rear-left wheel (multiplies mu; default 1)"),
    ("mu_rr", "-", "friction factor of the road under the rear-right wheel (multiplies mu; default 1)"),
)

_WHEEL = {1: "front left", 2: "front right", 3: "rear left", 4: "rear right"}

DESCRIPTIONS = {
    "t": "time",
    "x_c": "centre of mass, x in the road frame",
    "y_c": "centre of mass, y in the road frame",
    "z_c": "centre of mass, z in the road frame",
    "psi": "yaw angle",
    "theta": "pitch angle",
    "phi": "roll angle",
    "v": "horizontal speed of the centre of mass",
    "vx_b": "velocity of the centre of mass along the body x axis",
    "vy_b": "velocity of the centre of mass along the body y axis",
    "ax_b": "acceleration of the centre of mass along the body x axis",
    "ay_b": "acceleration of the centre of mass along the body y axis",
    "yaw_rate": "yaw rate about the body z axis",
    "beta": "sideslip angle at the centre of mass",
    "delta": "steer angle of the front wheels",
    "omega_d": "crankshaft speed",
    "n_d": "crankshaft speed in rpm",
    "M_e": "effective engine torque",
    "M_c": "torque of the driveline at the crank",
    "q_c": "cyclic fuel delivery",
    "h": "fuel-pump rack position",
    "phi_p": "fuel-control pedal angle",
    "delta_sw": "steering-wheel angle",
    "gear": "selected gear",
    "clutch": "clutch command, 0 open .. 1 closed",
    "omega_cl": "clutch slip speed, crank side",
    "P_cl": "power dissipated by clutch slip",
    "dl_twist": "twist of the driveline spring, at the wheels",
    "n_dof": "number of degrees of freedom",
}
for _i, _w in _WHEEL.items():
    DESCRIPTIONS.update(
        {
            f"omega_w{_i}": f"spin rate of wheel {_i} ({_w})",
            f"N{_i}": f"normal load of wheel {_i} ({_w})",
            f"Fx{_i}": f"longitudinal tyre force of wheel {_i} ({_w}), in its heading",
            f"Fy{_i}": f"lateral tyre force of wheel {_i} ({_w}), in its heading",
            f"kappa{_i}": f"slip ratio of wheel {_i} ({_w})",
            f"alpha{_i}": f"slip angle of wheel {_i} ({_w})",
            f"mode{_i}": f"mode of wheel {_i} ({_w}): 1 rolling, 0 slipping",
            f"vs{_i}": f"sliding velocity of wheel {_i} ({_w})",
            f"incl{_i}": f"inclination of wheel {_i} ({_w}), ISO: about its heading, top towards -y",
            f"Mx{_i}": f"overturning moment of tyre {_i} ({_w}), about its heading",
            f"My{_i}": f"rolling-resistance moment of tyre {_i} ({_w}), about its spin axis",
            f"Mz_tyre{_i}": f"aligning moment of tyre {_i} ({_w}), about the road normal",
            f"M_brake{_i}": f"brake torque of wheel {_i} ({_w}) behind its actuator",
        }
    )


def describe(name: str) -> str:
    """The description of an output column (its name where none is written)."""
    return DESCRIPTIONS.get(name, name)
