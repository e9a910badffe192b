"""Shared test helpers (imported by the test modules)."""

import shutil
import sys
from pathlib import Path


def quadsmc_script() -> str:
    """The installed ``quadsmc`` console script beside this interpreter."""
    exe = Path(sys.executable).parent / "quadsmc"
    if exe.is_file():
        return str(exe)
    found = shutil.which("quadsmc")
    assert found, "the quadsmc console script is not installed"
    return found


def ok(p):
    """A command that succeeded: exit 0, no traceback."""
    assert p.returncode == 0, f"exit {p.returncode}\nstdout:\n{p.stdout}\nstderr:\n{p.stderr}"
    assert "Traceback" not in p.stdout + p.stderr
    return p


def one_line_error(p, *words: str) -> str:
    """A refused command: exit 2, one line on stderr starting 'error:' that
    holds every one of ``words``, no traceback; the line."""
    assert p.returncode == 2, f"exit {p.returncode}\nstdout:\n{p.stdout}\nstderr:\n{p.stderr}"
    assert "Traceback" not in p.stdout + p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:"), p.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def random_obs(rng, angle=0.3, yaw=1.0, rate=1.0, pos=0.5, z=2.0, vel=0.5):
    """A random admissible thesis-order observation (3.34): roll and pitch in
    +-angle, yaw in +-yaw, attitude rates in +-rate, x, y in +-pos, z in
    [0, z], velocities in +-vel (drawn in that order)."""
    import numpy as np
    from quadsmc.state import DPHI, DPSI, DTHETA, DX, DY, DZ, PHI, PSI, THETA, X, Y, Z
    obs = np.zeros(12)
    obs[[PHI, THETA]] = rng.uniform(-angle, angle, 2)
    obs[PSI] = rng.uniform(-yaw, yaw)
    obs[[DPHI, DTHETA, DPSI]] = rng.uniform(-rate, rate, 3)
    obs[[X, Y]] = rng.uniform(-pos, pos, 2)
    obs[Z] = rng.uniform(0.0, z)
    obs[[DX, DY, DZ]] = rng.uniform(-vel, vel, 3)
    return obs


def compiled_vs_plain(b, rel=1e-9):
    """Fly batch ``b`` with the compiled kernel and with the plain-Python
    reference; assert the same statuses and lengths, more than 100 finite
    samples and logs equal to ``rel``; return (compiled, reference, the first
    vehicle's compiled log)."""
    import numpy as np
    from quadsmc.sim.runner import run_batch_full
    a, r = run_batch_full(b), run_batch_full(b, reference=True)
    assert np.array_equal(a.status, r.status) and np.array_equal(a.n_valid, r.n_valid)
    n = a.n_valid[0]
    assert n > 100
    la, lr = a.log[0, :n], r.log[0, :n]
    assert np.all(np.isfinite(la))
    assert np.max(np.abs(la - lr) / np.maximum(1.0, np.abs(lr))) < rel
    return a, r, la
