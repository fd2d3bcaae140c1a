#! /usr/bin/env python3
"""One Fast Downward run of the experiment: `fd_run.py DRIVER ARGS...` runs Fast Downward's
driver (a `fast-downward.py`, run with this Python, or an executable) with ARGS, then prints
its wall-clock time and peak resident memory, which Fast Downward does not report (its
"Peak memory" lines are virtual memory), in one line that gasp_parser.py reads:

    fd_run: wall-clock time 0.103512 s, peak resident memory 28776 KiB

The memory is that of the largest of its processes (the driver, the translator or the
search), as gasp's `peak_rss_mb` is that of its one process. The exit code is the driver's
(128 + N when signal N ended it).
"""

import resource
import subprocess
import sys
import time


def main():
    if len(sys.argv) < 2:
        sys.exit("usage: fd_run.py DRIVER [ARGS...]")
    driver, args = sys.argv[1], sys.argv[2:]
    command = [sys.executable, driver] if driver.endswith(".py") else [driver]
    start = time.monotonic()
    try:
        code = subprocess.call(command + args)
    except OSError as e:
        print(f"fd_run: cannot run {driver}: {e}", flush=True)
        sys.exit(127)
    wall = time.monotonic() - start
    peak_kib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    print(
        f"fd_run: wall-clock time {wall:.6f} s, peak resident memory {peak_kib} KiB",
        flush=True,
    )
    sys.exit(code if code >= 0 else 128 - code)


if __name__ == "__main__":
    main()
