"""The controllers' Python face: a controller as data with explicit state."""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, TypeAdapter, ValidationError

from ..errors import QuadsmcError, one_line
from .base import N_OUT
from .registry import control_step, get, KERNEL_INDEX, params_union

_ADAPTER = TypeAdapter(params_union())


def controller_params(data: dict | BaseModel) -> BaseModel:
    """A controller's validated parameter model from a ``[controller]``-style
    dict (``name`` picks the controller; default ``asmc``)."""
    if isinstance(data, BaseModel):
        return data
    data = {"name": "asmc", **data}
    if isinstance(data["name"], str):
        get(data["name"])            # an unknown name: the one-line error naming the allowed
    try:
        return _ADAPTER.validate_python(data)
    except ValidationError as err:
        raise QuadsmcError(one_line(err, "controller")) from None


class Controller:
    """``init() -> state``, ``step(t, obs, state, ...) -> (u, state, info)``.

    The state (adaptive gains, command-filter states, integrals, mass
    estimate, ...) is passed in and returned; nothing is hidden in
    attributes.  ``step`` runs the same jitable function the compiled kernel
    inlines, in plain Python.

    Parameters
    ----------
    params : dict or pydantic model
        The controller's parameters (``name`` picks the controller).
    model : quadsmc.params.Airframe
        The airframe the controller believes.
    reference : quadsmc.reference.Reference
        What it tracks.
    dt_control : float
        Control period [s].
    """

    def __init__(self, params, model, reference, dt_control: float):
        self.params = controller_params(params)
        self.spec = get(self.params.name)
        self.kind = KERNEL_INDEX[self.spec.name]
        self.C = self.spec.pack(self.params, model)
        self.R = reference.to_array()
        self.dtc = float(dt_control)

    def info_columns(self) -> tuple[str, ...]:
        """Names of ``step``'s ``info``: phi_ref, theta_ref, then the spec's."""
        return ("phi_ref", "theta_ref") + self.spec.info.columns()

    def init(self) -> np.ndarray:
        return np.zeros(self.spec.state.size)

    def step(self, t: float, obs, state, Omega: float = 0.0, sat: bool = False, dhat=None):
        """One update: ``(u, new_state, info)``, u = (U1, U2, U3, U4)."""
        cs = np.array(state, dtype=np.float64)
        out = np.zeros(N_OUT + self.spec.info.size)
        d = np.zeros(4) if dhat is None else np.asarray(dhat, dtype=np.float64)
        control_step(self.kind, float(t), self.dtc, np.asarray(obs, dtype=np.float64),
                     float(Omega), d, bool(sat), self.R, self.C, cs, out)
        return out[:4].copy(), cs, out[4:].copy()
