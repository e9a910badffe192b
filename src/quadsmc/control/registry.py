"""The controller registry and the one compiled dispatch.

Adding a controller: one module declaring a :class:`~.base.ControllerSpec`
and one line in ``_SPECS`` below (docs/adding-a-controller.md).  Controllers
that share a ``step`` share one compiled specialisation of the kernel.
"""

from __future__ import annotations

from ..errors import UNION_TAGS, QuadsmcError
from ..estimators import ESTIMATORS
from ..jit import JIT_OPTIONS, literal_pick, overload
from . import indi, lqr, openloop, pd, pid, rates, se3, smc, stsmc
from .base import ControllerSpec

_SPECS: tuple[ControllerSpec, ...] = (
    openloop.SPEC,
    smc.ASMC,
    smc.SMC,
    smc.ASMC_PHYSICAL,
    pd.SPEC,
    pid.SPEC,
    lqr.SPEC,
    se3.SPEC,
    stsmc.SPEC,
    smc.DOB_ASMC,
    smc.ASMC_CLAIMS,
    indi.SPEC,
    rates.SPEC,
)

#: name -> spec, in registry order
CONTROLLERS: dict[str, ControllerSpec] = {s.name: s for s in _SPECS}
assert len(CONTROLLERS) == len(_SPECS), "controller names must be unique"
UNION_TAGS.update(CONTROLLERS)
assert all(s.estimator in ESTIMATORS for s in _SPECS), "unknown default estimator"

#: the distinct step functions; a controller's kernel index is its step's place
_STEPS: tuple = tuple(dict.fromkeys(s.step for s in _SPECS))
KERNEL_INDEX: dict[str, int] = {s.name: _STEPS.index(s.step) for s in _SPECS}



def control_step(kind, t, dtc, meas, Om, dhat, sat, R, C, cs, out):
    """The control step of kernel index ``kind`` (a compile-time literal in
    the kernel: only that controller is compiled)."""
    _STEPS[kind](t, dtc, meas, Om, dhat, sat, R, C, cs, out)


# not inlined at IR level: that would type (and compile) the controller's step
# twice, the cost of a whole controller in every cold start
@overload(control_step, jit_options=JIT_OPTIONS)
def _control_step_overload(kind, t, dtc, meas, Om, dhat, sat, R, C, cs, out):
    fn = literal_pick(_STEPS, kind)
    if fn is None:
        return None

    def impl(kind, t, dtc, meas, Om, dhat, sat, R, C, cs, out):
        fn(t, dtc, meas, Om, dhat, sat, R, C, cs, out)
    return impl


def get(name: str) -> ControllerSpec:
    """The spec of controller ``name`` (a one-line error naming the allowed)."""
    try:
        return CONTROLLERS[name]
    except KeyError:
        raise QuadsmcError(f"controller.name = {name!r}: unknown; allowed: "
                           f"{', '.join(CONTROLLERS)}") from None


def params_union():
    """The ``[controller]`` table's type: the parameter models of every
    registered controller, discriminated by ``name``."""
    from typing import Annotated, Union

    from pydantic import Field
    models = tuple(s.params_model for s in _SPECS)
    return Annotated[Union[models], Field(discriminator="name")]  # noqa: UP007
