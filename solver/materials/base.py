"""What every material shares: isotropic elastic constants, density, a name, a packed row."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import require_range
from .hardening import HardeningCurve
from .layout import NPAR, P_E, P_G, P_K, P_NU, P_RHO


@dataclass(frozen=True)
class Material:
    """Base of the material models. SI units: Pa, kg/m^3."""

    name: str
    youngs_modulus_pa: float
    poisson_ratio: float
    density_kg_m3: float
    source: str = field(default="", compare=False)

    kind: int = field(init=False, default=-1, repr=False)

    def __post_init__(self):
        ctx = f"material {self.name!r}"
        require_range("youngs_modulus_pa", self.youngs_modulus_pa, 0.0, float("inf"),
                      lo_open=True, hi_open=True, context=ctx)
        require_range("poisson_ratio", self.poisson_ratio, -1.0, 0.5, lo_open=True,
                      hi_open=True, context=ctx)
        require_range("density_kg_m3", self.density_kg_m3, 0.0, float("inf"),
                      lo_open=True, hi_open=True, context=ctx)

    @property
    def bulk_modulus_pa(self) -> float:
        return self.youngs_modulus_pa / (3.0 * (1.0 - 2.0 * self.poisson_ratio))

    @property
    def shear_modulus_pa(self) -> float:
        return self.youngs_modulus_pa / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def p_wave_modulus_pa(self) -> float:
        """K + 4G/3 (Pa): the modulus of the longitudinal wave speed."""
        return self.bulk_modulus_pa + 4.0 * self.shear_modulus_pa / 3.0

    @property
    def confined_modulus_pa(self) -> float:
        """Same as the P-wave modulus: stiffness in uniaxial strain (Pa)."""
        return self.p_wave_modulus_pa

    def p_wave_speed_m_s(self) -> float:
        return float(np.sqrt(self.p_wave_modulus_pa / self.density_kg_m3))

    def input_curve(self) -> HardeningCurve | None:
        """The uniaxial hardening curve the model was given (None for elastic)."""
        return None

    def packed_row(self) -> np.ndarray:
        row = np.zeros(NPAR)
        row[P_E] = self.youngs_modulus_pa
        row[P_NU] = self.poisson_ratio
        row[P_K] = self.bulk_modulus_pa
        row[P_G] = self.shear_modulus_pa
        row[P_RHO] = self.density_kg_m3
        return row

    def describe(self) -> dict:
        """All parameters, SI and labelled edge units, for `material show`."""
        return {
            "name": self.name,
            "source": self.source,
            "youngs_modulus_pa": self.youngs_modulus_pa,
            "youngs_modulus_mpa": self.youngs_modulus_pa / 1e6,
            "poisson_ratio": self.poisson_ratio,
            "density_kg_m3": self.density_kg_m3,
            "density_g_cc": self.density_kg_m3 / 1000.0,
            "bulk_modulus_mpa": self.bulk_modulus_pa / 1e6,
            "shear_modulus_mpa": self.shear_modulus_pa / 1e6,
        }
