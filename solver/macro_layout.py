"""Packed layout of the macro-element specimen (solver/macro_element.py): every index
of its parameter vector `mpar` and state vector `mstate`, with units (SI).

Patches: the cage footprint is represented by four quarter-footings (weak/strong half
x two sides in y) at (+/-e, +/-e_y) about the bottom-face centre; patch j of
`NPATCH` lies at x = PATCH_SX[j] * sigma * e, y = PATCH_SY[j] * e_y, with sigma the
sign of x of the weak half, and takes the backbone of foam PATCH_FOAM[j]
(0 = the 20 PCF half, 1 = the 30 PCF half).
"""

NPATCH = 4
#: patch j: x sign relative to the weak side, y sign, foam (0 weak, 1 strong)
PATCH_SX = (1.0, 1.0, -1.0, -1.0)
PATCH_SY = (1.0, -1.0, 1.0, -1.0)
PATCH_FOAM = (0, 0, 1, 1)

# -- parameters, per foam m in (0 weak, 1 strong): block of NFOAM entries at FOAM0 + m * NFOAM
FOAM0 = 0
B_K = 0          # elastic vertical stiffness of the whole footprint on uniform foam m, N/m
B_Q0 = 1         # backbone Q(k) = Q0 + Q1 (1 - exp(-k / K1)) + KP k: yield load, N
B_Q1 = 2         # saturating hardening load, N
B_K1 = 3         # its plastic settlement scale, m
B_KP = 4         # linear (densifying) plastic stiffness, N/m
NFOAM = 5
# -- geometry and couplings
P_LEVER = 10     # e: lever of the half footings' resistance about the centre, along x, m
P_LEVER_Y = 11   # e_y: the same along y, m
P_MIX = 12       # chi in [0, 0.5): share of the other half's backbone each half feels
P_KC = 13        # plastic-tilt (kinematic) hardening, N.m/rad
P_DEPTH = 14     # D: depth of the plastic centre of rotation below the bottom face, m
P_KH = 15        # lateral elastic stiffness, N/m
P_MU = 16        # lateral (and torsion) friction coefficient on V
P_KT = 17        # torsional elastic stiffness, N.m/rad
P_RT = 18        # torsional friction radius, m
P_SIDE = 19      # sigma: sign of x of the weak (20 PCF) half, -1 or +1
NPAR = 20
#: names of the calibrated and geometric entries, index -> TOML key (units in the key)
PARAM_NAMES = {
    FOAM0 + B_K: "weak_stiffness_n_per_m", FOAM0 + B_Q0: "weak_q0_n",
    FOAM0 + B_Q1: "weak_q1_n", FOAM0 + B_K1: "weak_k1_m", FOAM0 + B_KP: "weak_kp_n_per_m",
    FOAM0 + NFOAM + B_K: "strong_stiffness_n_per_m", FOAM0 + NFOAM + B_Q0: "strong_q0_n",
    FOAM0 + NFOAM + B_Q1: "strong_q1_n", FOAM0 + NFOAM + B_K1: "strong_k1_m",
    FOAM0 + NFOAM + B_KP: "strong_kp_n_per_m",
    P_LEVER: "lever_m", P_LEVER_Y: "lever_y_m", P_MIX: "mix", P_KC: "tilt_hardening_nm_per_rad",
    P_DEPTH: "rotation_centre_depth_m", P_KH: "lateral_stiffness_n_per_m",
    P_MU: "friction", P_KT: "torsion_stiffness_nm_per_rad", P_RT: "torsion_radius_m",
}

# -- state
S_POSE = 0       # committed cage pose (6): x, y, z m, rotation vector rx, ry, rz rad
S_KAPPA = 6      # plastic settlement of each patch (NPATCH), m (only grows: crushing)
S_SLIP = 10      # lateral plastic slip x, y (2), m
S_TSLIP = 12     # torsional plastic slip, rad
S_DISS = 13      # energy dissipated so far, J
# -- scratch (not state: overwritten by every call; kept in the state vector so the
#    per-tick kernel allocates nothing)
W_D = 14         # patch compressions (NPATCH), m
W_K = W_D + NPATCH        # patch stiffness (NPATCH), N/m
W_CY = W_K + NPATCH       # d(plastic tilt about y)/d kappa_j (NPATCH), 1/m
W_CX = W_CY + NPATCH      # d(plastic tilt about x)/d kappa_j (NPATCH), 1/m
W_KAP = W_CX + NPATCH     # trial plastic settlements (NPATCH), m
W_V = W_KAP + NPATCH      # patch loads (NPATCH), N
W_R = W_V + NPATCH        # yield residuals (NPATCH), N
W_DQ = W_R + NPATCH       # hardening slopes (NPATCH), N/m
W_DK = W_DQ + NPATCH      # settlement increments (NPATCH), m
W_ACT = W_DK + NPATCH     # active flags (NPATCH), 0 | 1 (-1: off, residual not evaluated)
W_DG = W_ACT + NPATCH     # diagonal of the consistency matrix (NPATCH), N/m: the matrix
#                           is this plus the rank-two tilt part g (c_y c_y^T + c_x c_x^T)
W_X = W_DG + NPATCH       # loads driving the patches X_j (NPATCH), N
NSTATE = W_X + NPATCH
