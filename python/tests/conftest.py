"""Shared fixtures of the tests of the package fmpc (run by CTest: python/CMakeLists.txt sets
PYTHONPATH to the build's package and FMPC_BIN, FMPC_SOURCE_DIR, FMPC_HEAP_PRELOAD)."""

import os
import pathlib
import subprocess
import sys
import threading

import pytest

SOURCE = pathlib.Path(os.environ.get("FMPC_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
SCENARIOS = SOURCE / "scenarios"


def fmpc_bin():
    b = os.environ.get("FMPC_BIN")
    if not b:
        pytest.skip("FMPC_BIN (the fmpc command) is not set: run through ctest")
    return b


def run_cli(*args, check=True):
    """Runs the fmpc command; returns the CompletedProcess (text)."""
    p = subprocess.run([fmpc_bin(), *map(str, args)], capture_output=True, text=True)
    if check and p.returncode != 0:
        raise AssertionError(f"fmpc {' '.join(map(str, args))}: exit {p.returncode}\n{p.stderr}")
    return p


def run_python(code, env=None, check=True):
    """Runs code in a fresh /usr/bin/python3 (sys.executable) with this process's environment."""
    e = dict(os.environ)
    e.update(env or {})
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=e)
    if check and p.returncode != 0:
        raise AssertionError(f"python: exit {p.returncode}\n{p.stdout}\n{p.stderr}")
    return p


def count_while(work):
    """Runs work() on a thread and counts this thread's iterations until it returns. Each
    iteration releases the GIL (Event.wait) and needs it back: if work() held the GIL in C++, the
    count would be 0 or 1 (this thread waits for `started` first, so it cannot count before)."""
    started, done = threading.Event(), threading.Event()

    def target():
        started.set()
        work()
        done.set()

    t = threading.Thread(target=target)
    t.start()
    started.wait()
    ticks = 0
    while not done.wait(0.0002):
        ticks += 1
    t.join()
    return ticks


@pytest.fixture
def scenarios():
    return SCENARIOS
