"""Scenarios: a validated schema, the packaged TOML files, and the build of a
scenario into the kernel's arrays."""

from .schema import Scenario, load, list_packaged  # noqa: F401
from .build import build_batch, simulate  # noqa: F401
