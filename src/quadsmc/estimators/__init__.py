"""The estimator stage between the sensor and the controller.

An estimator sees each measurement and the previous command and gives the
controller a disturbance estimate ``dhat`` on the roll, pitch, yaw and z
accelerations (the ``dhat`` argument of every controller's step).  ``none``
(the default) gives zeros; a disturbance observer or an extended state
observer plugs in here with its own parameter and state layouts.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from ..jit import JIT_OPTIONS, Layout, jitable_inline, literal_pick, overload


@jitable_inline
def estimate_none(t, dtc, meas, out_prev, E, es, dhat):
    """No estimate: dhat = 0."""
    for i in range(4):
        dhat[i] = 0.0


@dataclass(frozen=True)
class EstimatorSpec:
    name: str
    description: str
    params: Layout
    state: Layout
    step: Callable


NONE = EstimatorSpec("none", "no estimate (dhat = 0)", Layout(), Layout(), estimate_none)

#: the registry: one line per estimator
ESTIMATORS: dict[str, EstimatorSpec] = {s.name: s for s in (NONE,)}
ESTIMATOR_INDEX = {name: i for i, name in enumerate(ESTIMATORS)}

_STEPS = tuple(s.step for s in ESTIMATORS.values())


def estimate(kind, t, dtc, meas, out_prev, E, es, dhat):
    """The estimator stage of registry index ``kind`` (a compile-time literal
    in the kernel)."""
    _STEPS[kind](t, dtc, meas, out_prev, E, es, dhat)


@overload(estimate, jit_options=JIT_OPTIONS, inline="always")
def _estimate_overload(kind, t, dtc, meas, out_prev, E, es, dhat):
    fn = literal_pick(_STEPS, kind)
    if fn is None:
        return None

    def impl(kind, t, dtc, meas, out_prev, E, es, dhat):
        fn(t, dtc, meas, out_prev, E, es, dhat)
    return impl
