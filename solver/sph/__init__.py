"""3D updated-Lagrangian SPH for elastic-plastic solids (numba, CPU, float64).

One concept per module: kernel, neighbours, particles, forces (pair passes),
stress (objective update through solver.materials), contact / walls / shapes /
bodies, integrator (Simulation), monitor (failures), geometry (specimens),
drivers (loading protocols), output (HDF5, VTK, plots), numerics (defaults.toml).
"""
from .bodies import RigidBody, cage, flat_punch, sharp_punch
from .errors import SimulationError, SPHInputError
from .geometry import Model, block, foam_sandwich, indentation_prism
from .integrator import Simulation
from .numerics import Numerics
from .walls import Wall, box_walls

__all__ = ["RigidBody", "cage", "flat_punch", "sharp_punch", "SimulationError", "SPHInputError",
           "Model", "block", "foam_sandwich", "indentation_prism", "Simulation", "Numerics",
           "Wall", "box_walls"]
