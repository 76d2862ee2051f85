"""Shared fixtures of the tests of the package fmpc (run by CTest: python/CMakeLists.txt sets
PYTHONPATH to the build's package and FMPC_BIN, FMPC_SOURCE_DIR, FMPC_HEAP_PRELOAD)."""

import os
import pathlib
import subprocess
import sys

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


@pytest.fixture
def scenarios():
    return SCENARIOS
