"""`vivo-bench console fc|bsj`: an instrument console over the SOP plans and the runner.

The console opens the same plan `run` runs (protocols/plans.py) in a RunEngine and
lets a person walk it: `next` runs the next SOP step, `run` to the end, and between
steps `jog`, `mode`, `gains`, `zero` act on the rig through the runner's registry
(so they are checked the same way and recorded). Everything it touches is the
runner or the rig's command API (rig/commands.py), never machine internals.

At a terminal: line editing and history (prompt_toolkit), `next`/`run` go on in the
background so `pause`, `status` and `quit` work while a step runs (a pause takes
effect at the next step boundary). From a pipe (stdin not a tty) it reads plain
lines and runs each command to its end before reading the next, so scripts are
deterministic. `--realtime` paces rig time to the wall clock, in the 5 s data chunks
the rig streams, with a live status line on stderr.

A refused action says why and changes nothing. A gain the linear analysis
(RigCommands.loop_margins) calls unstable asks for confirmation (the next input
line: y to apply). Quitting before the SOP ends aborts the run ("operator quit"):
the rig holds, the file gets its stop document and is closed, and the console says
so. SIGINT / SIGTERM interrupt the run (status "interrupted", exit 5) and end the
session; Ctrl-C at the terminal prompt only clears the line. Exit status:
protocols/outcomes.py of the run's stop status.
"""
from __future__ import annotations

import contextlib
import math
import shlex
import signal
import sys
import threading
import time
from pathlib import Path

from protocols import plan_stubs as ps
from protocols.analysis import Collector
from protocols.errors import PlanError
from protocols.outcomes import EXIT_BAD_INPUT, STATUS_EXIT
from protocols.plans import PLANS, sample_id
from protocols.recording import HDF5Recorder
from protocols.run_engine import RunEngine
from rig.axes import AXES, ROTATIONAL, axis_index
from rig.commands import RigCommands

PROMPT = "vivo> "
# wall seconds the prompt waits for a single step (`next`) to finish before it comes back
# (see _start)
_QUICK_STEP_WAIT_S = 2.0
#: A loop whose gain margin is below this (or unstable) asks for confirmation.
MIN_GAIN_MARGIN = 1.0
MODE_WORDS = {"force": "force", "disp": "displacement", "displacement": "displacement"}


def _pose_edge(a: int, v: float) -> str:
    return f"{math.degrees(v):.4f} deg" if ROTATIONAL[a] else f"{v * 1e3:.4f} mm"


def _load_edge(a: int, v: float) -> str:
    return f"{v:.3f} N.m" if ROTATIONAL[a] else f"{v:.2f} N"


class _Interrupted(Exception):
    """SIGINT / SIGTERM while the console waits for input."""


class Console:
    """One console session: a rig, a recorder, a runner with the SOP opened."""

    def __init__(self, setup: str, specimen: str = "winkler", material: str = "CF-Issa",
                 out=None, overwrite: bool = False, realtime: bool = False, sample=None,
                 stdout=None, stdin=None, speedup: float = 1.0):
        from rich.console import Console as RichConsole
        self.setup = setup
        self.stdin = stdin or sys.stdin
        self.tty = bool(getattr(self.stdin, "isatty", lambda: False)())
        # file None: rich writes to the sys.stdout of the moment, so at a terminal
        # prompt_toolkit's patch_stdout keeps background output above the prompt
        self.out = RichConsole(file=stdout, highlight=False,
                               force_terminal=None if self.tty else False, width=100)
        self.rig = RigCommands.create(setup=setup, specimen=specimen, material=material,
                                      speedup=speedup)
        self.recorder = HDF5Recorder(out, overwrite) if out is not None else None
        self.col = Collector()
        subs = [self.col, self._on_doc] + ([self.recorder] if self.recorder else [])
        self.engine = RunEngine(self.rig, subs)
        from rig.tracker import Tracker    # scipy.spatial: not at CLI start-up
        self.engine.subscribe(Tracker(self.engine.emit))
        self.sid = sample or sample_id()
        self.engine.open(PLANS[setup](sample=self.sid),
                         {"plan": setup, "sample_id": self.sid, "specimen_name": specimen,
                          "front_end": "console"})
        self.realtime = realtime
        self._pace = None
        self._worker: threading.Thread | None = None
        self._events: list[dict] = []
        self._error: BaseException | None = None
        self._in_step = False
        self.plots = 0
        self.commands = {
            "next": (self.cmd_next, "next [STEP]: run the next SOP step"),
            "run": (self.cmd_run, "run: run the SOP to its end"),
            "pause": (self.cmd_pause, "pause: stop at the next step boundary"),
            "resume": (self.cmd_run, "resume: go on after a pause (as run)"),
            "status": (self.cmd_status, "status: axes (mode, setpoint, position, load), monitors"),
            "jog": (self.cmd_jog, "jog AXIS DELTA: move a displacement axis (mm or deg)"),
            "mode": (self.cmd_mode, "mode AXIS force|disp: switch an axis bumplessly"),
            "gains": (self.cmd_gains, "gains AXIS kp=.. ki=.. kd=..: change the axis's "
                                      "gains in its present mode"),
            "zero": (self.cmd_zero, "zero: auto-zero the load cell"),
            "plot": (self.cmd_plot, "plot [FILE.png]: the curves so far to a PNG"),
            "save": (self.cmd_save, "save [FILE.toml] [--overwrite]: the present gains to TOML"),
            "help": (self.cmd_help, "help: this list"),
            "quit": (self.cmd_quit, "quit: end the session (mid-run: abort, hold, close)"),
        }

    # ------------------------------------------------------------------ plumbing
    def say(self, text: str = "") -> None:
        self.out.print(text, markup=False, soft_wrap=True)

    def refuse(self, why) -> None:
        self.say(f"refused: {why}")

    def _on_doc(self, name: str, doc: dict) -> None:
        if name == "event":
            self._events.append(doc)
        elif name == "samples" and self.realtime and len(doc["raw"]):
            self._pace_chunk(doc)

    def _pace_chunk(self, doc: dict) -> None:
        t_rig = float(doc["raw"][-1, 0])
        if self._pace is None:
            self._pace = (time.monotonic(), float(doc["raw"][0, 0]))
        wall0, rig0 = self._pace
        wait = (t_rig - rig0) - (time.monotonic() - wall0)
        if wait > 0:
            time.sleep(wait)
        last = doc["raw"][-1]
        if sys.stderr.isatty():
            sys.stderr.write(f"\r[{doc['step']}] rig {t_rig:8.1f} s  VL {last[3]:8.1f} N  "
                             f"SI {last[9] * 1e3:7.3f} mm ")
            sys.stderr.flush()

    @property
    def running(self) -> bool:
        return self._worker is not None and self._worker.is_alive()

    def _step_label(self) -> tuple[int, int, str]:
        steps = self.engine.plan_steps
        k = self.engine.steps_done + 1
        name = self.engine.next_step or (steps[k - 1] if k <= len(steps) else "end")
        return k, len(steps), name

    def _snapshot(self) -> dict:
        return {"t": self.rig.rig_time_s, "axes": self.rig.axis_status(),
                "events": len(self._events), "monitors": [m.label for m in self.rig.monitors()]}

    def _changes(self, before: dict) -> list[str]:
        after = self._snapshot()
        out = [f"rig time {before['t']:.2f} -> {after['t']:.2f} s"]
        for a, (b, c) in enumerate(zip(before["axes"], after["axes"])):
            if b["mode"] != c["mode"]:
                out.append(f"{c['axis']} mode {b['mode']} -> {c['mode']}")
        b, c = before["axes"][2], after["axes"][2]
        if abs(c["load"] - b["load"]) > 0.5 or abs(c["position"] - b["position"]) > 1e-6:
            out.append(f"VL {b['load']:.1f} -> {c['load']:.1f} N, SI position "
                       f"{b['position'] * 1e3:.3f} -> {c['position'] * 1e3:.3f} mm")
        if before["monitors"] != after["monitors"]:
            out.append("monitors armed: " + (", ".join(after["monitors"]) or "none"))
        for e in self._events[before["events"]:]:
            out.append(f"event: {e['name']} ({e['action']}) in {e['step']} at "
                       f"{e['rig_time_s']:.2f} s")
        return out

    def _run_engine(self, single: bool) -> None:
        before = self._snapshot()
        k, n, name = self._step_label()
        self._pace = None
        try:
            state = self.engine.step() if single else self.engine.resume()
        except (ValueError, PlanError) as exc:         # refused at dispatch; the rig holds
            self._error = exc
            self.say(f"step {k}/{n}: {name} refused: {exc}")
            return
        if sys.stderr.isatty() and self.realtime:
            sys.stderr.write("\n")
        head = f"step {k}/{n}: {name}" if single else f"steps {k}-{self.engine.steps_done}/{n}"
        self.say(head)
        for line in self._changes(before):
            self.say("  " + line)
        if state == "done":
            self.say(f"run ended: {self.engine.exit_status} ({self.engine.reason})")
        elif not single:
            self.say(f"paused before step {self._step_label()[0]}/{n}: {self._step_label()[2]}")

    def _start(self, single: bool) -> None:
        if self.engine.state == "done":
            self.refuse(f"the run has ended ({self.engine.exit_status}: {self.engine.reason})")
            return
        if self.running:
            self.refuse("a step is running (pause, status or quit)")
            return
        if self.tty:
            self._worker = threading.Thread(target=self._run_engine, args=(single,), daemon=True)
            self._worker.start()
            # A single step that ends at once (set-up, specimen, settings) prints its report
            # before the next prompt starts: prompt_toolkit's patch_stdout writes straight
            # onto the half-drawn prompt line while a new prompt is starting up, which a
            # loaded machine made visible ("vivo> step 3/7"). A long step (the ramp) and
            # `run` go on in the background at once, so pause and status can reach them.
            if single:
                self._worker.join(timeout=_QUICK_STEP_WAIT_S)
        else:
            self._in_step = True
            try:
                self._run_engine(single)
            finally:
                self._in_step = False

    def _between_steps(self) -> bool:
        if self.running:
            self.refuse("a step is running; pause first (it stops at the next step boundary)")
            return False
        return True

    def _do(self, plan) -> object:
        self._in_step = True
        try:
            return self.engine.do(plan)
        finally:
            self._in_step = False

    # ------------------------------------------------------------------ commands
    def cmd_next(self, args) -> None:
        if args:
            k, n, name = self._step_label()
            if args[0] != name:
                steps = self.engine.plan_steps
                if args[0] not in steps:
                    self.refuse(f"no step {args[0]!r}; steps: {', '.join(steps)}")
                else:
                    skipped = steps[k - 1:steps.index(args[0])]
                    self.refuse(f"step {args[0]!r} cannot run before "
                                f"{', '.join(repr(s) for s in skipped)}"
                                + (" (auto-zero and pre-load)" if "rig settings" in skipped else "")
                                + f"; next is step {k}/{n}: {name}")
                return
        self._start(True)

    def cmd_run(self, args) -> None:
        self._start(False)

    def cmd_pause(self, args) -> None:
        if not self.running:
            self.refuse("nothing is running")
            return
        self.engine.pause()
        self.say("pausing at the next step boundary")

    def cmd_status(self, args) -> None:
        from rich.table import Table
        k, n, name = self._step_label()
        st = self.rig.status()
        self.say(f"{self.setup.upper()} {self.sid}: rig time {st['rig_time_s']:.2f} s, "
                 f"{'zeroed' if st['zeroed'] else 'not zeroed'}, gains {st['gains']!r}, "
                 f"run {self.engine.state}" + ("" if self.engine.state == "done"
                                               else f", next step {k}/{n}: {name}"))
        t = Table(show_edge=False)
        for col in ("axis", "mode", "setpoint", "position", "load"):
            t.add_column(col, justify="left" if col in ("axis", "mode") else "right")
        for a, s in enumerate(self.rig.axis_status()):
            sp = (_load_edge(a, s["setpoint"]) if s["mode"] == "force"
                  else _pose_edge(a, s["setpoint"]))
            t.add_row(s["axis"], s["mode"], sp, _pose_edge(a, s["position"]),
                      _load_edge(a, s["load"]))
        self.out.print(t)
        mons = self.rig.monitors()
        self.say("event monitors: " + ("; ".join(
            f"{m.label}: {m.kind}.{m.axis} in [{m.low:g}, {m.high:g}] -> {m.action}" for m in mons)
            if mons else "none armed") + " (capacity, travel, oscillation guards always armed)")

    def cmd_jog(self, args) -> None:
        if len(args) != 2 or not self._between_steps():
            if len(args) != 2:
                self.refuse("usage: jog AXIS DELTA (mm or deg)")
            return
        a = axis_index(args[0])
        delta = float(args[1])
        si = math.radians(delta) if ROTATIONAL[a] else delta * 1e-3
        before = self.rig.axis_status()[a]["position"]
        res = self._do(ps.jog(AXES[a], si))
        after = self.rig.axis_status()[a]["position"]
        self.say(f"jog {AXES[a]}: {_pose_edge(a, before)} -> {_pose_edge(a, after)} "
                 f"({res.status}, rig time {res.rig_time_s:.2f} s)")

    def cmd_mode(self, args) -> None:
        if len(args) != 2 or args[1] not in MODE_WORDS:
            self.refuse("usage: mode AXIS force|disp")
            return
        if not self._between_steps():
            return
        a = axis_index(args[0])
        sp = self._do(ps.set_mode(AXES[a], MODE_WORDS[args[1]]))
        self.say(f"{AXES[a]} now in {MODE_WORDS[args[1]]} control, holding "
                 + (_load_edge(a, sp) if args[1] == "force" else _pose_edge(a, sp)))

    def cmd_gains(self, args) -> None:
        if len(args) < 2 or not all("=" in x for x in args[1:]):
            self.refuse("usage: gains AXIS kp=.. ki=.. kd=..")
            return
        if not self._between_steps():
            return
        a = axis_index(args[0])
        mode = self.rig.axis_status()[a]["mode"]
        values = {}
        for x in args[1:]:
            key, v = x.split("=", 1)
            values[key] = float(v)
        gs = self.rig.gains
        for key, v in values.items():
            gs = gs.with_gain(mode, AXES[a], key, v)     # validated (GainError) first
        m = self.rig.loop_margins(gs)[f"{mode}.{AXES[a]}"]
        text = (f"{mode}.{AXES[a]}: gain margin {m.gm_db:.1f} dB, phase margin "
                f"{m.pm_deg:.1f} deg, crossover {m.wgc_hz:.3g} Hz")
        if not m.stable or m.gain_margin < MIN_GAIN_MARGIN:
            self.say(f"the linear analysis says this loop is unstable ({text}); apply anyway? [y/N]")
            answer = self.read_line("apply? [y/N] ")
            if (answer or "").strip().lower() not in ("y", "yes"):
                self.say("gains unchanged")
                return
        self._do(ps.gain(mode, AXES[a], **values))
        self.say(f"gains set: {text}")

    def cmd_zero(self, args) -> None:
        if self._between_steps():
            self._do(ps.auto_zero())
            self.say("load cell auto-zeroed")

    def cmd_plot(self, args) -> None:
        from protocols.run_plots import curves_from_rows, plot_subsidence
        rec = self.col.recorded()
        if not len(rec):
            self.refuse("no loaded data yet (the ramp has not run)")
            return
        self.plots += 1
        stem = Path(self.recorder.path).with_suffix("") if self.recorder else Path(f"console-{self.setup}")
        path = Path(args[0]) if args else Path(f"{stem}-plot{self.plots}.png")
        from protocols.outputs import check_file, prepare
        prepare(check_file("plot", path, False, suffixes=(".png",)))
        ref = self.col.snapshots.get("reference", {}).get("cage_pose")
        c = curves_from_rows(rec, ref, self.rig.weak_side, setup=self.setup)
        plot_subsidence([c], path, title=f"{self.setup.upper()} {self.sid}: curves so far "
                                          f"(rig time {self.rig.rig_time_s:.1f} s)")
        self.say(f"plot written: {path}")

    def cmd_save(self, args) -> None:
        from controllers.gains import to_toml
        from protocols.outputs import check_file, prepare
        names = [a for a in args if a != "--overwrite"]
        path = Path(names[0]) if names else Path(f"gains-{self.setup}.toml")
        prepare(check_file("save", path, "--overwrite" in args, suffixes=(".toml",)))
        path.write_text(to_toml(self.rig.gains))
        self.say(f"gains {self.rig.gains.name!r} saved to {path}")

    def cmd_help(self, args) -> None:
        for _, text in self.commands.values():
            self.say("  " + text)

    def cmd_quit(self, args) -> None:
        k, n, name = self._step_label()
        if self.engine.state != "done":
            # a running step ends at its next data chunk; its thread holds the rig
            self.engine.abort(f"operator quit the console before step {k}/{n}: {name}")
            if self._worker is not None:
                self._worker.join()
            self.say(f"quit before the end (step {k}/{n}: {name}): the rig holds every axis "
                     "in displacement control")
        if self.recorder is not None:
            self.recorder.close()
            self.say(f"{self.recorder.path} closed (status {self.engine.exit_status}: "
                     f"{self.engine.reason})")
        raise SystemExit(STATUS_EXIT[self.engine.exit_status])

    # ------------------------------------------------------------------ loop
    def read_line(self, prompt: str = PROMPT) -> str | None:
        if self.tty:
            try:
                return self._session.prompt(prompt)
            except EOFError:
                return None
            except KeyboardInterrupt:
                return ""
        line = self.stdin.readline()
        if not line:
            return None
        self.say(prompt + line.rstrip("\n"))            # a transcript reads like a session
        return line

    def handle(self, line: str) -> None:
        words = shlex.split(line.split("#", 1)[0])
        if not words:
            return
        cmd = self.commands.get(words[0])
        if cmd is None:
            self.refuse(f"unknown command {words[0]!r} (help lists them)")
            return
        try:
            cmd[0](words[1:])
        except ValueError as exc:          # RigError, PlanError, GainError: nothing changed
            self.refuse(str(exc))

    def _on_signal(self, signum, frame) -> None:
        """SIGINT / SIGTERM: interrupt the run (the rig holds, the file records it); a
        step running in this thread ends at its next data chunk, input waits end now."""
        self.engine.interrupt(f"{signal.Signals(signum).name} received")
        if not self._in_step:
            raise _Interrupted()

    def _interrupted(self) -> int:
        if self._worker is not None:
            self._worker.join()
        self.say(f"interrupted ({self.engine.reason}): the rig holds every axis in "
                 "displacement control")
        if self.recorder is not None:
            self.recorder.close()
            self.say(f"{self.recorder.path} closed (status {self.engine.exit_status})")
        return STATUS_EXIT[self.engine.exit_status]

    def loop(self) -> int:
        """Read and run commands until quit, end of input or a signal; the exit status."""
        if self.tty:
            from prompt_toolkit import PromptSession
            from prompt_toolkit.history import FileHistory
            self._session = PromptSession(history=FileHistory(str(Path.home() / ".vivo_bench_history")))
        self.say(f"vivo-bench console: {self.setup.upper()} SOP, {len(self.engine.plan_steps)} "
                 f"steps ({', '.join(self.engine.plan_steps)}); help lists the commands")
        previous = {s: signal.signal(s, self._on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        guard = contextlib.nullcontext()
        if self.tty:
            from prompt_toolkit.patch_stdout import patch_stdout
            guard = patch_stdout(raw=True)
        try:
            with guard:
                return self._commands()
        finally:
            for s, h in previous.items():
                signal.signal(s, h)

    def _commands(self) -> int:
        try:
            while True:
                line = self.read_line()
                if line is None:
                    self.cmd_quit([])
                self.handle(line)
                if self.engine.exit_status == "interrupted":
                    return self._interrupted()
        except _Interrupted:
            return self._interrupted()
        except SystemExit as done:
            return int(done.code)


def register(sub) -> None:
    from solver.factory import SPECIMENS
    from solver.materials import FOAM_FAMILIES
    p = sub.add_parser("console", help="step through the FC or BSJ SOP interactively")
    p.add_argument("setup", choices=tuple(PLANS))
    p.add_argument("--specimen", default="winkler", choices=SPECIMENS)
    p.add_argument("--material", default="CF-Issa", choices=sorted(FOAM_FAMILIES))
    p.add_argument("--out", default=None, metavar="FILE.h5", help="record the session to HDF5")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    p.add_argument("--realtime", action="store_true",
                   help="pace rig time to the wall clock (the real 153.8 s ramp)")
    p.add_argument("--sample-id", default=None, help="SB-<MMDD>-<NN>-<A|B> (default: today, 01, A)")
    p.add_argument("--speedup", type=float, default=1.0,
                   help="waveform speed-up as for run (default 1; with --realtime: 1 only)")
    p.set_defaults(func=_console)


def _console(args) -> int:
    from protocols.outputs import check_file, prepare
    if args.out is not None:
        prepare(check_file("--out", args.out, args.overwrite, suffixes=(".h5", ".hdf5")))
    if not (args.speedup > 0 and math.isfinite(args.speedup)):
        print(f"vivo-bench: error: --speedup = {args.speedup!r}; allowed: a finite number > 0",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.realtime and args.speedup != 1.0:
        print("vivo-bench: error: --speedup with --realtime; allowed: --speedup 1 (real time "
              "is the SOP's own pace)", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        con = Console(args.setup, args.specimen, args.material, args.out, args.overwrite,
                      args.realtime, args.sample_id, speedup=args.speedup)
    except ValueError as exc:
        print(f"vivo-bench: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return con.loop()
