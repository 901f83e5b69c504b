"""Material library shared by every specimen model (SPH, reduced, single element).

Models: crushable foam (Deshpande-Fleck, isotropic hardening), linear elastic,
plastic kinematic with failure. Presets by name (`preset`), bone by BMD
(`bone_from_bmd`), user materials from TOML (`load_toml`) and hardening curves
from CSV. Compiled stress updates: `kernels.update_point` (one point, callable from
numba) and `MaterialTable.update` (many points, parallel).
"""
from .base import Material
from .bone import bone_from_bmd
from .crushable_foam import CrushableFoam, associated_plastic_poisson
from .elastic import LinearElastic
from .errors import MaterialError
from .hardening import HardeningCurve, foam_curve
from .library import FOAM_FAMILIES, foam_pair, load_toml, preset, preset_names, resolve
from .plastic_kinematic import PlasticKinematic
from .table import MaterialTable

__all__ = [
    "Material", "CrushableFoam", "LinearElastic", "PlasticKinematic", "HardeningCurve",
    "MaterialError", "MaterialTable", "FOAM_FAMILIES", "associated_plastic_poisson",
    "bone_from_bmd", "foam_curve", "foam_pair", "load_toml", "preset", "preset_names",
    "resolve",
]
