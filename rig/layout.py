"""Every packed index of the rig, with its unit, and the record columns (a leaf module).

Prefixes, one meaning each:
- AX_*: the axis array `ax[axis, AX_*]` (servo, encoder, guards, oscillation detector);
- SEG_*: the segment array `seg[SEG_*]` the host hands the tick loop per chunk;
- REC_*: the first column of a block in a raw or recorded row (REC_N_* its width);
- FB_*: the first channel of a block of the feedback vector the event monitors watch;
- LC_*: the load-cell channel array `lcp[channel, LC_*]`; LCG_*: its gravity array;
- MON_*: a monitor row of the tick loop's monitor array.
Axis order of every 6-block: AP, ML, SI, AA, FE, IE (rig/axes.py); SI units.
"""
from __future__ import annotations

# ---------------------------------------------------------------- axis array ax[a, AX_*]
AX_X = 0          # actual position (m or rad)
AX_V = 1          # velocity (m/s or rad/s)
AX_U = 2          # servo command (m or rad)
AX_WN = 3         # servo natural frequency (rad/s)
AX_ZETA = 4       # servo damping ratio (1)
AX_VMAX = 5       # velocity limit (m/s or rad/s)
AX_AMAX = 6       # acceleration limit (m/s^2 or rad/s^2)
AX_ENC = 7        # encoder resolution (m or rad)
AX_TRAVEL = 8     # travel limit |x| (m or rad)
AX_CAP = 9        # load capacity (N or N.m)
AX_REF = 10       # reference position (m or rad)
AX_UREF = 11      # servo command when force control took over (m or rad)
AX_MODE = 12      # control mode: 0 displacement, 1 force
AX_EPEAK = 13     # oscillation detector: error peak in this window (N or N.m)
AX_EPREV = 14     # ... peak of the previous window (N or N.m)
AX_GROW = 15      # ... windows in a row with a growing peak (count)
AX_CROSS = 16     # ... zero crossings in this window (count)
AX_ESIGN = 17     # ... sign of the error outside the band (-1, 0, 1)
AX_OSC = 18       # ... peak threshold (N or N.m)
AX_VLIG = 19      # virtual-ligament stiffness (N/m, N.m/rad); 0 = off
AX_SUST = 20      # ... windows of sustained oscillation (count)
NAX = 21

# ---------------------------------------------------------------- segment array seg[SEG_*]
SEG_DT = 0            # control tick (s)
SEG_SPEEDUP = 1       # waveform speed-up (1)
SEG_T0 = 2            # rig time at the chunk's start (s)
SEG_MAXTICKS = 3      # most ticks in this chunk (count)
SEG_WFEND = 4         # waveform end (waveform s)
SEG_SETTLE_AXIS = 5   # settle axis (-1 none, SETTLE_ALL every axis)
SEG_SETTLE_TOL = 6    # settle tolerance (axis mode units; encoder counts for SETTLE_ALL)
SEG_SETTLE_TICKS = 7  # ticks the settle condition must hold (count)
SEG_SEED = 8          # noise seed
SEG_NOISE = 9         # load-cell noise on (0 | 1)
SEG_OSC_WIN = 10      # oscillation window (ticks)
SEG_OSC_RATIO = 11    # growth ratio per window (1)
SEG_OSC_COUNT = 12    # growing windows that mean unstable (count)
SEG_TAU0 = 13         # waveform time at the chunk's start (s)
SEG_OSC_SUST = 14     # sustained windows that mean a limit cycle (count)
NSEG = 15
#: settle axis code: every axis within SEG_SETTLE_TOL encoder counts of its setpoint
SETTLE_ALL = 6

# ---------------------------------------------------------------- record rows
REC_TIME = 0          # rig time (s)
REC_LOAD = 1          # 6: load-cell loads (N, N.m)
REC_POSE = 7          # 6: encoder pose relative to the reference (m, rad)
REC_SETPOINT = 13     # 6: setpoints (each axis's mode units: N, N.m or m, rad)
REC_CAGE = 19         # 6: the specimen's committed cage pose (m, rad; solver/codes.py S_CAGE)
NREC = 25

_LOAD_NAMES = ("Fx_n", "Fy_n", "Fz_n", "Mx_nm", "My_nm", "Mz_nm")
_AXES = ("AP", "ML", "SI", "AA", "FE", "IE")       # rig/axes.py AXES (a leaf: no import)
#: Column names of the raw and recorded rows, and their units.
COLUMNS = (("time_s",) + tuple(f"load_{c}" for c in _LOAD_NAMES)
           + tuple(f"pose_{a}" for a in _AXES) + tuple(f"setpoint_{a}" for a in _AXES)
           + tuple(f"cage_{a}" for a in _AXES))
UNITS = (("s",) + ("N",) * 3 + ("N.m",) * 3 + ("m",) * 3 + ("rad",) * 3
         + ("N or m (force or displacement mode)",) * 3
         + ("N.m or rad (force or displacement mode)",) * 3 + ("m",) * 3 + ("rad",) * 3)
assert len(COLUMNS) == NREC and len(UNITS) == NREC

# ---------------------------------------------------------------- feedback channels
FB_LOAD = 0           # 6: loads (N, N.m)
FB_POSE = 6           # 6: encoder pose relative to the reference (m, rad)
FB_ERROR = 12         # 6: controller errors, setpoint - feedback (mode units)
NFB = 18

# ---------------------------------------------------------------- tick-loop scratch
# Rows of the scratch array work[WK_*, :NFB] the host hands the tick loop (it
# allocates nothing itself): 6-vectors in the first six entries, in rig axis order.
WK_LOAD = 0           # load-cell reading (N, N.m)
WK_GRAVITY = 1        # the fixture's weight in the cell frame (N, N.m)
WK_POSE = 2           # actual pose (m, rad)
WK_REL = 3            # encoder pose relative to the reference (m, rad)
WK_SETPOINT = 4       # setpoints (mode units)
WK_ERROR = 5          # controller errors (mode units)
WK_FB = 6             # the feedback vector FB_* (NFB entries)
NWORK = 7

# ---------------------------------------------------------------- load cell
LC_OFFSET, LC_ZERO, LC_NOISE = 0, 1, 2      # per channel: offset, zero, noise sd (N, N.m)
NLC = 3
LCG_MASS = 0          # fixture mass below the cell (kg)
LCG_RCX, LCG_RCY, LCG_RCZ = 1, 2, 3         # its centre of mass in the cell frame (m)
LCG_COMP = 4          # gravity compensation on (0 | 1)
LCG_AT_ZERO = 5       # 6: gravity reading at auto-zero (N, N.m)
LCG_XTALK = 11        # crosstalk on (0 | 1): the crosstalk matrix is not the identity
NLCG = 12

# ---------------------------------------------------------------- monitor rows
MON_CH, MON_LO, MON_HI, MON_ACT = 0, 1, 2, 3   # channel (FB_*), low, high (SI), action code
NMON = 4
