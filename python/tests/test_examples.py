"""The three scripts of examples/, run at a small size as a user runs them (/usr/bin/python3,
from another folder), their printed output checked."""

import re
import subprocess
import sys

from conftest import SCENARIOS, SOURCE

EXAMPLES = SOURCE / "examples"


def run(script, *args, cwd):
    p = subprocess.run([sys.executable, str(EXAMPLES / script), *map(str, args)], capture_output=True, text=True, cwd=cwd)
    assert p.returncode == 0, p.stderr
    return p.stdout


def test_run_and_plot(tmp_path):
    out = run("run_and_plot.py", SCENARIOS / "gazebo_column.yaml", "--out", tmp_path / "column.png", "--duration", 5,
              cwd=tmp_path)
    assert re.search(r"four quadcopters around a column: success, 51 steps, min distance 0\.\d+ m", out), out
    assert (tmp_path / "column.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_own_simulator(tmp_path):
    out = run("own_simulator.py", SCENARIOS / "gazebo_column.yaml", "--vehicle", "kinematic", "--steps", 30, cwd=tmp_path)
    m = re.search(r"kinematic vehicle: 30 steps, .* max \|x - fmpc.run's x\| (\S+) m", out)
    assert m and float(m.group(1)) == 0.0, out
    out = run("own_simulator.py", SCENARIOS / "gazebo_column.yaml", "--vehicle", "lag", "--steps", 30, cwd=tmp_path)
    m = re.search(r"lag vehicle: 30 steps, .* max \|x - fmpc.run's x\| (\S+) m", out)
    assert m and float(m.group(1)) > 0.01, out


def test_margin_sweep(tmp_path):
    out = run("margin_sweep.py", SCENARIOS / "table1_2.yaml", "--margins", "0,0.1", "--seeds", 2, "--threads", 2,
              cwd=tmp_path)
    rows = re.findall(r"^\s+(\d\.\d{3})\s+(\d+)%\s+(\d+\.\d{3})\s+(\S+)$", out, re.M)
    assert [r[0] for r in rows] == ["0.000", "0.100"], out
    assert all(0 <= int(r[1]) <= 100 for r in rows)
