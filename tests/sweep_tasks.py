"""Module-level tasks for the executor tests (spawned workers import them by name)."""
import os
from pathlib import Path


def square_or_die(arg):
    """arg = (x, marker, mode): mode 'once' kills its worker the first time (marker
    file absent), 'always' every time; otherwise returns x * x."""
    x, marker, mode = arg
    if mode == "always" or (mode == "once" and not Path(marker).exists()):
        Path(marker).touch()
        os._exit(1)
    return x * x


def sleep_then_return(arg):
    """arg = (seconds, pid_file): writes this worker's pid, sleeps, returns the seconds
    (a long run, e.g. an SPH ramp, that an interrupt must not wait out)."""
    import time
    seconds, pid_file = arg
    Path(pid_file).write_text(str(os.getpid()))
    time.sleep(seconds)
    return seconds
