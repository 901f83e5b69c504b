"""Fixture set-ups of the rig (FC indenter, BSJ pushrod) validated into the specimen coupling.

Defaults come from rig.toml ([fixture.fc], [fixture.bsj]); the BSJ pushrod is 12.7 cm
as built in the study, `astm=True` gives the 38 cm ASTM F2267 asks for. Joint
friction 0.08 (lubricated steel, 0.05-0.1) and ball radius 12.7 mm are assumptions.
"""
from __future__ import annotations

import math

from rig.config import RigConfig
from rig.errors import RigError
from solver.fixtures import FIXTURES, FixtureCoupling

ASTM_F2267_PUSHROD_M = 0.38


def coupling(setup: str, config: RigConfig, pushrod_length_m: float | None = None,
             joint_friction: float | None = None, ball_radius_m: float | None = None,
             astm: bool = False) -> FixtureCoupling:
    if setup not in FIXTURES:
        raise RigError("setup", setup, " | ".join(FIXTURES))
    f = config.fixtures["bsj"]
    length = ASTM_F2267_PUSHROD_M if astm else f.pushrod_length_m
    length = length if pushrod_length_m is None else pushrod_length_m
    mu = f.joint_friction if joint_friction is None else joint_friction
    r = f.ball_radius_m if ball_radius_m is None else ball_radius_m
    for name, v, lo, hi in (("pushrod_length_m", length, 0.001, 1.0),
                            ("joint_friction", mu, 0.0, 1.0), ("ball_radius_m", r, 1e-4, 0.1)):
        if not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
            raise RigError(name, v, f"[{lo:g}, {hi:g}]")
    return FixtureCoupling(kind=setup, joint_height_m=float(length), joint_friction=float(mu),
                           ball_radius_m=float(r), stick_angle_rad=f.stick_angle_rad)
