"""The one rig command API: every action a person or program takes on the rig.

Mode, setpoint, jog, gains, auto-zero, reference, monitors, switches, start of a
plan step and emergency stop all go through `RigCommands`, which validates first
(RigError / GainError / SpecimenError: field, value, allowed) and only then touches
the machine, so nothing moves on bad input. The CLI uses it now; a console and a
CAN node later drive the same methods.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controllers import gains as gainsets
from controllers.gains import GainSet
from rig.axes import (AXES, CAPACITY, DISPLACEMENT, FORCE, MODES, axis_index, check_pose,
                      mode_index)
from rig.clock import Clock
from rig.config import COORDINATES, RigConfig, load_config
from rig.coordinates import from_setting, to_setting
from solver.factory import DEFAULT as DEFAULT_SPECIMEN
from rig.errors import RigError
from rig.event_monitor import Monitor
from rig.fixtures import coupling
from rig.machine import Machine, SegmentResult
from rig.layout import AX_VLIG, AX_X
from rig.tick_loop import SETTLE_ALL
from rig.waveform import Waveform, move
from solver.factory import make as make_specimen


@dataclass(frozen=True)
class Readback:
    """What a front-end reads of the rig at one instant (SI, rig axis order AP..IE):
    `load` the load cell at the last tick (N, N.m), `pose` the encoder pose relative
    to the reference (m, rad), `setpoint` each axis's setpoint in its mode's unit,
    `modes` 0 displacement / 1 force."""
    rig_time_s: float
    load: np.ndarray
    pose: np.ndarray
    setpoint: np.ndarray
    modes: np.ndarray
    zeroed: bool
    estopped: bool


class RigCommands:
    """Validated commands on one emulated rig with its mounted specimen."""

    def __init__(self, machine: Machine, setup: str, material: str, specimen_name: str):
        self.m = machine
        self.setup = setup
        self.material = material
        self.specimen_name = specimen_name
        self.coordinates = machine.config.coordinates
        self.log: list[tuple] = []

    @classmethod
    def create(cls, setup: str = "fc", specimen: str = DEFAULT_SPECIMEN, material: str = "CF-Issa",
               gains: str | Path | GainSet | None = None, speedup: float = 1.0,
               tick_s: float | None = None, config: RigConfig | None = None,
               pushrod_length_m: float | None = None, joint_friction: float | None = None,
               astm_pushrod: bool = False, materials=None,
               winkler_overrides: dict | None = None, joint_position: str | None = None,
               joint_height_m: float | None = None, specimen_options: dict | None = None
               ) -> "RigCommands":
        """A rig with the `setup` fixture (fc | bsj) and a fresh specimen mounted."""
        cfg = config or load_config()
        if cfg.ilc:
            raise RigError("switches.ilc", True, "false (this rig has no ILC learner; the SOP runs with ILC off)")
        fx = coupling(setup, cfg, pushrod_length_m, joint_friction, astm=astm_pushrod,
                      joint_position=joint_position, joint_height_m=joint_height_m)
        clock = Clock(cfg.tick_s if tick_s is None else tick_s, speedup)
        gs = gains if isinstance(gains, GainSet) else gainsets.load(gains)
        spec = make_specimen(specimen, material, fx, materials, winkler_overrides,
                             **(specimen_options or {}))
        return cls(Machine(cfg, spec, gs, setup, clock), setup, material, specimen)

    # ------------------------------------------------------------------ helpers
    def _guard(self) -> None:
        if self.m.estopped:
            raise RigError("rig", "emergency-stopped", "reset_emergency_stop() first")

    def _check_setpoint(self, a: int, mode: int, value) -> float:
        v = float(value) if isinstance(value, (int, float)) else math.nan
        if mode == FORCE:
            if not math.isfinite(v) or abs(v) > CAPACITY[a]:
                raise RigError(f"setpoint.{AXES[a]}", value,
                               f"|load| <= {CAPACITY[a]:g} (capacity of {AXES[a]})")
        elif not math.isfinite(v) or abs(v) > self.m.config.travel[a]:
            raise RigError(f"setpoint.{AXES[a]}", value,
                           f"|position| <= {self.m.config.travel[a]:g} (travel of {AXES[a]})")
        return v

    # ------------------------------------------------------------------ commands
    def set_mode(self, axis: str, mode: str, setpoint: float | None = None) -> None:
        a, m = axis_index(axis), mode_index(mode)
        self._guard()
        if setpoint is not None:
            setpoint = self._check_setpoint(a, m, setpoint)
        self.m.set_mode(a, m, setpoint)
        self.log.append(("set_mode", AXES[a], mode, setpoint))

    def set_setpoint(self, axis: str, value: float) -> None:
        a = axis_index(axis)
        self._guard()
        self.m.setpoint[a] = self._check_setpoint(a, int(self.m.modes()[a]), value)
        self.log.append(("set_setpoint", AXES[a], value))

    def jog(self, axis: str, delta: float, duration_s: float = 1.0, on_chunk=None,
            keep_raw: bool = True) -> SegmentResult:
        """Move one displacement-controlled axis by `delta` (m or rad) over duration_s
        (waveform time), then wait until it is within 10 encoder counts (0.05 s);
        `on_chunk(raw, recorded)` streams the data and `keep_raw` is as in start_step."""
        a = axis_index(axis)
        self._guard()
        if self.m.modes()[a] != DISPLACEMENT:
            raise RigError(f"mode.{AXES[a]}", MODES[self.m.modes()[a]], "displacement (to jog)")
        start = self.m.setpoint[a]
        end = self._check_setpoint(a, DISPLACEMENT, float(start) + float(delta))
        self.log.append(("jog", AXES[a], delta))
        settle = (a, 10.0 * self.m.config.encoder[a], 0.05)
        return self.m.run(f"jog {AXES[a]}", {a: move(start, end, duration_s)}, settle, 5.0, on_chunk,
                          keep_raw)

    def move_pose(self, pose, duration_s: float = 1.0, setting: str | None = None) -> SegmentResult:
        """Move every axis (all in displacement control) to `pose` relative to the
        reference, given in the coordinate setting (default: the rig's)."""
        self._guard()
        target = from_setting(pose, setting or self.coordinates)
        if (self.m.modes() != DISPLACEMENT).any():
            raise RigError("modes", [MODES[v] for v in self.m.modes()], "all displacement (to move)")
        target = check_pose(target, self.m.config.travel, "pose")
        self.log.append(("move_pose", target.tolist()))
        wf = {a: move(self.m.setpoint[a], target[a], duration_s) for a in range(6)}
        # settle: every axis within 10 encoder counts for 0.05 s
        return self.m.run("move pose", wf, (SETTLE_ALL, 10.0, 0.05), 5.0)

    def pose_in_setting(self, setting: str | None = None) -> np.ndarray:
        """The encoder pose relative to the reference in a coordinate setting."""
        return to_setting(self.m.pose_rel(), setting or self.coordinates)

    def set_gains(self, gains: str | Path | GainSet) -> None:
        gs = gains if isinstance(gains, GainSet) else gainsets.load(gains)
        self.m.set_gains(gs)
        self.log.append(("set_gains", gs.name))

    def set_gain(self, mode: str, axis: str, key: str, value: float) -> None:
        a = axis_index(axis)
        self.m.set_gains(self.m.gains.with_gain(mode, gainsets.AXIS_ORDER[a], key, value))
        self.log.append(("set_gain", mode, AXES[a], key, value))

    def auto_zero(self) -> None:
        self._guard()
        self.m.auto_zero()
        self.log.append(("auto_zero",))

    def set_reference(self) -> None:
        self._guard()
        self.m.set_reference()
        self.log.append(("set_reference",))

    def set_monitors(self, monitors) -> None:
        self.m.set_monitors([mon.validated() for mon in monitors])
        self.log.append(("set_monitors", [mon.label for mon in monitors]))

    def add_monitor(self, monitor: Monitor) -> None:
        self.set_monitors(self.m.monitors + [monitor])

    def set_switch(self, name: str, value) -> None:
        """virtual_ligaments (bool), ilc (only false), coordinates (cartesian | grood_suntay)."""
        c = self.m.config
        if name == "virtual_ligaments" and isinstance(value, bool):
            self.m.ax[:, AX_VLIG] = c.virtual_ligament_stiffness if value else 0.0
        elif name == "ilc" and value is False:
            pass
        elif name == "coordinates" and value in COORDINATES:
            self.coordinates = value
        else:
            allowed = {"virtual_ligaments": "true | false", "ilc": "false (no ILC learner)",
                       "coordinates": " | ".join(COORDINATES)}
            raise RigError(f"switch.{name}", value, allowed.get(name, " | ".join(allowed)))
        self.log.append(("set_switch", name, value))

    def start_step(self, name: str, waveforms: dict[str, Waveform], settle=None,
                   settle_max_s: float = 0.0, on_chunk=None, keep_raw: bool = True) -> SegmentResult:
        """Run one plan step: {axis: waveform} (setpoints in each axis's mode units);
        `settle = (axis, tolerance, hold_s)` extends it until that axis has settled
        (axis "all": every axis within `tolerance` encoder counts). `on_chunk(raw,
        recorded)` gets the rows as they come; with `keep_raw` False the result's raw
        is the last row only (a caller that takes the rows from on_chunk: faster)."""
        self._guard()
        wf = {}
        modes = self.m.modes()
        for ax_name, w in waveforms.items():
            a = axis_index(ax_name)
            for v in (min(w.values), max(w.values)):
                self._check_setpoint(a, int(modes[a]), v)
            wf[a] = w
        if settle is not None:
            a = SETTLE_ALL if settle[0] == "all" else axis_index(settle[0])
            settle = (a, float(settle[1]), float(settle[2]))
        self.log.append(("start_step", name))
        return self.m.run(name, wf, settle, settle_max_s, on_chunk, keep_raw)

    def emergency_stop(self) -> None:
        """Hold every axis where it is in displacement control and refuse motion (a
        running step ends at its next data chunk)."""
        self.m.stop_requested = True
        self.m.hold_all()
        self.m.estopped = True
        self.log.append(("emergency_stop",))

    def request_stop(self) -> None:
        """End the running plan step at the next data chunk (the rig then holds)."""
        self.m.stop_requested = True
        self.log.append(("request_stop",))

    def reset_emergency_stop(self) -> None:
        self.m.estopped = False
        self.log.append(("reset_emergency_stop",))

    def hold_all(self) -> None:
        self.m.hold_all()
        self.log.append(("hold_all",))

    def set_speedup(self, speedup: float) -> None:
        self.m.clock = Clock(self.m.clock.tick_s, speedup)
        self.log.append(("set_speedup", speedup))

    # ------------------------------------------------------------------ state
    def status(self) -> dict:
        m = self.m
        return {"setup": self.setup, "specimen": self.specimen_name, "material": self.material,
                "rig_time_s": m.rig_time_s, "modes": {AXES[a]: MODES[v] for a, v in enumerate(m.modes())},
                "load": dict(zip(AXES, m.load.tolist())),
                "pose_rel": dict(zip(AXES, m.pose_rel().tolist())),
                "coordinates": self.coordinates,
                "pose_in_setting": self.pose_in_setting().tolist(),
                "cage_pose": dict(zip(AXES, m.cage_pose().tolist())),
                "zeroed": m.zeroed, "estopped": m.estopped, "gains": m.gains.name,
                "speedup": m.clock.speedup, "tick_s": m.clock.tick_s}

    def readback(self) -> Readback:
        """Copies of the present load, pose, setpoints and modes (read only)."""
        m = self.m
        return Readback(m.rig_time_s, m.load.copy(), m.pose_rel(), m.setpoint.copy(),
                        m.modes().copy(), m.zeroed, m.estopped)

    @property
    def zeroed(self) -> bool:
        return self.m.zeroed

    # read-only views for the runner and front-ends (no front-end reaches into `m`)
    @property
    def rig_time_s(self) -> float:
        return self.m.rig_time_s

    @property
    def tick_s(self) -> float:
        return self.m.clock.tick_s

    @property
    def speedup(self) -> float:
        return self.m.clock.speedup

    @property
    def weak_side(self) -> int:
        """+1 or -1: the sign of FE rotation towards the weaker foam."""
        return self.m.specimen.weak_side

    @property
    def gains(self) -> GainSet:
        return self.m.gains

    def modes(self) -> np.ndarray:
        """Control mode per axis (0 displacement, 1 force), a copy."""
        return self.m.modes().copy()

    def setpoints(self) -> np.ndarray:
        """Setpoint per axis in its mode's SI unit (m, rad / N, N.m), a copy."""
        return self.m.setpoint.copy()

    def travel(self) -> np.ndarray:
        """+/- travel per axis about the fixture datum (m, rad)."""
        return np.asarray(self.m.config.travel, float).copy()

    def monitors(self) -> list[Monitor]:
        """The armed event monitors (the built-in guards are always armed as well)."""
        return list(self.m.monitors)

    def axis_status(self) -> list[dict]:
        """Per axis: name, mode, setpoint (mode's SI unit), position relative to the
        reference (m, rad) and load (N, N.m)."""
        modes, pose = self.m.modes(), self.m.pose_rel()
        return [{"axis": ax, "mode": MODES[modes[a]], "setpoint": float(self.m.setpoint[a]),
                 "position": float(pose[a]), "load": float(self.m.load[a])}
                for a, ax in enumerate(AXES)]

    def loop_margins(self, gains: GainSet | None = None) -> dict:
        """Linear margins of every axis loop (controllers/analysis.py) for `gains`
        (default: the rig's) against the specimen's present tangent stiffness: the
        one place a front-end asks whether a gain set is stable."""
        from controllers.analysis import analyse
        k = np.abs(np.diag(self.specimen_tangent()))
        return analyse(gains or self.m.gains, k, self.servo_model())

    def specimen_snapshot(self) -> dict:
        st = self.m.specimen.state()
        # the tick loop writes the specimen's wrench into the machine's array (m.wspec)
        d = {"cage_pose": st.cage_pose, "wrench": self.m.wspec.copy()}
        d.update(st.fields)
        return d

    def specimen_run_info(self) -> dict:
        """What the specimen reports about the run for the summary (e.g. the SPH
        specimen's particles, sph_steps, resolves, max_ke_ratio; {} for others)."""
        return self.m.specimen.run_info()

    def watch_specimen_resolves(self, callback):
        """Progress of a host-solved specimen (SPH): `callback(model, record)` after each
        re-solve; returns the model (run figures, field snapshots) or None."""
        return self.m.specimen.watch_resolves(callback)

    def specimen_tangent(self, loading=None) -> np.ndarray:
        """The mounted specimen's 6x6 tangent stiffness at its committed state and the
        rig's present pose (N/m, N/rad, N.m/m, N.m/rad; rig axis order), through the
        Specimen interface; `loading` (6 signs) takes the loading branch along the
        axes a loading path is moving (Specimen.tangent)."""
        return np.asarray(self.m.specimen.tangent(pose=self.m.ax[:, AX_X].copy(),
                                                  loading=loading), dtype=float)

    def servo_model(self):
        """The axes' position-drive model (natural frequency, damping, tick) for loop
        analysis (controllers/loop_model.py)."""
        from controllers.loop_model import ServoModel
        return ServoModel(float(self.m.config.wn_rad_s), float(self.m.config.damping),
                          float(self.m.clock.tick_s))

    def describe(self) -> dict:
        return {"setup": self.setup, "specimen": self.m.specimen.describe(),
                "gains": self.m.gains.to_dict(), "tick_s": self.m.clock.tick_s,
                "speedup": self.m.clock.speedup, "coordinates": self.coordinates,
                "fixture": {k: v for k, v in vars(self.m.config.fixtures[self.setup]).items()},
                "virtual_ligaments": bool(np.any(self.m.ax[:, AX_VLIG] != 0)), "ilc": False,
                "rig_config": self.m.config.raw}

