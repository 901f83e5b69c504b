"""Fixture set-ups of the rig (FC indenter, BSJ pushrod) validated into the specimen coupling.

Defaults come from rig.toml ([fixture.fc], [fixture.bsj]). The BSJ joint centre's
height above the cage's bottom-face centre is its own parameter, chosen by
`joint_position`:

- `implant` (default): a socket on the cage top, the height of the cage (10 mm); the
  study's text puts the lubricated ball-and-socket joint between pushrod and implant;
- `pushrod`: the long-pushrod pivot, pushrod_length_mm above the cage bottom (the
  study's 12.7 cm as built; the shipped model before this option existed);
- `astm`: ASTM F2267's 38 cm from the centre of the spherical surface;

or an explicit `joint_height_m`. Joint friction 0.08 (lubricated steel, 0.05-0.1) and
ball radius 12.7 mm are assumptions.
"""
from __future__ import annotations

import math

from rig.config import JOINT_POSITIONS, RigConfig
from rig.errors import RigError
from solver.fixtures import FIXTURES, FixtureCoupling

ASTM_F2267_PUSHROD_M = 0.38
#: Joint-centre heights allowed (m): above 1 mm (a ball inside the cage would not
#: be a joint of this fixture), at most 1 m (the rig's working height).
JOINT_HEIGHT_RANGE_M = (0.001, 1.0)


def joint_height(config: RigConfig, joint_position: str | None = None,
                 pushrod_length_m: float | None = None) -> tuple[str, float]:
    """(position name, joint-centre height above the cage bottom, m) of a named position."""
    f = config.fixtures["bsj"]
    pos = f.joint_position if joint_position is None else joint_position
    if pos not in JOINT_POSITIONS:
        raise RigError("--joint-position", pos, " | ".join(JOINT_POSITIONS))
    if pos == "implant":
        return pos, f.implant_height_m
    if pos == "astm":
        return pos, ASTM_F2267_PUSHROD_M
    return pos, f.pushrod_length_m if pushrod_length_m is None else pushrod_length_m


def coupling(setup: str, config: RigConfig, pushrod_length_m: float | None = None,
             joint_friction: float | None = None, ball_radius_m: float | None = None,
             astm: bool = False, joint_position: str | None = None,
             joint_height_m: float | None = None) -> FixtureCoupling:
    """The fixture coupling of `setup`; BSJ options (`astm` is joint_position="astm";
    a `pushrod_length_m` alone means the pushrod position) are refused for FC."""
    if setup not in FIXTURES:
        raise RigError("setup", setup, " | ".join(FIXTURES))
    f = config.fixtures["bsj"]
    if astm:
        if joint_position not in (None, "astm"):
            raise RigError("--astm-pushrod", True, f"not with --joint-position {joint_position}")
        joint_position = "astm"
    if pushrod_length_m is not None and joint_position is None:
        joint_position = "pushrod"
    pos, height = joint_height(config, joint_position, pushrod_length_m)
    if joint_height_m is not None:
        pos, height = "given", joint_height_m
    mu = f.joint_friction if joint_friction is None else joint_friction
    r = f.ball_radius_m if ball_radius_m is None else ball_radius_m
    lo, hi = JOINT_HEIGHT_RANGE_M
    for name, v, a, b, scale, unit in (
            ("--joint-height-mm", height, lo, hi, 1e3, " mm"),
            ("--joint-friction", mu, 0.0, 1.0, 1.0, ""),
            ("ball_radius_mm", r, 1e-4, 0.1, 1e3, " mm")):
        if not isinstance(v, (int, float)) or not math.isfinite(v) or not a <= v <= b:
            shown = v * scale if isinstance(v, (int, float)) else v
            raise RigError(name, shown, f"[{a * scale:g}, {b * scale:g}]{unit}")
    return FixtureCoupling(kind=setup, joint_height_m=float(height), joint_friction=float(mu),
                           ball_radius_m=float(r), stick_angle_rad=f.stick_angle_rad,
                           joint_position=pos)
