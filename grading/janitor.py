"""Remove what a grader leaves on the host: its control groups (everything in them killed) and its scratch
folder.  Standard library only: :mod:`grading.session` runs this file as the grader's janitor, and imports
its functions for its own clean-up.

As a program (``python3 -I -S janitor.py CONFIG``, started by :class:`grading.session.Session`): it ignores
SIGINT, SIGTERM and SIGHUP and runs in a session of its own (so neither Ctrl-C nor a signal to the
grader's process group stops it), reads its stdin — a pipe that only the grader and its forked workers hold
open — until its end, which comes when they are all gone however they ended (an exit, SIGKILL, a crash),
then cleans up what ``CONFIG`` (JSON: ``scratch``, ``cgroups``) names, and exits.
"""

import json
import os
import shutil
import signal
import sys
import time


def kill_all(group):
    """SIGKILL every process in the control group folder ``group`` (not below it)."""
    try:
        with open(os.path.join(group, "cgroup.procs")) as f:
            pids = f.read().split()
    except OSError:
        return
    for pid in pids:
        try:
            os.kill(int(pid), signal.SIGKILL)
        except (ValueError, ProcessLookupError, PermissionError):
            pass


def remove(group, wait_s=2.0):
    """Kill everything in ``group`` and below and remove the groups, deepest first; False if one stays busy
    (its processes still exiting) after ``wait_s``."""
    deadline = time.monotonic() + wait_s
    while True:
        busy = False
        for dirpath, _, _ in sorted(os.walk(group), key=lambda w: -w[0].count(os.sep)):
            kill_all(dirpath)
            try:
                os.rmdir(dirpath)
            except FileNotFoundError:
                pass
            except OSError:
                busy = True
        if not busy or time.monotonic() > deadline:
            return not busy
        time.sleep(0.02)


def clean(scratch, cgroups):
    """Remove the control groups (killing what is in them) and the scratch folder."""
    for group in cgroups:
        if os.path.isdir(group):
            remove(group)
    if scratch:
        shutil.rmtree(scratch, ignore_errors=True)


def main():
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_IGN)
    config = json.loads(sys.argv[1])
    while os.read(0, 4096):  # nothing is ever written: this returns b"" when the last holder is gone
        pass
    clean(config["scratch"], config["cgroups"])


if __name__ == "__main__":
    main()
