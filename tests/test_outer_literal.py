"""Appendix B's literal outer loop (``controller.outer_loop = "literal"``,
docs/thesis-notes.md row 10): the step is Appendix B's ASMC function, its
virtual controls give x'' = U1 Ux / m, and the default reading is untouched."""

import math

import numpy as np
import pytest

from helpers import compiled_vs_plain, random_obs as _random_obs
from quadsmc.control import Controller
from quadsmc.control.outer_loop import appendix_b_references
from quadsmc.control.smc import ASMC, SMC
from quadsmc.control.smc import layout as L
from quadsmc.errors import QuadsmcError
from quadsmc.model import reduced_dynamics
from quadsmc.params import airframe
from quadsmc.reference import Reference
from quadsmc.scenarios import load
from quadsmc.state import DPHI, DPSI, DTHETA, DX, DY, DZ, NX, PHI, PSI, THETA, X, Y, Z

#: Appendix B's airframe (m = 0.6 kg, g = 9.81) and references (x = sin t,
#: y = cos t, z = 1, psi = sin t)
PB = airframe("thesis-appendix")
REF = Reference()
DTC = 1e-3
# Appendix B's gains as its code writes them (lamda1..6, alpha1..6)
LAMDA = (37.0, 37.0, 10.0, 30.0, 6.0, 6.0)
ALPHA = (0.15, 0.45, 0.015, 0.015, 0.015, 0.015)
# Controller.step's info: phi_ref, theta_ref, then the family's info layout
I_DPHI, I_DTHETA, I_AX, I_AY = (2 + L.I_DPHI_REF, 2 + L.I_DTHETA_REF, 2 + L.I_AX,
                                2 + L.I_AY)


def make(outer="literal", **over):
    return Controller(dict(name="asmc", adaptive_law="proportional", switching="tanh",
                           outer_loop=outer, **over), PB, REF, DTC)


def random_obs(rng):
    return _random_obs(rng, angle=0.4, pos=1.0, vel=1.0)


def appendix_b(t, obs, ohm):
    """Appendix B's function ASMC, transcribed line by line; z is taken up
    (erratum 1: U1 = m (g + lamda4 de4 + Uas4) / (cos phi cos theta), the
    same law in mirrored axes), and X_dot_dot, Y_dot_dot are its fcn block's
    U1 Ux / m, U1 Uy / m.  Returns (U1, U2, U3, U4, Ux, Uy, Xdd, Ydd)."""
    g, m = PB.g, PB.m
    Ixx, Iyy, Izz, Im = PB.Ixx, PB.Iyy, PB.Izz, PB.Im
    x1, x2, x3, x4, x5, x6 = (obs[PHI], obs[DPHI], obs[THETA], obs[DTHETA], obs[PSI],
                              obs[DPSI])
    x7, x8, x9, x10, x11, x12 = obs[Z], obs[DZ], obs[X], obs[DX], obs[Y], obs[DY]
    Xs, X_dot, Ys, Y_dot = x9, x10, x11, x12      # Appendix B's X, X_dot, Y, Y_dot
    a1, a2 = (Iyy - Izz) / Ixx, Im / Ixx
    a3, a4 = (Izz - Ixx) / Iyy, -Im / Iyy
    a5 = (Ixx - Iyy) / Izz
    b1, b2, b3 = 1 / Ixx, 1 / Iyy, 1 / Izz
    l1, l2, l3, l4, l5, l6 = LAMDA
    al1, al2, al3, al4, al5, al6 = ALPHA
    # altitude, then x and y (Ux, Uy), so that X_dot_dot = U1 Ux / m is known
    e4, de4 = 1 - x7, -x8
    S4 = l4 * e4 + de4
    Uas4 = (1 / al4) * abs(S4) * math.tanh(S4)
    U1 = (m / (math.cos(x1) * math.cos(x3))) * (g + l4 * de4 + Uas4)
    e5, de5 = math.sin(t) - x9, math.cos(t) - x10
    S5 = l5 * e5 + de5
    Uas5 = (1 / al5) * abs(S5) * math.tanh(S5)
    e6, de6 = math.cos(t) - x11, -math.sin(t) - x12
    S6 = l6 * e6 + de6
    Uas6 = (1 / al6) * abs(S6) * math.tanh(S6)
    if U1 == 0:
        Ux = Uy = 0.0
    else:
        Ux = (m * (-math.sin(t) + l5 * de5 + Uas5)) / U1
        Uy = (m * (-math.cos(t) + l6 * de6 + Uas6)) / U1
    X_dot_dot, Y_dot_dot = U1 * Ux / m, U1 * Uy / m
    e1, de1 = Xs - x1, X_dot - x2
    S1 = l1 * e1 + de1
    Uas1 = (1 / b1) * (1 / al1) * abs(S1) * math.tanh(S1)
    U2 = (1 / b1) * (X_dot_dot - (x4 * x6 * a1) - (x4 * a2 * ohm) + (l1 * de1)) + Uas1
    e2, de2 = Ys - x3, Y_dot - x4
    S2 = l2 * e2 + de2
    Uas2 = (1 / b2) * (1 / al2) * abs(S2) * math.tanh(S2)
    U3 = (1 / b2) * (Y_dot_dot - (x2 * x6 * a3) - (x2 * a4 * ohm) + (l2 * de2)) + Uas2
    e3, de3 = math.sin(t) - x5, math.cos(t) - x6
    S3 = l3 * e3 + de3
    Uas3 = (1 / b3) * (1 / al3) * abs(S3) * math.tanh(S3)
    U4 = (1 / b3) * (-math.sin(t) - (x4 * x2 * a5) + (l3 * de3)) + Uas3
    return U1, U2, U3, U4, Ux, Uy, X_dot_dot, Y_dot_dot


@pytest.mark.parametrize("started", [False, True], ids=["first-update", "running"])
def test_literal_step_is_appendix_b(started):
    """U1..U4 are Appendix B's, the roll/pitch references are the measured x, y
    (rates x', y'), and the x/y demand is U1 Ux / m with Appendix B's Ux, Uy."""
    ctrl = make()
    rng = np.random.default_rng(14)
    for _ in range(25):
        obs, t, ohm = random_obs(rng), rng.uniform(0, 10), rng.uniform(-300, 300)
        state = ctrl.init()
        if started:      # Appendix B's law has no controller state: any started state
            state = ctrl.step(0.0, random_obs(rng), state)[1]
        u, _, info = ctrl.step(t, obs, state, Omega=ohm)
        U1, U2, U3, U4, Ux, Uy, xdd, ydd = appendix_b(t, obs, ohm)
        np.testing.assert_allclose(u, [U1, U2, U3, U4], rtol=1e-11, atol=1e-12)
        assert (info[0], info[I_DPHI], info[1], info[I_DTHETA]) == (
            obs[X], obs[DX], obs[Y], obs[DY])          # the position signals, as they are
        assert info[I_AX] == pytest.approx(U1 * Ux / PB.m, rel=1e-12)
        assert info[I_AY] == pytest.approx(U1 * Uy / PB.m, rel=1e-12)
        assert (xdd, ydd) == pytest.approx((info[I_AX], info[I_AY]), rel=1e-12)


def test_virtual_controls_give_the_demanded_acceleration():
    """x'' = U1 Ux / m (Appendix B's translational model) is the x/y laws'
    demand to round-off, at any attitude; U1 = 0 gives Ux = Uy = 0."""
    rng = np.random.default_rng(15)
    m, g = PB.m, PB.g
    for _ in range(200):
        ax, ay, az = rng.uniform(-50, 50, 3)
        phi, theta = rng.uniform(-1.4, 1.4, 2)
        x, dx, y, dy = rng.uniform(-2, 2, 4)
        U1, phr, dphr, ddphr, thr, dthr, ddthr = appendix_b_references(
            ax, ay, az, phi, theta, m, g, x, dx, y, dy)
        assert U1 * math.cos(phi) * math.cos(theta) == pytest.approx(
            m * (g + az), rel=1e-12) or math.cos(phi) * math.cos(theta) < 0.05
        assert (ddphr, ddthr) == pytest.approx((ax, ay), rel=1e-12, abs=1e-12)
        assert (phr, dphr, thr, dthr) == (x, dx, y, dy)
    U1, _, _, ddphr, _, _, ddthr = appendix_b_references(3.0, -2.0, -g, 0.1, 0.2, m, g,
                                                         0.5, 0.1, -0.5, 0.2)
    assert U1 == 0.0 and ddphr == 0.0 and ddthr == 0.0


def test_appendix_b_plant_gives_the_thesis_position_band():
    """In Appendix B's own model (attitude and z from the reduced model, x and y
    from x'' = U1 Ux / m, y'' = U1 Uy / m), the literal controller tracks
    x = sin t, y = cos t within the thesis's +-0.01 m after 2 s (C2): the x/y
    error obeys s' = -|s| tanh(s) / beta whatever the attitude, so
    |e| ~ beta / (lam t) = 0.0013 m at 2 s (a 7x margin to the band)."""
    ctrl = make()
    x, state = np.zeros(NX), ctrl.init()
    err = []
    t, n = 0.0, 3000
    for k in range(n):
        t = k * DTC
        u, state, info = ctrl.step(t, x[:12], state)
        axy = info[I_AX], info[I_AY]                 # U1 Ux / m, U1 Uy / m
        if t >= 2.0:
            err.append((abs(math.sin(t) - x[X]), abs(math.cos(t) - x[Y])))

        def f(tt, xx, u=u, axy=axy):
            d = reduced_dynamics(tt, xx, u, PB)
            d[DX], d[DY] = axy                       # Appendix B's fcn block
            return d
        k1 = f(t, x)
        k2 = f(t + DTC / 2, x + DTC / 2 * k1)
        k3 = f(t + DTC / 2, x + DTC / 2 * k2)
        k4 = f(t + DTC, x + DTC * k3)
        x = x + DTC / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        assert np.all(np.isfinite(x)) and abs(x[PHI]) < math.pi / 2 and abs(x[THETA]) < math.pi / 2
    e = np.max(err, axis=0)
    assert e[0] <= 0.01 and e[1] <= 0.01, e
    # and the roll and pitch followed the positions (the thesis's Figs 5.10, 5.12)
    assert abs(x[PHI] - x[X]) < 0.01 and abs(x[THETA] - x[Y]) < 0.01


def test_default_outer_loop_packs_as_before():
    """The default reading packs a zero in the new slot, the same vector as
    naming it, and differs from the literal one in that slot only."""
    for spec in (ASMC, SMC):
        base = spec.params_model()
        named = spec.params_model(outer_loop="thrust-vector")
        lit = spec.params_model(outer_loop="literal")
        C0, C1, C2 = (spec.pack(p, PB) for p in (base, named, lit))
        assert C0.shape == (L.PARAMS.size,) and C0[L.C_OUTER] == L.OUTER_THRUST_VECTOR
        np.testing.assert_array_equal(C0, C1)
        assert C2[L.C_OUTER] == L.OUTER_LITERAL
        np.testing.assert_array_equal(np.delete(C0, L.C_OUTER), np.delete(C2, L.C_OUTER))


def test_default_step_is_unchanged_by_the_option():
    """Steps of the default and the named thrust-vector reading are bit for bit
    the same; the literal one steers elsewhere (its references are x, y)."""
    rng = np.random.default_rng(16)
    n, lit = make("thrust-vector"), make()
    d = Controller({"name": "asmc", "adaptive_law": "proportional", "switching": "tanh"},
                   PB, REF, DTC)
    sd, sn, sl = d.init(), n.init(), lit.init()
    for k in range(20):
        obs = random_obs(rng)
        ud, sd, id_ = d.step(k * DTC, obs, sd)
        un, sn, in_ = n.step(k * DTC, obs, sn)
        _, sl, il = lit.step(k * DTC, obs, sl)
        np.testing.assert_array_equal(ud, un)
        np.testing.assert_array_equal(sd, sn)
        np.testing.assert_array_equal(id_, in_)
        assert (il[0], il[1]) == (obs[X], obs[Y]) and (id_[0], id_[1]) != (obs[X], obs[Y])


def test_literal_refuses_thrust_tilt():
    with pytest.raises(QuadsmcError, match="outer_loop = 'literal'.*thrust_tilt = false"):
        load("physical-nominal", sets=['controller.outer_loop="literal"'])
    with pytest.raises(QuadsmcError, match="outer_loop"):
        load("thesis-nominal", sets=['controller.outer_loop="appendix"'])
    sc = load("physical-nominal", sets=['controller.outer_loop="literal"',
                                        "controller.thrust_tilt=false"])
    assert sc.controller.outer_loop == "literal"


def test_reproduce_runs_the_literal_column():
    """reproduce's ideal-literal column: the closed-loop thesis scenarios in ideal
    mode with the literal outer loop, the open-loop ones shared with ideal."""
    from quadsmc.studies import reproduce as R
    jobs = R._jobs(R.THESIS_SCENARIOS, R.MODES)
    lit = [j for j in jobs if j[1] == "ideal-literal"]
    assert {j[0] for j in lit} == {s for s in R.THESIS_SCENARIOS if "openloop" not in s}
    assert all(j[2] == "ideal" and j[3] == ('controller.outer_loop="literal"',) for j in lit)
    assert "ideal-literal" in R.CLAIM_MODES and R.MODE_NOTES["ideal-literal"]
    for scen, _, mode, over in lit:          # the override is valid for each of them
        assert load(scen, sets=list(over), mode=mode).controller.outer_loop == "literal"
    results = {s: {"ideal": [f"{s}-ideal"]} for s in R.THESIS_SCENARIOS}
    for scen, key, _, _ in lit:
        results[scen][key] = [f"{scen}-literal"]
    view = R.claim_view(results)
    for s in R.THESIS_SCENARIOS:
        want = f"{s}-ideal" if "openloop" in s else f"{s}-literal"
        assert view[s]["ideal-literal"] == [want] and view[s]["ideal"] == [f"{s}-ideal"]


def test_literal_compiled_equals_plain_python():
    """The kernel's compiled step flies the literal option as its plain-Python
    source does (the conformance test's asmc settings: the same compiled
    specialisation)."""
    from quadsmc.scenarios.build import build_batch
    from quadsmc.scenarios.schema import validate
    mild = {"x": {"amp": 0.2, "freq": 1.0}, "y": {"amp": 0.2, "freq": 1.0, "phase": 1.5707963},
            "z": {"offset": 1.0}, "psi": {"amp": 0.2, "freq": 1.0}}
    b = build_batch(validate({"duration": 0.3, "dt": 1e-3, "mode": "ideal",
                              "controller": {"name": "asmc", "outer_loop": "literal"},
                              "initial": {"z": 1.0}, "reference": mild,
                              "sensor": {"noise": [1e-3, 1e-3, 1e-3, 1e-3]}}))
    _, _, la = compiled_vs_plain(b)
    cols = b.columns
    ix, iphr = cols.index("x"), cols.index("phi_ref")
    assert np.max(np.abs(la[1:, iphr] - la[1:, ix])) < 0.01   # roll's reference is x (noisy)
