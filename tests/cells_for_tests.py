"""Trivial cell functions for the executor tests (module-level, so that worker processes can import them)."""

import os
import time
from pathlib import Path


def square(x):
    return {"x": x, "y": x * x}


def fail_on_three(x):
    if x == 3:
        raise ValueError("three is not allowed")
    return x * 10


def die_once(arg):
    """Kill the worker process the first time it runs ``x == die`` (a marker file remembers), else ``10 x``."""
    x, die, marker = arg
    time.sleep(0.05)
    if x == die and not os.path.exists(marker):
        Path(marker).write_text("died")
        os._exit(1)
    return x * 10


def slow_square(arg):
    """``x * x`` after ``delay`` seconds (a cell long enough to be killed mid-run)."""
    x, delay = arg
    time.sleep(delay)
    return x * x
