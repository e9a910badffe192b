"""Frozen, validated parameter sets with units, and their presets.

* :class:`Airframe` - the vehicle: Table 5.1 or Appendix B of the thesis, plus
  the numbers the thesis does not give (rotor limit, motor lag, ground), and
  its rotor geometry (``frame``: the thesis's plus configuration, an X
  configuration, or custom rotor positions and spins).
* :class:`Gains` - sliding-surface slopes, adaptation gains and switching
  gains per channel, in the channel order of :data:`quadsmc.state.CHANNELS`.

Each becomes a flat float array for the compiled kernel (``to_array``); the
slot indices are the ``A_*`` and ``G_*`` constants below.

Rotor geometry (docs/controllers.md, "Rotor geometry").  Rotor i sits at
(x_i, y_i) in the body plane (body x forward, y left, z up, relative to the
centre of mass), its thrust b w_i^2 along body +z, and spins with
``spin_i = +1`` counter-clockwise seen from above (angular velocity along body
+z) or -1 clockwise.  Its drag torque on the body is -spin_i d w_i^2 about
body z (the reaction to the torque that drives it).  With the squared speeds
s = (w1^2, .., w4^2) the collective thrust and the body torques are U = M s,

    M = [[ b,          b,          b,          b        ],    U1 [N]
         [ b y_1,      b y_2,      b y_3,      b y_4    ],    U2 = sum y_i T_i [N m]
         [-b x_1,     -b x_2,     -b x_3,     -b x_4    ],    U3 = -sum x_i T_i [N m]
         [-d spin_1,  -d spin_2,  -d spin_3,  -d spin_4 ]]    U4 [N m]

and the residual rotor speed of the gyroscopic term is Omega = -sum spin_i w_i.
The thesis's plus configuration (3.32) is rotors 1..4 at (-L, 0), (0, -L),
(L, 0), (0, L) with spins (+1, -1, +1, -1): then M is (3.32) entry for entry.
``frame = "x"`` is the plus frame turned 45 degrees counter-clockwise (same
numbering and spins, rotors at L/sqrt(2) (-1, -1), (1, -1), (1, 1), (-1, 1));
``frame = "custom"`` takes ``rotor_xy`` and ``rotor_spin``.  The coefficients
b and d are the same for every rotor.

The flat array appends, after the numeric fields, the frame code
(:data:`FRAME_PLUS` = 0: the kernel uses the closed form of (3.32), bit for bit
what it always did; :data:`FRAME_GENERAL` = 1: the matrices), M and its
inverse (row major) and the four spins.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .errors import QuadsmcError
from .state import CHANNELS, N_CH

Pos = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNeg = Annotated[float, Field(ge=0, allow_inf_nan=False)]


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class Airframe(_Frozen):
    """Quadrotor parameters (SI units)."""

    m: Pos = Field(0.5, description="mass [kg]")
    L: Pos = Field(0.23, description="arm length [m]")
    b: Pos = Field(3.13e-5, description="thrust coefficient [N s^2]")
    d: Pos = Field(7.5e-7, description="drag (yaw) coefficient [N m s^2]")
    Im: NonNeg = Field(6e-5, description="rotor inertia [kg m^2]")
    Ixx: Pos = Field(7.5e-3, description="inertia about body x [kg m^2]")
    Iyy: Pos = Field(7.5e-3, description="inertia about body y [kg m^2]")
    Izz: Pos = Field(1.3e-2, description="inertia about body z [kg m^2]")
    g: Pos = Field(9.8, description="gravity [m/s^2]")
    w_max: Pos = Field(920.0, description="rotor speed limit [rad/s] (Appendix B's 920)")
    motor_tau: NonNeg = Field(0.02, description="first-order motor time constant [s] (physical mode)")
    ground_k: Pos = Field(5000.0, description="ground contact stiffness [N/m] (3.14)")
    ground_c: NonNeg = Field(50.0, description="ground contact damping [N s/m]")
    frame: Literal["plus", "x", "custom"] = Field(
        "plus", description="rotor geometry: plus (the thesis's, 3.32) | x (plus turned 45 "
                            "deg, arm length L) | custom (rotor_xy, rotor_spin)")
    rotor_xy: tuple[tuple[float, float], tuple[float, float], tuple[float, float],
                    tuple[float, float]] | None = Field(
        None, description="custom frame: rotor 1..4 positions (x, y) in the body plane, "
                          "from the centre of mass, body x forward, y left [m]")
    rotor_spin: tuple[int, int, int, int] | None = Field(
        None, description="custom frame: rotor 1..4 spins, +1 counter-clockwise seen from "
                          "above (angular velocity along body +z), -1 clockwise [-]")

    def model_post_init(self, _ctx) -> None:
        custom = self.frame == "custom"
        for name in ("rotor_xy", "rotor_spin"):
            given = getattr(self, name) is not None
            if custom and not given:
                raise QuadsmcError(f"{name}: required with frame = 'custom' "
                                   f"(rotors 1..4)")
            if given and not custom:
                raise QuadsmcError(f"{name}: only with frame = 'custom' (frame is "
                                   f"{self.frame!r})")
        if custom:
            for i, (x, y) in enumerate(self.rotor_xy):
                if not (math.isfinite(x) and math.isfinite(y)):
                    raise QuadsmcError(f"rotor_xy.{i}: must be finite")
            for i, s in enumerate(self.rotor_spin):
                if s not in (-1, 1):
                    raise QuadsmcError(f"rotor_spin.{i} = {s}: allowed: -1 or +1")
            M = self.mixer_matrix()
            if abs(np.linalg.det(M)) < 1e-12 * np.prod(np.abs(M).sum(axis=1)):
                raise QuadsmcError("rotor_xy: the rotors cannot control thrust, roll, "
                                   "pitch and yaw independently (the mixer is singular)")
            if not np.all(np.linalg.inv(M)[:, 0] > 0.0):
                raise QuadsmcError("rotor_xy: pure thrust would need a rotor to pull "
                                   "down (the centre of mass must lie inside the rotors)")

    def rotor_positions(self) -> np.ndarray:
        """(4, 2) rotor positions (x_i, y_i) in the body plane [m] (module docstring)."""
        L = self.L
        if self.frame == "plus":
            return np.array([[-L, 0.0], [0.0, -L], [L, 0.0], [0.0, L]])
        if self.frame == "x":
            a = L * math.sqrt(0.5)
            return np.array([[-a, -a], [a, -a], [a, a], [-a, a]])
        return np.array(self.rotor_xy, dtype=np.float64)

    def spins(self) -> np.ndarray:
        """(4,) rotor spins, +1 counter-clockwise seen from above, -1 clockwise."""
        if self.frame == "custom":
            return np.array(self.rotor_spin, dtype=np.float64)
        return np.array([1.0, -1.0, 1.0, -1.0])

    def mixer_matrix(self) -> np.ndarray:
        """M of U = M (w1^2, .., w4^2), U = (U1 [N], U2, U3, U4 [N m]) (module docstring);
        for the plus frame, (3.32) entry for entry."""
        r, s = self.rotor_positions(), self.spins()
        b, d = self.b, self.d
        return np.array([[b, b, b, b],
                         [b * r[i, 1] for i in range(4)],
                         [-b * r[i, 0] for i in range(4)],
                         [-d * s[i] for i in range(4)]])

    # aerodynamics (model/aero.py, docs/wind.md): zero in the thesis presets
    c_dx: NonNeg = Field(0.0, description="parasitic drag along body x [N/(m/s)^2]")
    c_dy: NonNeg = Field(0.0, description="parasitic drag along body y [N/(m/s)^2]")
    c_dz: NonNeg = Field(0.0, description="parasitic drag along body z [N/(m/s)^2]")
    k_d: NonNeg = Field(0.0, description="rotor drag in the rotor plane, per rotor speed "
                                         "[N/(m/s) per rad/s]")
    k_z: NonNeg = Field(0.0, description="rotor inflow drag along body z, per rotor speed "
                                         "[N/(m/s) per rad/s]")

    def to_array(self) -> np.ndarray:
        """The flat array of the kernel: the numeric fields (``AIRFRAME_FIELDS``), then
        the frame code, M, M^-1 (row major) and the spins (``A_FRAME`` ...)."""
        M = self.mixer_matrix()
        code = FRAME_PLUS if self.frame == "plus" else FRAME_GENERAL
        return np.concatenate([[float(getattr(self, f)) for f in AIRFRAME_FIELDS], [code],
                               M.ravel(), np.linalg.inv(M).ravel(), self.spins()])


#: the numeric fields, in the order of the flat array
AIRFRAME_FIELDS = ("m", "L", "b", "d", "Im", "Ixx", "Iyy", "Izz", "g", "w_max", "motor_tau",
                   "ground_k", "ground_c", "c_dx", "c_dy", "c_dz", "k_d", "k_z")
(A_M, A_L, A_B, A_D, A_IM, A_IXX, A_IYY, A_IZZ, A_G, A_WMAX, A_TAU,
 A_GK, A_GC, A_CDX, A_CDY, A_CDZ, A_KD, A_KZ) = range(len(AIRFRAME_FIELDS))
#: rotor geometry slots, appended: frame code, mixer M (4x4), M^-1 (4x4), spins (4)
A_FRAME = len(AIRFRAME_FIELDS)
A_MIX = A_FRAME + 1
A_MIXINV = A_MIX + 16
A_SPIN = A_MIXINV + 16
N_AIRFRAME = A_SPIN + 4
#: frame codes: the thesis's plus frame in closed form (3.32) | the general matrices
FRAME_PLUS, FRAME_GENERAL = 0, 1
FRAMES = ("plus", "x", "custom")

AIRFRAME_PRESETS: dict[str, dict[str, float]] = {
    # Table 5.1 (Nadda & Swarup, 2018)
    "thesis-table-5.1": dict(m=0.5, L=0.23, b=3.13e-5, d=7.5e-7, Im=6e-5,
                             Ixx=7.5e-3, Iyy=7.5e-3, Izz=1.3e-2, g=9.8),
    # the numbers inside the Appendix B code
    "thesis-appendix": dict(m=0.6, L=0.5, b=2.9842e-5, d=3.232e-7, Im=2.8385e-5,
                            Ixx=3.8278e-3, Iyy=3.8278e-3, Izz=7.6566e-3, g=9.81),
    # Table 5.1 with drag (docs/wind.md): parasitic drag of RotorPy's 0.5 kg
    # AscTec Hummingbird (c_D = rho C_D A / 2 with C_D A = 8.2e-3 m^2 sideways,
    # 1.6e-2 m^2 from above); rotor drag scaled so that its total at hover,
    # k sum(w_hover), equals the Hummingbird's (0.223 and 0.435 N/(m/s)) at
    # Table 5.1's hover speed (197.8 rad/s)
    "physical-drag": dict(m=0.5, L=0.23, b=3.13e-5, d=7.5e-7, Im=6e-5,
                          Ixx=7.5e-3, Iyy=7.5e-3, Izz=1.3e-2, g=9.8,
                          c_dx=5e-3, c_dy=5e-3, c_dz=1e-2, k_d=2.82e-4, k_z=5.50e-4),
}


def _channel_dict(default: float | dict[str, float]):
    return Field(default_factory=lambda: dict.fromkeys(CHANNELS, default)
                 if not isinstance(default, dict) else dict(default))


class Gains(_Frozen):
    """Controller gains per channel (phi, theta, psi, z, x, y).

    lam: slope of the PD sliding surface s = lam e + de (4.3) [1/s]
    beta: adaptation gain of dGamma/dt = |s|/beta (4.13) or Gamma = |s|/beta
    K: fixed switching gain of classical SMC (4.8); the thesis gives none: the
       defaults exceed the 1.8 wind (K > |delta|) while keeping U1 >= 0 in reaching
    eps: boundary-layer width of tanh(s/eps) (the thesis uses tanh(s): eps = 1)
    gamma0: initial adaptive gain
    gamma_max: upper bound of the adaptive gain (inf: unbounded, as in the thesis)
    kp: proportional reaching term, ds/dt = -kp s - Gamma sw(s/eps)  (thesis: 0)
    ki: integral term of the sliding surface s = lam e + de + ki int(e)  (thesis: 0)
    sigma: leakage of the integral adaptive law  (thesis: 0)
    dead: dead zone of the integral adaptive law, |s| below it adapts nothing  (thesis: 0)
    """

    lam: dict[str, Pos] = _channel_dict(
        {"phi": 37.0, "theta": 37.0, "psi": 10.0, "z": 30.0, "x": 6.0, "y": 6.0})
    beta: dict[str, Pos] = _channel_dict(
        {"phi": 0.15, "theta": 0.45, "psi": 0.015, "z": 0.015, "x": 0.015, "y": 0.015})
    K: dict[str, NonNeg] = _channel_dict(
        {"phi": 5.0, "theta": 5.0, "psi": 5.0, "z": 5.0, "x": 2.0, "y": 2.0})
    eps: dict[str, Pos] = _channel_dict(1.0)
    gamma0: dict[str, NonNeg] = _channel_dict(0.0)
    gamma_max: dict[str, Annotated[float, Field(gt=0)]] = _channel_dict(float("inf"))
    kp: dict[str, NonNeg] = _channel_dict(0.0)
    ki: dict[str, NonNeg] = _channel_dict(0.0)
    sigma: dict[str, NonNeg] = _channel_dict(0.0)
    dead: dict[str, NonNeg] = _channel_dict(0.0)

    def model_post_init(self, _ctx) -> None:
        for name in GAIN_FIELDS:
            extra = set(getattr(self, name)) - set(CHANNELS)
            if extra:
                raise QuadsmcError(f"gains.{name}.{sorted(extra)[0]}: unknown channel; "
                                   f"allowed: {', '.join(CHANNELS)}")

    def vector(self, name: str) -> np.ndarray:
        d = getattr(self, name)
        default = Gains.model_fields[name].default_factory()
        return np.array([d.get(c, default[c]) for c in CHANNELS], dtype=np.float64)


GAIN_FIELDS = ("lam", "beta", "K", "eps", "gamma0", "gamma_max", "kp", "ki", "sigma", "dead")

GAIN_PRESETS: dict[str, dict] = {
    # Table 5.2: lambda1..6 and beta1..6 mapped to phi, theta, psi, z, x, y as
    # in Appendix B (lambda3 = 10 is yaw, lambda4 = 30 altitude).
    "thesis-table-5.2": {
        "lam": {"phi": 37.0, "theta": 37.0, "psi": 10.0, "z": 30.0, "x": 6.0, "y": 6.0},
        "beta": {"phi": 0.15, "theta": 0.45, "psi": 0.015, "z": 0.015, "x": 0.015, "y": 0.015},
    },
    # the physical-flight ASMC (docs/physical-asmc.md): slower surfaces that
    # the rotors and 20 ms motors can follow, a proportional reaching term,
    # integral action, a bounded, leaky integral adaptive gain
    "physical-asmc": {
        # chosen by a batched random search (docs/physical-asmc.md): an attitude
        # loop slow enough for the 20 ms motors, a stiff yaw reaching term for the
        # 1.8 rad/s^2 yaw wind, a soft z surface whose integral is small (the mass
        # estimate carries the weight), a PI-like horizontal loop
        "lam": {"phi": 32.2, "theta": 32.2, "psi": 6.51, "z": 2.50, "x": 1.85, "y": 1.85},
        "kp": {"phi": 10.1, "theta": 10.1, "psi": 39.7, "z": 3.66, "x": 7.61, "y": 7.61},
        "ki": {"phi": 11.1, "theta": 11.1, "psi": 5.86, "z": 0.543, "x": 7.53, "y": 7.53},
        "beta": 0.157,
        "eps": {"phi": 0.5, "theta": 0.5, "psi": 0.5, "z": 0.3, "x": 0.3, "y": 0.3},
        "sigma": 0.1,
        "dead": 0.01,
        "gamma_max": {"phi": 10.0, "theta": 10.0, "psi": 5.0, "z": 5.0, "x": 2.0, "y": 2.0},
    },
}
# dob-asmc (docs/controllers.md): the physical-flight ASMC's gains without the
# surface integral on the four channels the disturbance observer covers (its
# estimate is their integral action; z's integral would add a 4 s mode)
GAIN_PRESETS["dob-asmc"] = {
    **GAIN_PRESETS["physical-asmc"],
    "ki": {**GAIN_PRESETS["physical-asmc"]["ki"], "phi": 0.0, "theta": 0.0, "psi": 0.0,
           "z": 0.0},
}

# the claims configuration (docs/claims-config.md): dob-asmc's gains with a
# stiffer z surface (the observer carries the weight's error and the wind, so
# the surface can be faster than physical-asmc's), chosen by a seeded local
# search on the claims' thresholds (docs/claims-config.md, "How the values were
# found")
GAIN_PRESETS["claims"] = {
    **GAIN_PRESETS["dob-asmc"],
    "lam": {"phi": 22.8605, "theta": 22.8605, "psi": 4.2274, "z": 3.235, "x": 1.5766,
            "y": 1.5766},
    "kp": {"phi": 7.0, "theta": 7.0, "psi": 80.0, "z": 6.7128, "x": 8.2427, "y": 8.2427},
    "ki": {**GAIN_PRESETS["dob-asmc"]["ki"], "x": 3.5543, "y": 3.5543},
}


def airframe(preset: str = "thesis-table-5.1", **overrides: float) -> Airframe:
    """A preset airframe with overrides (validated)."""
    if preset not in AIRFRAME_PRESETS:
        raise QuadsmcError(f"params.preset = {preset!r}: unknown; allowed: "
                           f"{', '.join(AIRFRAME_PRESETS)}")
    return Airframe(**{**AIRFRAME_PRESETS[preset], **overrides})


def gains(preset: str = "thesis-table-5.2", **overrides) -> Gains:
    """A preset gain set, each override merged channel by channel."""
    if preset not in GAIN_PRESETS:
        raise QuadsmcError(f"controller.gains = {preset!r}: unknown; allowed: "
                           f"{', '.join(GAIN_PRESETS)}")
    base = {k: dict(v) if isinstance(v, dict) else dict.fromkeys(CHANNELS, v)
            for k, v in GAIN_PRESETS[preset].items()}
    for key, val in overrides.items():
        if isinstance(val, dict):
            base[key] = {**base.get(key, {}), **val}
        else:  # one number for every channel
            base[key] = dict.fromkeys(CHANNELS, val)
    return Gains(**base)


assert N_CH == len(CHANNELS)
