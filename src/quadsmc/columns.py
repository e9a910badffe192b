"""What the files of a run hold: every ``trajectory.csv`` column and every
``metrics.json`` key, with its unit and meaning.  ``quadsmc run`` writes
:func:`columns_json` as ``columns.json`` beside each trajectory;
``docs/outputs.md`` is the same text for people (a test keeps them in step).
"""

from __future__ import annotations

from .sim.layout import COMMON_COLUMNS
from .state import CHANNELS

_ANGLE = {"phi": "roll", "theta": "pitch", "psi": "yaw"}


def trajectory_columns(columns: tuple[str, ...] | None = None) -> dict[str, dict[str, str]]:
    """``{column: {"unit": ..., "meaning": ...}}`` for every column of a
    trajectory (``columns``: the common ones, then the flying controller's
    info columns; default: those of the thesis ASMC)."""
    out: dict[str, dict[str, str]] = {
        "t": {"unit": "s", "meaning": "time of the sample"}}
    for c in ("x", "y", "z"):
        out[c] = {"unit": "m", "meaning": f"position {c}, world frame (z up)"}
    for c, name in _ANGLE.items():
        out[c] = {"unit": "rad", "meaning": f"{name} angle (ZYX Euler)"}
    for c in ("x", "y", "z"):
        out[f"d{c}"] = {"unit": "m/s", "meaning": f"velocity d{c}/dt, world frame"}
    for c, name in _ANGLE.items():
        out[f"d{c}"] = {"unit": "rad/s", "meaning": f"{name} angle rate d{c}/dt"}
    out["U1"] = {"unit": "N", "meaning": "collective thrust the controller commands (3.32)"}
    for k, name in ((2, "roll"), (3, "pitch"), (4, "yaw")):
        out[f"U{k}"] = {"unit": "N m", "meaning": f"{name} torque the controller commands (3.32)"}
    for k in range(1, 5):
        out[f"w{k}"] = {"unit": "rad/s", "meaning": f"rotor {k} speed, the plant's rotor state "
                                                   f"(plus configuration, 3.32)"}
    for c in ("x", "y", "z"):
        out[f"{c}_ref"] = {"unit": "m", "meaning": f"reference position {c}"}
    for c, name in _ANGLE.items():
        out[f"{c}_ref"] = {"unit": "rad", "meaning": f"desired {name} angle ({c}_ref of psi "
                                                     f"from the reference, phi/theta from the "
                                                     f"position loop)"}
    unit = {"phi": "rad", "theta": "rad", "psi": "rad", "z": "m", "x": "m", "y": "m"}
    for c in CHANNELS:
        out[f"gamma_{c}"] = {"unit": "-", "meaning": f"adaptive switching gain Gamma of "
                                                    f"channel {c} (controller state)"}
    for c in CHANNELS:
        out[f"s_{c}"] = {"unit": f"{unit[c]}/s", "meaning": f"sliding variable s of channel "
                                                            f"{c} (lam e + de + ki I)"}
    for c in CHANNELS:
        out[f"v_{c}"] = {"unit": f"{unit[c]}/s^2", "meaning": f"super-twisting integral v of "
                                                            f"channel {c}, dv/dt = -k2 sign(s)"}
    out["U1_applied"] = {"unit": "N", "meaning": "collective thrust the actuator applied "
                                                 "(after rotor limits)"}
    for k in (2, 3, 4):
        out[f"U{k}_applied"] = {"unit": "N m", "meaning": f"torque U{k} the actuator applied "
                                                         f"(after rotor limits)"}
    out["ax_cmd"] = {"unit": "m/s^2", "meaning": "x acceleration the position loop asks for"}
    out["ay_cmd"] = {"unit": "m/s^2", "meaning": "y acceleration the position loop asks for"}
    out["az_cmd"] = {"unit": "m/s^2", "meaning": "z acceleration the position loop asks for"}
    out["dphi_ref"] = {"unit": "rad/s", "meaning": "desired roll rate (command filter)"}
    out["dtheta_ref"] = {"unit": "rad/s", "meaning": "desired pitch rate (command filter)"}
    for a, name in (("p", "roll"), ("q", "pitch"), ("r", "yaw")):
        out[f"alpha_hat_{a}"] = {"unit": "rad/s^2", "meaning": f"INDI: filtered body {name} "
                                                             f"acceleration estimate"}
        out[f"tau_hat_{a}"] = {"unit": "N m", "meaning": f"INDI: filtered modelled body {name} "
                                                         f"torque"}
        out[f"dtau_{a}"] = {"unit": "N m", "meaning": f"INDI: body {name} torque increment "
                                                      f"J (nu - alpha_hat)"}
    out["m_hat"] = {"unit": "kg", "meaning": "the controller's mass estimate"}
    out["att_err"] = {"unit": "-", "meaning": "attitude error: the norm of e_R = "
                                             "vee(R_d^T R - R^T R_d)/2 (se3)"}
    out["att_psi"] = {"unit": "-", "meaning": "attitude error function Psi = tr(I - R_d^T R)/2 "
                                             "(se3)"}
    out["rate_err"] = {"unit": "rad/s", "meaning": "angular velocity error: the norm of "
                                                  "e_Omega (se3)"}
    out["force_des"] = {"unit": "N", "meaning": "magnitude of the desired force F (se3; U1 is "
                                              "its component along the body z axis)"}
    # pid (control/pid.py): body-rate set point, inner-loop integrators
    for c, name in (("p", "roll"), ("q", "pitch"), ("r", "yaw")):
        out[f"{c}_ref"] = {"unit": "rad/s", "meaning": f"body {name} rate set point {c} "
                                                       f"(attitude loop)"}
    rate = {"phi": "p", "theta": "q", "psi": "r"}
    for c in CHANNELS:
        what = (f"integrator of the body-rate loop ({rate[c]}) of channel {c}" if c in rate
                else f"integrator of the velocity loop (d{c}) of channel {c}")
        out[f"integ_{c}"] = {"unit": "rad/s^2" if c in rate else "m/s^2", "meaning": what}
    # lqr (control/lqr.py): integral states, thrust deviation, tilt limit
    for c in ("x", "y", "z"):
        out[f"xi_{c}"] = {"unit": "m s", "meaning": f"integral of the {c} error ({c} - {c}_ref)"}
    out["xi_psi"] = {"unit": "rad s", "meaning": "integral of the yaw error (psi - psi_ref)"}
    out["du1"] = {"unit": "N", "meaning": "thrust deviation from hover m g (before the tilt "
                                          "compensation)"}
    out["tilt_clip"] = {"unit": "0/1", "meaning": "1 where the tilt set point was limited "
                                                  "to tilt_max"}
    for c, (name, u) in {"phi": ("roll", "rad/s^2"), "theta": ("pitch", "rad/s^2"),
                         "psi": ("yaw", "rad/s^2"), "z": ("z", "m/s^2")}.items():
        out[f"dhat_{c}"] = {"unit": u, "meaning": f"the estimator's disturbance estimate on "
                                                  f"the {name} acceleration, taken out in "
                                                  f"the equivalent control"}
    out["saturated"] = {"unit": "0/1", "meaning": "1 where the actuator command was clipped "
                                                  "(rotor limits) at this sample"}
    # asmc-claims' take-off supervisor (control/smc/takeoff.py)
    out["phase"] = {"unit": "-", "meaning": "take-off phase: 0.5 probe (mass check), 1 boost, "
                                            "2 coast, 3 flare, 4 handed over to the law, 5 the "
                                            "law alone (0: take-off off)"}
    if columns is None:
        from .control.registry import CONTROLLERS
        columns = COMMON_COLUMNS + CONTROLLERS["asmc"].info.columns()
    missing = [c for c in columns if c not in out]
    assert not missing, f"undocumented trajectory columns {missing}"
    return {c: out[c] for c in columns}


#: channel metrics: (unit of a position channel, of an angle channel, meaning)
CHANNEL_METRICS = {
    "settling_time": ("s", "s", "step channels only: first time after which |y - ref| stays "
                                "within band x step size to the end (inf: never, null in JSON)"),
    "overshoot": ("%", "%", "step channels only: peak beyond the final reference, percent of "
                            "the step"),
    "rise_time": ("s", "s", "step channels only: 10 % to 90 % of the step"),
    "steady_state_error": ("m", "rad", "|mean(ref - y)| over the last second"),
    "max_abs_error": ("m", "rad", "max |ref - y| over t >= t_from"),
    "rmse": ("m", "rad", "root-mean-square of ref - y over t >= t_from"),
    "iae": ("m s", "rad s", "integral of |ref - y| dt over t >= t_from"),
    "itae": ("m s^2", "rad s^2", "integral of t |ref - y| dt over t >= t_from"),
    "effort": ("N^2 s", "(N m)^2 s", "integral of u^2 dt over t >= t_from (u: U1 for z, "
                                     "U2/U3/U4 for phi/theta/psi)"),
    "chattering": ("N/s", "N m/s", "total variation of u per second over t >= t_from"),
}

METRICS_KEYS = {
    "scenario": ("-", "scenario name"),
    "case": ("-", "case name (the scenario's name when it has no [[cases]])"),
    "mode": ("-", "ideal | physical"),
    "model": ("-", "plant model: reduced | newton-euler"),
    "actuator": ("-", "ideal | rotors"),
    "controller": ("-", "controller name"),
    "adaptive_law": ("-", "integral | proportional | fixed"),
    "status": ("-", "finished | diverged | left-envelope | grounded | saturated | off-track "
                    "(see docs/outputs.md; quadsmc.status)"),
    "kernel_status": ("-", "what the simulation kernel reported: finished | diverged | "
                           "left-envelope"),
    "t_end": ("s", "time of the last logged sample"),
    "duration": ("s", "the scenario's duration"),
    "seed": ("-", "seed of every random draw (sensor noise)"),
    "plant": ("SI", "the plant's overrides of the airframe preset: [params] merged with the "
                    "case's plant table"),
    "overrides": ("-", "what changed the scenario file: the --set list (gains-file entries "
                       "first) and the gains file"),
    "t_from": ("s", "start of the error window of the metrics"),
    "band": ("-", "settling band (fraction of the step; m or rad on tracking channels)"),
    "peaks": ("N, N m", "U1..U4 maxima and minima (U*_max, U*_min)"),
    "step_channels": ("-", "channels whose reference is constant: step metrics"),
    "tracking_channels": ("-", "channels whose reference moves: no step metrics"),
    "channels": ("-", "per channel (x, y, z, phi, theta, psi) the metrics of "
                      "CHANNEL_METRICS"),
    "saturation_fraction": ("-", "fraction of the metrics window's samples with the actuator "
                                 "at its limit (saturated flag, or a rotor within 0.1 % of "
                                 "w_max); status saturated: above 0.5 "
                                 "(quadsmc.status.limit_fraction)"),
    "disturbance_recovery": ("s", "flights with a step disturbance: seconds after its start "
                                  "(after_t0) and its end (after_t1) until |e_x|, |e_y|, |e_z| "
                                  "<= band (0.01 m, claim C6's) for good, within window (5 s), "
                                  "and the worse (worst); 0: never left the band; null: not "
                                  "back within the window, or the flight ends before the "
                                  "step; the key is null without a disturbance"),
}


def columns_json(columns: tuple[str, ...] | None = None) -> dict:
    """The content of ``columns.json`` for a trajectory of ``columns``."""
    return {
        "trajectory.csv": trajectory_columns(columns),
        "metrics.json": {k: {"unit": u, "meaning": m} for k, (u, m) in METRICS_KEYS.items()},
        "metrics.json channels": {k: {"unit_position": p, "unit_angle": a, "meaning": m}
                                  for k, (p, a, m) in CHANNEL_METRICS.items()},
    }
