"""Scenarios: a validated schema and the packaged TOML files."""

from .schema import Scenario, load, list_packaged  # noqa: F401
