"""Rig input errors: the bench's ConfigError pattern (field, value, allowed)."""
from __future__ import annotations

from controllers.errors import ConfigError


class RigError(ConfigError):
    """A command or setting the rig refuses before anything moves."""
