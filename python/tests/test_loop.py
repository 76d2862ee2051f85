"""The "your own simulator" loop (examples/own_simulator.py, docs/python.md): fmpc.Controller in a
Python loop, passed the messages the simulator passes, reproduces fmpc.run to 1e-12."""

import importlib.util

import numpy as np
import pytest

import fmpc
from conftest import SCENARIOS, SOURCE


def example():
    spec = importlib.util.spec_from_file_location("own_simulator", SOURCE / "examples" / "own_simulator.py")
    m = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(m)
    return m


@pytest.mark.parametrize(
    "name, overrides",
    [
        ("gazebo_column.yaml", {}),  # 4 quadcopters, noise, a cylinder within a finite sensing radius
        ("gazebo_column.yaml", {"controller.architecture": "decentralized", "duration": 5}),  # no plans shared
        ("table1_4.yaml", {"duration": 6}),
        ("five_aligned.yaml", {"duration": 4}),
        ("reference_obstacle.yaml", {"duration": 6}),  # predefined references (Eq. 33)
        ("gazebo_column.yaml", "uncontrolled"),  # quadcopter 1 hovers and shares a zero plan
    ],
)
def test_own_loop_reproduces_run(name, overrides):
    sc = fmpc.load_scenario(SCENARIOS / name)
    if overrides == "uncontrolled":
        agents = sc.get("agents")
        agents[1]["controlled"] = False
        overrides = {"agents": agents, "duration": 6}
    if overrides:
        sc = sc.with_overrides(overrides)
    xs, us = example().fly(sc)
    res = fmpc.run(sc, predicted=False)
    steps = len(res.t)
    assert steps >= min(len(xs), 40)  # the run may stop early once settled: compare what it flew
    gap_x = np.abs(xs[:steps] - res.positions).max()
    gap_u = np.abs(us[:steps] - res.commands).max()
    print(f"{name} {overrides}: {steps} steps x {sc.size} quadcopters, max |dx| {gap_x:.3g} m, |du| {gap_u:.3g} m/s")
    assert gap_x <= 1e-12 and gap_u <= 1e-12
    moved = np.abs(res.positions[-1] - res.positions[0]).max()
    assert moved > 0.5  # a run that goes somewhere


def test_lag_vehicle_is_another_trajectory():
    ex = example()
    sc = fmpc.load_scenario(SCENARIOS / "gazebo_column.yaml").with_overrides({"duration": 8})
    lag, _ = ex.fly(sc, ex.FirstOrderLag(sc.positions, 0.3))
    kin, _ = ex.fly(sc)
    assert np.abs(lag - kin).max() > 0.05
    # the lag vehicle: exact discretisation of v' = (u - v) / tau (a closed form, one step from rest)
    v = ex.FirstOrderLag(np.zeros((1, 3)), 0.3)
    v.advance(np.array([[1.0, 0, 0]]), 0.1)
    a = np.exp(-0.1 / 0.3)
    np.testing.assert_allclose(v.v[0, 0], 1 - a, rtol=1e-15)
    np.testing.assert_allclose(v.x[0, 0], 0.1 - 0.3 * (1 - a), rtol=1e-15)
    # and it still reaches the formation without collisions at the safety distance
    z = lag[-1] - sc.displacements
    assert np.linalg.norm(z[:, None] - z[None], axis=-1).max() < 0.1


def test_own_loop_refuses_what_it_does_not_reproduce():
    sc = fmpc.load_scenario(SCENARIOS / "gazebo_column.yaml")
    for overrides in ({"network.drop": 0.3}, {"network.delay": 0.2}, {"controller.second_pass": True}):
        with pytest.raises(ValueError):
            example().fly(sc.with_overrides(overrides), steps=1)
