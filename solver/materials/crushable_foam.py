"""Crushable foam with isotropic hardening (Deshpande-Fleck form, as in Abaqus).

Inputs follow the study: E, elastic nu, k = sigma_c0 / p_c0 (uniaxial over hydrostatic
compressive yield, 0 <= k < 3), plastic Poisson ratio nu_p and the uniaxial
compressive hardening curve sigma_c(ebar). Derived shapes:

    alpha = 3 k / sqrt(9 - k^2)                            (yield surface)
    beta  = (3 / sqrt 2) sqrt((1 - 2 nu_p) / (1 + nu_p))   (flow potential)

Flow is associated (beta = alpha) exactly when nu_p = (3 - k^2) / 6, the default.
The equivalent plastic strain is defined by plastic work (sigma_c debar =
sigma : deps_p), so in uniaxial compression it equals the axial plastic strain and
the input curve is reproduced; hydrostatic yield is at p = sigma_c / k.
The model is symmetric in hydrostatic tension; `tension_cutoff_pa` caps the tensile
mean stress (the excess becomes plastic dilatation), off by default. `failure` (a
solver.materials.failure.FoamFailure, off by default) is the tension and shear
failure criterion, applied by the SPH stress update (solver/sph/stress.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .base import Material
from .errors import MaterialError, require_range
from .hardening import HardeningCurve
from .failure import FoamFailure
from .layout import (CRUSHABLE_FOAM, KIND_NAMES, P_ALPHA, P_BETA, P_FMU, P_FS, P_FSIN, P_FT,
                     P_TCUT)


def associated_plastic_poisson(k: float) -> float:
    """nu_p = (3 - k^2) / 6: the plastic Poisson ratio of associated flow."""
    return (3.0 - k * k) / 6.0


@dataclass(frozen=True)
class CrushableFoam(Material):
    k: float = 1.0
    hardening: HardeningCurve | None = None
    plastic_poisson_ratio: float | None = None
    tension_cutoff_pa: float | None = None
    failure: FoamFailure | None = None

    kind: int = field(init=False, default=CRUSHABLE_FOAM, repr=False)

    def __post_init__(self):
        super().__post_init__()
        ctx = f"material {self.name!r}"
        require_range("k", self.k, 0.0, 3.0, hi_open=True, context=ctx)
        if self.plastic_poisson_ratio is None:
            object.__setattr__(self, "plastic_poisson_ratio", associated_plastic_poisson(self.k))
        require_range("plastic_poisson_ratio", self.plastic_poisson_ratio, -1.0, 0.5,
                      lo_open=True, context=ctx)
        if not isinstance(self.hardening, HardeningCurve):
            raise MaterialError("hardening", self.hardening, "a HardeningCurve", ctx)
        if self.tension_cutoff_pa is not None:
            require_range("tension_cutoff_pa", self.tension_cutoff_pa, 0.0, float("inf"),
                          lo_open=True, context=ctx)
        if self.failure is not None and not isinstance(self.failure, FoamFailure):
            raise MaterialError("failure", self.failure, "a FoamFailure or None", ctx)

    @property
    def alpha(self) -> float:
        return 3.0 * self.k / math.sqrt(9.0 - self.k ** 2)

    @property
    def beta(self) -> float:
        nup = self.plastic_poisson_ratio
        return 3.0 / math.sqrt(2.0) * math.sqrt((1.0 - 2.0 * nup) / (1.0 + nup))

    @property
    def is_associated(self) -> bool:
        return abs(self.plastic_poisson_ratio - associated_plastic_poisson(self.k)) < 1e-12

    @property
    def hydrostatic_yield_pa(self) -> float:
        """Initial hydrostatic compressive yield p_c0 = sigma_c0 / k (Pa); inf for k = 0."""
        return self.hardening.yield_pa / self.k if self.k > 0 else float("inf")

    def input_curve(self) -> HardeningCurve:
        return self.hardening

    def packed_row(self) -> np.ndarray:
        row = super().packed_row()
        row[P_ALPHA] = self.alpha
        row[P_BETA] = self.beta
        row[P_TCUT] = self.tension_cutoff_pa or 0.0
        if self.failure is not None:
            row[P_FT] = self.failure.tensile_pa
            row[P_FS] = self.failure.shear_pa
            row[P_FSIN] = self.failure.sin_phi
            row[P_FMU] = self.failure.residual_mu
        return row

    def describe(self) -> dict:
        d = {"model": KIND_NAMES[CRUSHABLE_FOAM], **super().describe()}
        d.update({
            "k": self.k,
            "plastic_poisson_ratio": self.plastic_poisson_ratio,
            "associated_flow": self.is_associated,
            "alpha": self.alpha,
            "beta": self.beta,
            "yield_pa": self.hardening.yield_pa,
            "yield_mpa": self.hardening.yield_pa / 1e6,
            "hydrostatic_yield_mpa": self.hydrostatic_yield_pa / 1e6,
            "tension_cutoff_mpa": (None if self.tension_cutoff_pa is None
                                   else self.tension_cutoff_pa / 1e6),
            "failure": (None if self.failure is None else {
                "tensile_mpa": self.failure.tensile_pa / 1e6,
                "shear_mpa": self.failure.shear_pa / 1e6, "sin_phi": self.failure.sin_phi}),
            "hardening": {"plastic_strain": self.hardening.plastic_strain.tolist(),
                          "stress_mpa": (self.hardening.stress_pa / 1e6).tolist()},
        })
        return d
