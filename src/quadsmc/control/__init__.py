"""Controllers as plug-ins: the contract (:mod:`.base`), the registry and its
compiled dispatch (:mod:`.registry`), the Python face (:mod:`.api`), shared
stages (:mod:`.outer_loop`) and one module per controller."""

from .api import Controller, controller_params  # noqa: F401
from .base import ControllerSpec  # noqa: F401
from .registry import CONTROLLERS, KERNEL_INDEX, control_step, get  # noqa: F401
