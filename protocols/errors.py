"""Plan and recording errors: the bench's ConfigError pattern (field, value, allowed)."""
from __future__ import annotations

from rig.errors import RigError


class PlanError(RigError):
    """A plan the runner refuses before anything moves."""


class RecordingError(RigError):
    """A recording target the runner refuses (e.g. a file another run is recording)."""
