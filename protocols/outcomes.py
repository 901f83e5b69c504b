"""How a command ended, as the process exit status: one table for every front-end.

The bench's outcomes are honest (DESIGN.md): 0 only for a completed procedure; a
distinct code for each way a run can end short of that. `vivo-bench --help`, the
README and every sub-command's epilog print `EXIT_CODES_HELP`, so the numbers are
written out in this module alone.
"""
from __future__ import annotations

#: The procedure (or command) ran to its end.
EXIT_COMPLETED = 0
#: Something went wrong inside the bench itself (a bug: a traceback is printed).
EXIT_INTERNAL = 1
#: Bad input: a flag, field or file the bench refused before any work started.
EXIT_BAD_INPUT = 2
#: An event monitor stopped the procedure (e.g. the +/-9 mm VL hard stop); the rig
#: holds the stop pose and the file records the event.
EXIT_EVENT_STOP = 3
#: The procedure was aborted: an abort command, a rig guard (capacity, travel, an
#: unstable axis) or a specimen / numerical failure; the rig holds.
EXIT_ABORTED = 4
#: Interrupted by SIGINT (Ctrl-C) or SIGTERM: the rig holds and the file is closed
#: with the reason recorded.
EXIT_INTERRUPTED = 5

#: Runner stop statuses (the `stop` document's `exit_status`) -> exit code.
STATUS_EXIT = {
    "success": EXIT_COMPLETED,
    "stopped": EXIT_EVENT_STOP,
    "aborted": EXIT_ABORTED,
    "interrupted": EXIT_INTERRUPTED,
}

EXIT_CODES_HELP = (
    "exit status: 0 completed, 2 bad input (nothing was run), "
    "3 stopped by an event monitor (e.g. the VL hard stop), "
    "4 aborted (abort, rig guard, specimen or numerical failure), "
    "5 interrupted (Ctrl-C / SIGTERM; the file records it), 1 internal error")


def exit_code(statuses) -> int:
    """The exit code of one or several runs: the most severe of their outcomes.

    Severity: interrupted > aborted > stopped > success. Unknown statuses are a bug."""
    order = ("success", "stopped", "aborted", "interrupted")
    worst = "success"
    for s in ([statuses] if isinstance(statuses, str) else statuses):
        if s not in STATUS_EXIT:
            raise KeyError(f"unknown run status {s!r}; known: {', '.join(order)}")
        if order.index(s) > order.index(worst):
            worst = s
    return STATUS_EXIT[worst]
