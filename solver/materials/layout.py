"""Packed layout shared by every compiled stress update.

Each material is one row of a float64 parameter table plus a tabulated hardening
curve, so numba kernels (SPH, reduced models, single element) can evaluate any
material from a material id without Python objects.

Voigt order for stress and strain: (xx, yy, zz, xy, yz, zx); strain components are
tensorial (the shear entries are eps_ij, not engineering gamma_ij). Stress is
tension-positive inside; compression is reported positive only at the edges.
"""

# Model kinds
ELASTIC = 0
CRUSHABLE_FOAM = 1
PLASTIC_KINEMATIC = 2
KIND_NAMES = {ELASTIC: "linear_elastic", CRUSHABLE_FOAM: "crushable_foam",
              PLASTIC_KINEMATIC: "plastic_kinematic"}

# Parameter row (SI)
P_E = 0        # Young's modulus, Pa
P_NU = 1       # elastic Poisson ratio
P_K = 2        # bulk modulus, Pa
P_G = 3        # shear modulus, Pa
P_RHO = 4      # density, kg/m^3
P_ALPHA = 5    # crushable foam: yield-surface shape alpha
P_BETA = 6     # crushable foam: flow-potential shape beta
P_TCUT = 7     # crushable foam: tensile mean-stress cut-off, Pa (<= 0: none)
P_SY = 8       # plastic kinematic: yield stress, Pa
P_HKIN = 9     # plastic kinematic: plastic (kinematic) modulus, Pa
P_EFAIL = 10   # plastic kinematic: failure plastic strain (<= 0: none)
# crushable foam, failure option (solver/sph/stress.py; P_FT <= 0: no failure)
P_FT = 11      # tensile strength: failure at a principal stress >= P_FT, Pa
P_FS = 12      # shear strength in pure shear (Mohr-Coulomb c cos phi), Pa
P_FSIN = 13    # Mohr-Coulomb sin(phi) (-), so that the line passes through P_FT in tension
P_FMU = 14     # failed foam's residual friction mu (-): sqrt(J2) <= mu p (0: no residual shear)
NPAR = 15

# Per-point state
S_EBAR = 0     # equivalent plastic strain (by plastic work for the foam)
S_FAILED = 1   # 1.0 once failed: plastic kinematic at its failure strain (stress zero
               # afterwards); crushable foam at its failure criterion (compression only)
S_BACK = 2     # 2..7: back-stress (Voigt), Pa
S_WP = 8       # accumulated plastic work density, J/m^3
NSTATE = 9

# Stress-update status codes
ST_ELASTIC = 0
ST_PLASTIC = 1
ST_FAILED = 2
ST_NOT_CONVERGED = -1

#: Largest hardening table length a packed material may have.
MAX_CURVE_POINTS = 128
