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

from ..jit import Layout, jitable, literal_dispatch


@jitable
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

#: estimate(kind, t, dtc, meas, out_prev, E, es, dhat): the compiled dispatch
estimate = literal_dispatch(tuple(s.step for s in ESTIMATORS.values()),
                            "The estimator stage of registry index ``kind``.")
