"""Controllers with explicit state: ``init(cfg) -> state``, ``step(...) -> (u, state, info)``."""

from .asmc import Controller, ControllerConfig  # noqa: F401
