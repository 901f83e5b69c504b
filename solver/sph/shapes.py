"""Signed distance (m) and outward unit normal of the rigid-body shapes, in the body frame.

Body frame: origin at the centre of the body's bottom face (the cage's reference
point, the indenter's tip), z along the body axis (up). Shapes:
- BOX (cage): footprint 2 bx x 2 by, height 2 bz, optional through-window in z of
  half sizes wx, wy (0: none), outer edges rounded to radius r (0: sharp; the box of
  half sizes b - r grown by r, exact). par = (bx, by, bz, wx, wy, r, 0, bound).
- CYLINDER (flat punch): radius a, length len from z = 0 up. par = (a, len, ...).
- CONE_CYLINDER (sharp punch): cone with its tip at z = 0, radius a reached at
  z = hc, then the cylinder up to len. par = (a, len, hc, ...).
par[7] is a bounding radius about the body origin (an early out).
Compositions use min / max of distances: exact near faces, approximate near edges,
which only shifts the contact normal of the few particles there.
"""
from __future__ import annotations

import math

from numba import njit

BOX = 0
CYLINDER = 1
CONE_CYLINDER = 2
SHAPE_NAMES = {"box": BOX, "cylinder": CYLINDER, "cone_cylinder": CONE_CYLINDER}


@njit(cache=True, inline="always")
def _sign(a):
    return 1.0 if a >= 0.0 else -1.0


@njit(cache=True)
def box_sdf(px, py, pz, bx, by, bz):
    """Distance and normal of a box of half sizes b centred at the origin."""
    qx = abs(px) - bx
    qy = abs(py) - by
    qz = abs(pz) - bz
    ox = max(qx, 0.0)
    oy = max(qy, 0.0)
    oz = max(qz, 0.0)
    out = math.sqrt(ox * ox + oy * oy + oz * oz)
    if out > 0.0:
        return out, _sign(px) * ox / out, _sign(py) * oy / out, _sign(pz) * oz / out
    if qx >= qy and qx >= qz:
        return qx, _sign(px), 0.0, 0.0
    if qy >= qz:
        return qy, 0.0, _sign(py), 0.0
    return qz, 0.0, 0.0, _sign(pz)


@njit(cache=True)
def rect_sdf(px, py, wx, wy):
    """2D distance and normal of the rectangle |x| <= wx, |y| <= wy (a prism along z)."""
    d, nx, ny, _ = box_sdf(px, py, 0.0, wx, wy, 1.0)
    return d, nx, ny


@njit(cache=True)
def cylinder_sdf(px, py, pz, a, length):
    """Distance and normal of the cylinder radius a, 0 <= z <= length."""
    rho = math.sqrt(px * px + py * py)
    ex = px / rho if rho > 0.0 else 1.0
    ey = py / rho if rho > 0.0 else 0.0
    dr = rho - a
    zc = pz - 0.5 * length
    dz = abs(zc) - 0.5 * length
    sz = _sign(zc)
    if dr > 0.0 or dz > 0.0:
        orr = max(dr, 0.0)
        oz = max(dz, 0.0)
        out = math.sqrt(orr * orr + oz * oz)
        return out, orr * ex / out, orr * ey / out, oz * sz / out
    if dr > dz:
        return dr, ex, ey, 0.0
    return dz, 0.0, 0.0, sz


@njit(cache=True)
def cone_sdf(px, py, pz, a, hc):
    """Distance and normal of the cone with tip at the origin, radius a at z = hc, capped there."""
    rho = math.sqrt(px * px + py * py)
    ex = px / rho if rho > 0.0 else 1.0
    ey = py / rho if rho > 0.0 else 0.0
    slant = math.sqrt(a * a + hc * hc)
    cs = hc / slant   # cos of the half angle
    sn = a / slant    # sin of the half angle
    along = rho * sn + pz * cs
    if along < 0.0:
        d = math.sqrt(rho * rho + pz * pz)
        if d == 0.0:
            return 0.0, 0.0, 0.0, -1.0
        lat, nx, ny, nz = d, ex * rho / d, ey * rho / d, pz / d
    else:
        lat, nx, ny, nz = rho * cs - pz * sn, ex * cs, ey * cs, -sn
    cap = pz - hc
    if cap > lat:
        return cap, 0.0, 0.0, 1.0
    return lat, nx, ny, nz


@njit(cache=True)
def shape_sdf(kind, par, px, py, pz):
    """Distance (m, negative inside) and outward normal of shape `kind` at body-frame p."""
    if kind == BOX:
        r = par[5]
        d, nx, ny, nz = box_sdf(px, py, pz - par[2], par[0] - r, par[1] - r, par[2] - r)
        d -= r
        if par[3] > 0.0 and par[4] > 0.0:
            dh, hx, hy = rect_sdf(px, py, par[3], par[4])
            if -dh > d:
                return -dh, -hx, -hy, 0.0
        return d, nx, ny, nz
    if kind == CYLINDER:
        return cylinder_sdf(px, py, pz, par[0], par[1])
    dc, cx, cy, cz = cone_sdf(px, py, pz, par[0], par[2])
    dy, yx, yy, yz = cylinder_sdf(px, py, pz - par[2], par[0], par[1] - par[2])
    if dy < dc:
        return dy, yx, yy, yz
    return dc, cx, cy, cz
