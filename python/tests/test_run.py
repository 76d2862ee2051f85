"""fmpc.run, fmpc.Result, fmpc.Simulator against `fmpc run --out` (the same simulation, the same
files), and the GIL released while they fly."""

import csv
import json

import numpy as np
import pytest

import fmpc
from conftest import SCENARIOS, count_while, run_cli

COLUMN = SCENARIOS / "gazebo_column.yaml"


def fixed(v, digits):
    """trajectory.csv's number format (no "-0.000000")."""
    if abs(v) < 0.5 * 10.0 ** -digits:
        v = 0.0
    return f"{v:.{digits}f}"


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def without_times(summary):
    s = dict(summary)
    s.pop("solve_us")  # wall times differ from run to run
    return s


@pytest.fixture(scope="module")
def column_runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli")
    run_cli("run", COLUMN, "--out", out / "cli")
    sc = fmpc.load_scenario(COLUMN)
    return out, sc, fmpc.run(sc)


def test_run_equals_fmpc_run(column_runs):
    out, sc, res = column_runs
    rows = read_csv(out / "cli" / "trajectory.csv")
    n = sc.size
    assert res.positions.shape == (len(rows) // n, n, 3) == res.commands.shape
    assert res.t.shape == (len(rows) // n,) and res.status.shape == (len(rows) // n, n)
    for r in rows:
        k, i = int(r["step"]), int(r["agent"])
        assert fixed(res.t[k], 4) == r["t"] and res.step[k] == k
        assert [fixed(v, 6) for v in res.positions[k, i]] == [r["x"], r["y"], r["z"]]
        assert [fixed(v, 6) for v in res.commands[k, i]] == [r["ux"], r["uy"], r["uz"]]
        assert res.status[k, i] == r["status"]
    cli = json.loads((out / "cli" / "summary.json").read_text())
    assert without_times(res.summary) == without_times(cli)
    assert set(res.summary["solve_us"]) == set(cli["solve_us"])
    assert res.summary["success"] and res.summary["scenario"] == sc.name
    assert res.predicted.shape == (len(res.t), n, 15, 3) and res.predicted.dtype == np.float32
    assert res.solve_us.dtype == np.float32 and (res.solve_us > 0).all()
    assert "success" in repr(res)


def test_write_gives_the_files_of_fmpc_run(column_runs, tmp_path):
    out, sc, res = column_runs
    assert res.write(tmp_path / "py") == str(tmp_path / "py")
    cli, py = out / "cli", tmp_path / "py"
    assert sorted(p.name for p in py.iterdir()) == sorted(p.name for p in cli.iterdir())
    assert (py / "scenario.yaml").read_bytes() == (cli / "scenario.yaml").read_bytes()
    assert (py / "predicted.f32").read_bytes() == (cli / "predicted.f32").read_bytes()
    a, b = read_csv(py / "trajectory.csv"), read_csv(cli / "trajectory.csv")
    assert len(a) == len(b)
    for x, y in zip(a, b):
        x.pop("solve_us"), y.pop("solve_us")
        assert x == y
    assert without_times(json.loads((py / "summary.json").read_text())) == without_times(res.summary)
    # the predicted plans start where the command takes the quadcopter: x(k+1|k) = x(k) + T u(k)
    np.testing.assert_allclose(res.predicted[:, :, 0], res.positions + sc.dt * res.commands, atol=1e-5)


def test_run_options(column_runs):
    _, sc, res = column_runs
    # threads do not change the result; another seed does; the scenario keeps its own
    two = fmpc.run(sc, threads=2, predicted=False)
    np.testing.assert_array_equal(two.positions, res.positions)
    assert two.predicted is None
    s7 = fmpc.run(sc, seed=7, predicted=False)
    assert s7.scenario.seed == 7 and sc.seed == 1 and not np.array_equal(s7.positions, res.positions)
    np.testing.assert_array_equal(s7.positions, fmpc.run(sc.with_overrides({"seed": 7}), predicted=False).positions)
    every = fmpc.run(sc, log_every=10, predicted=False)
    assert every.step.tolist() == list(range(0, 201, 10))
    np.testing.assert_array_equal(every.positions, res.positions[::10])
    for bad in ({"seed": -1}, {"seed": 1.5}, {"threads": 0}, {"log_every": 0}):
        with pytest.raises(ValueError):
            fmpc.run(sc, **bad)
    with pytest.raises(TypeError):
        fmpc.run("scenarios/swap2.yaml")


def test_views_are_read_only_and_keep_the_run_alive(column_runs):
    _, sc, _ = column_runs
    x = fmpc.run(sc, predicted=False).positions  # the Result is gone, its buffer is not
    assert not x.flags.writeable and x.base is not None
    with pytest.raises(ValueError):
        x[0, 0, 0] = 1.0
    assert x[0].tolist() == sc.positions.tolist()


def test_simulator_step_by_step(column_runs):
    _, sc, res = column_runs
    sim = fmpc.Simulator(sc, predicted=False)
    assert sim.time == 0.0 and sim.step_index == 0 and not sim.finished
    np.testing.assert_array_equal(sim.positions, sc.positions)
    with pytest.raises(RuntimeError, match="not over"):
        sim.result()
    k = 0
    while True:
        more = sim.step()
        np.testing.assert_array_equal(sim.commands, res.commands[k])
        assert list(sim.statuses) == list(res.status[k]) and sim.solve_us.shape == (4,)
        if not more:
            break
        k += 1
        assert sim.step_index == k and sim.time == pytest.approx(k * sc.dt)
        np.testing.assert_array_equal(sim.positions, res.positions[k])
    assert k == len(res.t) - 1 and sim.finished and not sim.step()
    np.testing.assert_array_equal(sim.result().positions, res.positions)
    assert sim.scenario.to_yaml() == sc.to_yaml()
    np.testing.assert_array_equal(fmpc.Simulator(sc, predicted=False).run().positions, res.positions)


def test_run_releases_the_gil():
    sc = fmpc.load_scenario(COLUMN)
    ticks = count_while(lambda: fmpc.run(sc, predicted=False))
    assert ticks >= 5, ticks

