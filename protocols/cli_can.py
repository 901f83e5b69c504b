"""`vivo-bench can serve | dbc | send | watch`: the rig as a CAN node, and small clients.

`can serve` runs the emulated rig as a node on a bus, paced to the wall clock, until
SIGINT or SIGTERM (or --duration-s of rig time). A served session has no procedure
to complete, so a stop by signal is its normal end: exit status 0, the HDF5 file
closed with the reason. Only when the signal interrupts a plan step that was
running (VB_PlanCommand run/step) is the status 5 (interrupted), as for `run`.
Bad input exits 2 before the bus opens.
"""
from __future__ import annotations

import argparse
import json
import signal
import sys
import time

from protocols.outcomes import EXIT_COMPLETED, EXIT_INTERRUPTED
from solver.factory import SPECIMENS
from solver.materials import FOAM_FAMILIES

SERVE_EPILOG = (
    "exit status: 0 when stopped by SIGINT/SIGTERM or at --duration-s (a served session's "
    "normal end; the file records why), 5 when the signal interrupted a running plan step, "
    "2 bad input. Safety: the client heartbeat watchdog (--watchdog-s) holds the pose and "
    "unloads VL to --preload-n; malformed, unknown and out-of-range frames are counted and "
    "ignored (VB_Diagnostics).")


def _bus_args(p, serving: bool) -> None:
    p.add_argument("--interface", default="socketcand" if not serving else "virtual",
                   choices=("virtual", "socketcand", "socketcan"),
                   help="virtual: in-process python-can bus; socketcand: TCP "
                        + ("server" if serving else "client") + " on --host:--port; "
                        "socketcan: a Linux CAN interface (real hardware or vcan)")
    p.add_argument("--channel", default="can0", help="bus / socketcand channel name (can0)")
    p.add_argument("--host", default="127.0.0.1", help="socketcand address (127.0.0.1)")
    p.add_argument("--port", type=int, default=29536,
                   help="socketcand TCP port (29536" + ("; 0: any free port, printed" if serving
                                                        else "") + ")")


def register(sub) -> None:
    p = sub.add_parser("can", help="the rig as a CAN node (serve) and small clients")
    csub = p.add_subparsers(dest="can_command", required=True)

    s = csub.add_parser("serve", help="run the rig as a CAN node until stopped",
                        epilog=SERVE_EPILOG)
    _bus_args(s, serving=True)
    s.add_argument("--bitrate", type=int, default=1_000_000,
                   help="nominal bit rate (bit/s) for the bus-load check of the telemetry; "
                        "SocketCAN's own bit rate is set with `ip link`")
    s.add_argument("--setup", default="fc", choices=("fc", "bsj"),
                   help="fixture mounted and the SOP plan served (default fc)")
    s.add_argument("--specimen", default="winkler", choices=SPECIMENS)
    s.add_argument("--material", default="CF-Issa", choices=sorted(FOAM_FAMILIES))
    s.add_argument("--gains", default=None, metavar="FILE.toml",
                   help="gain set 0 (default: the shipped pre-calibrated servo response)")
    s.add_argument("--gain-set", action="append", default=[], metavar="FILE.toml",
                   help="further gain sets, numbered 1, 2, ... for VB_GainSelect (repeatable)")
    s.add_argument("--speedup", type=float, default=1.0,
                   help="waveform speed-up of plan steps and ramps (rig time stays paced)")
    s.add_argument("--telemetry-hz", type=float, default=100.0,
                   help="telemetry rate = control chunks per second (default 100)")
    s.add_argument("--watchdog-s", type=float, default=0.5,
                   help="client heartbeat timeout in s (default 0.5)")
    s.add_argument("--unload-s", type=float, default=1.0,
                   help="VL ramp time to the pre-load after a watchdog trip (default 1 s)")
    s.add_argument("--preload-n", type=float, default=10.0,
                   help="SOP pre-load in N, also the watchdog's unload target (default 10)")
    s.add_argument("--sample-id", default=None, help="SB-<MMDD>-<NN>-<A|B> (default: today)")
    s.add_argument("--duration-s", type=float, default=None,
                   help="stop after this much rig time (default: until SIGINT/SIGTERM)")
    s.add_argument("--out", default=None, metavar="FILE.h5", help="record the session to HDF5")
    s.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    s.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    s.set_defaults(func=_serve)

    d = csub.add_parser("dbc", help="write the rig's DBC file")
    d.add_argument("--out", default=None, metavar="FILE.dbc", help="file (default: stdout)")
    d.add_argument("--overwrite", action="store_true")
    d.set_defaults(func=_dbc)

    c = csub.add_parser("send", help="send one command frame to a served rig")
    _bus_args(c, serving=False)
    c.add_argument("what", choices=("axis", "plan", "action", "gains", "estop", "estop-reset"),
                   help="axis AXIS MODE VALUE | plan run|step|pause|stop | action "
                        "auto_zero|set_reference|hold_all|clear_events | gains N | estop | "
                        "estop-reset")
    c.add_argument("args", nargs="*", help="VALUE is in mm or deg (displacement), N or N.m (force)")
    c.add_argument("--ramp-s", type=float, default=0.0, help="axis: ramp time in s (0: a step)")
    c.set_defaults(func=_send)

    w = csub.add_parser("watch", help="decode the telemetry and print it as a live table")
    _bus_args(w, serving=False)
    w.add_argument("--duration-s", type=float, default=None, help="stop after this long")
    w.add_argument("--every-s", type=float, default=0.25, help="refresh period (default 0.25 s)")
    w.set_defaults(func=_watch)


# ---------------------------------------------------------------------- serve
def _serve(args) -> int:
    from controllers import gains as gainsets
    from protocols.can_plan import SopSession
    from protocols.outputs import check_file, prepare
    from protocols.recording import HDF5Recorder
    from rig.canbus.bus import BusOptions, open_bus
    from rig.canbus.node import CanNode, NodeOptions
    from rig.commands import RigCommands
    from rig.config import load_config
    from rig.errors import RigError

    opts = BusOptions(args.interface, args.channel, args.host, args.port, args.bitrate).validated()
    if args.interface != "socketcand" and (args.host != "127.0.0.1" or args.port != 29536):
        raise RigError("--host/--port", f"{args.host}:{args.port}",
                       "only with --interface socketcand")
    if args.duration_s is not None and not args.duration_s > 0:
        raise RigError("--duration-s", args.duration_s, "> 0 s")
    if args.out is not None:
        check_file("--out", args.out, args.overwrite, suffixes=(".h5", ".hdf5"))
    node_opts = NodeOptions(telemetry_hz=args.telemetry_hz, watchdog_s=args.watchdog_s,
                            unload_s=args.unload_s, preload_n=args.preload_n,
                            bitrate=args.bitrate).validated(load_config().tick_s)
    gain0 = gainsets.load(args.gains)
    gain_sets = [gain0] + [gainsets.load(f) for f in args.gain_set]
    if len(gain_sets) > 16:
        raise RigError("--gain-set", len(args.gain_set), "at most 15 (GainSet is 0..15)")
    rig = RigCommands.create(setup=args.setup, specimen=args.specimen, material=args.material,
                             gains=gain0, speedup=args.speedup)
    plan = SopSession(args.setup, preload_n=args.preload_n, sample=args.sample_id)
    recorder = None
    if args.out is not None:
        prepare(args.out)
        recorder = HDF5Recorder(args.out, args.overwrite)
    bus = open_bus(opts)
    node = CanNode(rig, bus, node_opts, plan=plan, gain_sets=gain_sets,
                   subscribers=[recorder] if recorder else [])

    def on_signal(signum, frame):
        node.request_stop(f"stopped by {signal.Signals(signum).name}")

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    # the control loop shares the interpreter with the bus threads: switch often
    switch = sys.getswitchinterval()
    sys.setswitchinterval(0.001)
    where = (f"socketcand on {opts.host}:{bus.port}" if opts.interface == "socketcand"
             else f"{opts.interface} {opts.channel}")
    try:
        node.start({"plan": "can node", "sample_id": plan.sample, "specimen_name": args.specimen,
                    "bus": where, "setup": args.setup})
        print(f"vivo-bench can serve: {where}, channel {opts.channel}, {args.setup} rig, "
              f"telemetry {node_opts.telemetry_hz:g} Hz; SIGINT/SIGTERM stops", file=sys.stderr,
              flush=True)
        node.serve(args.duration_s)
    finally:
        node.close("interrupted" if node.interrupted_plan else "completed")
        if recorder is not None:
            recorder.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        sys.setswitchinterval(switch)
    fig = node.figures()
    fig["reason"] = node.stop_reason
    if args.json:
        print(json.dumps(fig))
    else:
        print(f"vivo-bench can serve: {node.stop_reason}; {fig['telemetry_cycles']} telemetry "
              f"cycles in {fig['wall_s']:.1f} s ({fig['telemetry_hz']:.1f} Hz of "
              f"{fig['telemetry_hz_target']:g}), {fig['overruns']} overruns "
              f"(max {fig['max_late_ms']:.1f} ms late), ignored frames: {fig['malformed']} "
              f"malformed, {fig['unknown_ids']} unknown ID, {fig['out_of_range']} out of range; "
              f"{fig['refused']} refused, {fig['bus_errors']} bus errors", file=sys.stderr)
    return EXIT_INTERRUPTED if node.interrupted_plan else EXIT_COMPLETED


# ---------------------------------------------------------------------- dbc
def _dbc(args) -> int:
    from protocols.outputs import check_file, prepare
    from rig.canbus.codec import dbc_text
    if args.out is None:
        sys.stdout.write(dbc_text())
        return 0
    check_file("--out", args.out, args.overwrite, suffixes=(".dbc",))
    prepare(args.out).write_text(dbc_text(), encoding="ascii")
    return 0


# ---------------------------------------------------------------------- clients
def _client_bus(args):
    import can

    from rig.errors import RigError
    try:
        if args.interface == "socketcand":
            return can.Bus(interface="socketcand", channel=args.channel, host=args.host,
                           port=args.port)
        return can.Bus(interface=args.interface, channel=args.channel)
    except (OSError, can.CanError, TimeoutError) as exc:
        raise RigError("--interface/--host/--port", f"{args.interface} {args.host}:{args.port}",
                       f"a served rig to connect to ({exc})") from None


def _frame(args):
    import math

    from rig.axes import axis_index, mode_index
    from rig.canbus import codec
    from rig.errors import RigError
    a = args.args

    def need(n, usage):
        if len(a) != n:
            raise RigError(f"send {args.what}", " ".join(a) or "(nothing)", usage)

    if args.what == "axis":
        need(3, "AXIS MODE VALUE, e.g. SI force 100 (VALUE mm | deg | N | N.m)")
        ax, mode = axis_index(a[0]), mode_index(a[1])
        try:
            v = float(a[2])
        except ValueError:
            raise RigError("VALUE", a[2], "a number") from None
        if not math.isfinite(args.ramp_s) or args.ramp_s < 0:
            raise RigError("--ramp-s", args.ramp_s, ">= 0 s")
        try:
            return codec.axis_command(ax, mode, codec.from_edge(ax, mode, v), args.ramp_s)
        except Exception as exc:       # cantools: outside the DBC range
            raise RigError("VALUE", v, f"the DBC range of the signal ({exc})") from None
    named = {"plan": ("VB_PlanCommand", "PlanAction", codec.PLAN_ACTIONS),
             "action": ("VB_RigAction", "RigAction", codec.RIG_ACTIONS)}
    if args.what in named:
        message, signal_name, choices = named[args.what]
        codes = {v: k for k, v in choices.items()}
        need(1, " | ".join(codes))
        if a[0] not in codes:
            raise RigError(f"send {args.what}", a[0], " | ".join(codes))
        return codec.encode(message, {signal_name: codes[a[0]]})
    if args.what == "gains":
        need(1, "N (0 .. 15)")
        if not a[0].isdigit() or int(a[0]) > 15:
            raise RigError("send gains", a[0], "0 .. 15")
        return codec.encode("VB_GainSelect", {"GainSet": int(a[0])})
    need(0, "no arguments")
    reset = args.what == "estop-reset"
    return codec.encode("VB_EStop", {"EStop": 0 if reset else 1, "EStopReset": int(reset)})


def _send(args) -> int:
    msg = _frame(args)            # bad input is refused before connecting
    bus = _client_bus(args)
    try:
        bus.send(msg)
        time.sleep(0.05)          # let the frame leave before the socket closes
    finally:
        bus.shutdown()
    print(f"sent 0x{msg.arbitration_id:03X} {bytes(msg.data).hex()}", file=sys.stderr)
    return 0


def table(view) -> str:
    """The telemetry as a table (edge units)."""
    import math

    from rig.axes import AXES, MODES, ROTATIONAL
    from rig.canbus import codec
    st = view.state
    lines = [f"rig time {st.get('RigTime', math.nan):10.3f} s   state {view.run_state or '-':13s}"
             f" SOP step {int(st.get('SopStep', 0)):2d}   gains {int(st.get('GainSetActive', 0))}"
             f"   zeroed {'yes' if st.get('Zeroed') else 'no'}"
             f"   events {', '.join(view.events) or '-'}",
             f"{'axis':5s} {'mode':13s} {'load':>16s} {'pose':>16s} {'setpoint':>16s}"]
    for a, name in enumerate(AXES):
        lu, pu = ("N.m", "deg") if ROTATIONAL[a] else ("N", "mm")
        m = int(view.modes[a])
        sp = codec.to_edge(a, m, view.setpoint[a])
        label = "VL (SI)" if name == "SI" else name
        lines.append(f"{label:7s} {MODES[m]:11s} {view.load[a]:12.3f} {lu:3s} "
                     f"{codec.to_edge(a, 0, view.pose[a]):12.4f} {pu:3s} "
                     f"{sp:12.4f} {(lu if m else pu):3s}")
    dg = view.diagnostics
    lines.append(f"ignored frames: {dg.get('BadFrames', 0)} malformed, {dg.get('UnknownIds', 0)} "
                 f"unknown ID, {dg.get('OutOfRange', 0)} out of range/refused; overruns "
                 f"{dg.get('Overruns', 0)}; telemetry frames {sum(view.counts.values())}")
    return "\n".join(lines)


def _watch(args) -> int:
    from rig.canbus.client import BenchClient
    from rig.errors import RigError
    if not args.every_s > 0:
        raise RigError("--every-s", args.every_s, "> 0 s")
    if args.duration_s is not None and not args.duration_s > 0:
        raise RigError("--duration-s", args.duration_s, "> 0 s")
    client = BenchClient(_client_bus(args), heartbeat=False)
    tty = sys.stdout.isatty()
    end = None if args.duration_s is None else time.monotonic() + args.duration_s
    try:
        while end is None or time.monotonic() < end:
            time.sleep(args.every_s)
            text = table(client.snapshot())
            print(("\x1b[H\x1b[J" if tty else "") + text + ("" if tty else "\n"), flush=True)
    except KeyboardInterrupt:
        pass
    finally:
        client.close()
    return 0
