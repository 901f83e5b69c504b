"""Fixture couplings solved with the specimen: the FC weld and the BSJ friction joint.

A coupling wraps any foam model (solver/specimen.py); its parameters are its own
(solver/codes.py, P_J_*). The rig side (rig/fixtures.py) validates the user's choices
and hands a `FixtureCoupling` of plain SI numbers to the specimen builder.

- FC indenter: rigidly welded to the cage top; the rig's attachment point is the
  cage's bottom-face centre, so the cage pose is the rig pose.
- BSJ: a spherical joint of radius r whose centre is the rig's attachment point, a
  height `joint_height_m` above the cage's bottom-face centre. Translations are
  shared; rotation of the cage relative to the pushrod is resisted by a regularised
  Coulomb torque |tau| <= mu_j |F| r (elastic stick over `stick_angle_rad`, then slip);
  the cage's two tilt angles relative to the pushrod are solved inside
  (solver/ball_joint.py). IE rotation of the cage relative to the pushrod is taken as
  locked (the joint's friction about the pushrod axis is not modelled).
"""
from __future__ import annotations

from dataclasses import dataclass

from solver.codes import FIXTURE_NAMES

FIXTURES = FIXTURE_NAMES


@dataclass(frozen=True)
class FixtureCoupling:
    kind: str = "fc"                     # fc | bsj
    joint_height_m: float = 0.127        # BSJ joint centre above the cage bottom (m)
    joint_friction: float = 0.08         # mu_j, lubricated steel-on-steel (assumption)
    ball_radius_m: float = 0.0127        # r (assumption: a 1 inch ball)
    stick_angle_rad: float = 1e-4        # stick-slip regularisation
    joint_position: str = "pushrod"      # how the height was chosen (metadata)

    @property
    def code(self) -> int:
        return FIXTURES.index(self.kind)

    def describe(self) -> dict:
        d = {"fixture": self.kind}
        if self.kind == "bsj":
            d.update(joint_position=self.joint_position, joint_height_m=self.joint_height_m,
                     joint_friction=self.joint_friction, ball_radius_m=self.ball_radius_m,
                     joint_stick_angle_rad=self.stick_angle_rad)
        return d
