"""Numerical parameters of the SPH solver, defaults from defaults.toml (documented there)."""
from __future__ import annotations

import tomllib
from dataclasses import dataclass, fields, replace
from functools import lru_cache
from importlib import resources

from .errors import SPHInputError

#: (low, high) allowed per parameter; both ends inclusive.
_RANGES = {
    "h_factor": (1.0, 2.0), "skin_factor": (0.0, 2.0), "cfl": (1e-3, 1.0),
    "contact_cfl": (1e-3, 1.0), "alpha": (0.0, 10.0), "beta": (0.0, 10.0),
    "artificial_stress": (0.0, 1.0), "artificial_stress_exponent": (1, 8),
    "contact_stiffness_factor": (1e-3, 1e3), "contact_damping_ratio": (0.0, 2.0),
    "friction_stop_fraction": (0.0, 1.0), "energy_growth_factor": (1.0, 1e6),
    "energy_floor_j": (0.0, 1e6), "dt_collapse_ratio": (0.0, 1.0),
    "escape_margin_factor": (0.0, 100.0), "checkpoint_every": (1, 100000), "max_density_ratio": (1.0, 1000.0),
}

#: Momentum equation forms between particles of unequal mass (defaults.toml).
MOMENTUM_FORMS = ("mass", "volume", "consistent")


@dataclass(frozen=True)
class Numerics:
    h_factor: float
    skin_factor: float
    cfl: float
    contact_cfl: float
    alpha: float
    beta: float
    artificial_stress: float
    artificial_stress_exponent: int
    kernel_correction: bool
    defer_rebuild: bool
    contact_stiffness_factor: float
    contact_damping_ratio: float
    friction_stop_fraction: float
    energy_growth_factor: float
    energy_floor_j: float
    dt_collapse_ratio: float
    escape_margin_factor: float
    checkpoint_every: int
    max_density_ratio: float
    momentum_form: str

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "momentum_form":
                if v not in MOMENTUM_FORMS:
                    raise SPHInputError(f.name, v, " | ".join(MOMENTUM_FORMS))
                continue
            if f.name in ("kernel_correction", "defer_rebuild"):
                if not isinstance(v, bool):
                    raise SPHInputError(f.name, v, "true | false")
                continue
            lo, hi = _RANGES[f.name]
            if f.type in (int, "int"):
                if not isinstance(v, int) or isinstance(v, bool) or not (lo <= v <= hi):
                    raise SPHInputError(f.name, v, f"an integer in [{lo:g}, {hi:g}]")
                continue
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not (lo <= v <= hi):
                raise SPHInputError(f.name, v, f"[{lo:g}, {hi:g}]")

    @classmethod
    def from_defaults(cls, **overrides) -> "Numerics":
        base = _defaults()
        unknown = sorted(set(overrides) - set(base))
        if unknown:
            raise SPHInputError(unknown[0], overrides[unknown[0]], "one of " + ", ".join(sorted(base)))
        return cls(**{**base, **overrides})

    @property
    def volume_form(self) -> bool:
        """Whether the pair forces take the multi-phase (volume) form (defaults.toml)."""
        return self.momentum_form == "volume"

    @property
    def consistent_form(self) -> bool:
        """Whether the pair forces take the energy-consistent form, the corrected velocity
        gradient's partner, with edge and corner wall images (defaults.toml)."""
        return self.momentum_form == "consistent"

    def with_(self, **changes) -> "Numerics":
        return replace(self, **changes)


@lru_cache(maxsize=1)
def _defaults() -> dict:
    return tomllib.loads(resources.files(__package__).joinpath("defaults.toml").read_text())
