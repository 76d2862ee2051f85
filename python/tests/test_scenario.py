"""fmpc.load_scenario, parse_scenario, Scenario (views, to_yaml, with_overrides, get, formation,
measurement_noise), Obstacle, AgentSpec, ScenarioError."""

import math

import numpy as np
import pytest

import fmpc
from conftest import SCENARIOS, run_cli

SWAP2 = SCENARIOS / "swap2.yaml"
COLUMN = SCENARIOS / "gazebo_column.yaml"


def test_load_views():
    sc = fmpc.load_scenario(COLUMN)
    assert sc.dt == 0.1 and sc.duration == 20.0 and sc.steps == 200 and sc.size == 4 and sc.seed == 1
    assert len(sc.agents) == 4 and all(isinstance(a, fmpc.AgentSpec) for a in sc.agents)
    np.testing.assert_array_equal(sc.agents[1].position, [1.5, -0.5, 1.5])
    np.testing.assert_array_equal(sc.agents[1].displacement, [-0.5, 1.5, 1.0])
    assert sc.agents[0].controlled
    np.testing.assert_array_equal(sc.positions[2], [1.5, 1.5, 1.0])
    np.testing.assert_array_equal(sc.displacements[3], [1.5, -0.5, 1.0])
    assert sc.adjacency.tolist() == [[0, 1, 1, 1], [1, 0, 1, 1], [1, 1, 0, 1], [1, 1, 1, 0]]
    assert sc.neighbours(0) == [1, 2, 3]
    assert sc.planar
    (ob,) = sc.obstacles
    assert ob.type == "cylinder" and ob.radius == 0.1 and list(ob.center[:2]) == [0.5, 0.5]
    assert sc.obstacles is sc.obstacles  # one tuple, read once by Controller.step
    assert sc.controller["prediction_horizon"] == 15 and sc.controller["collision"]["sensing_radius"] == 5.0
    assert sc.controller["dt"] == 0.1
    assert sc.get("noise.position_stddev") == 0.01
    assert sc.get("controller.collision") == sc.controller["collision"]
    with pytest.raises(ValueError, match="no scenario key 'nope'"):
        sc.get("nope")
    with pytest.raises(AttributeError):
        sc.dt = 0.2  # read-only
    assert "gazebo_column.yaml" in repr(sc) and "4 quadcopters" in repr(sc)


def test_parse_equals_load_and_to_yaml_equals_fmpc_run(tmp_path):
    text = SWAP2.read_text()
    a = fmpc.load_scenario(str(SWAP2))
    b = fmpc.parse_scenario(text, name="inline.yaml")
    assert b.source == "inline.yaml" and a.to_yaml() == b.to_yaml()
    # `fmpc run` writes the resolved scenario: to_yaml() is that text.
    run_cli("run", SWAP2, "--out", tmp_path / "run")
    assert (tmp_path / "run" / "scenario.yaml").read_text() == a.to_yaml()
    # and it reads back to the same scenario
    assert fmpc.parse_scenario(a.to_yaml()).to_yaml() == a.to_yaml()


@pytest.mark.parametrize(
    "text, message",
    [
        ("dt: 0.1\nduration: 1\n", "inline.yaml: agents: required key is missing"),
        ("dt: -1\nduration: 1\nagents: [{position: [0, 0, 1], displacement: [0, 0, 0]}]\n", "inline.yaml: dt: "),
        ("dt: 0.1\nduration: 1\nagents: [{position: [0, 0]}]\n", "inline.yaml: agents[0].position: "),
        ("dt: 0.1\nduration: 1\ngraph: complete\nagents: [{position: [0, 0, 1], displacement: [0, 0, 0]}]\ncontroller: {collision: {margin: x}}\n",
         "inline.yaml: controller.collision.margin: "),
        ("dt: 0.1\nduration: 1\nagents: [{position: [0, 0, 1], displacement: [0, 0, 0]}]\nbogus: 1\n", "inline.yaml: unknown key 'bogus'"),
        ("[1, 2", "inline.yaml: "),
    ],
)
def test_parse_errors(text, message):
    with pytest.raises(fmpc.ScenarioError) as e:
        fmpc.parse_scenario(text)
    assert str(e.value).startswith(message), str(e.value)
    assert isinstance(e.value, ValueError)


def test_load_errors(tmp_path):
    with pytest.raises(fmpc.ScenarioError, match="nothere.yaml"):
        fmpc.load_scenario(tmp_path / "nothere.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("dt: 0.1\nduration: 1\nagents: [{position: [0, 0, .nan]}]\n")
    with pytest.raises(fmpc.ScenarioError, match=r"bad.yaml: agents\[0\]\.position"):
        fmpc.load_scenario(bad)
    with pytest.raises(TypeError):
        fmpc.load_scenario(3)


def test_with_overrides_through_the_key_table():
    sc = fmpc.load_scenario(COLUMN)
    o = sc.with_overrides({"controller.collision.margin": 0.1, "seed": 3})
    assert o.get("controller.collision.margin") == 0.1 and o.seed == 3
    assert sc.get("controller.collision.margin") != 0.1 and sc.seed == 1  # the original is unchanged
    # nested dicts are the same keys
    n = sc.with_overrides({"controller": {"collision": {"margin": 0.1}}, "seed": 3})
    assert n.to_yaml() == o.to_yaml()
    # every other key is the file's
    a, b = sc.to_dict(), o.to_dict()
    assert b["seed"] == 3 and b["controller"]["collision"]["margin"] == 0.1
    b["seed"], b["controller"]["collision"]["margin"] = a["seed"], a["controller"]["collision"]["margin"]
    assert a == b
    # a list replaces the whole; numpy values are values
    two = sc.with_overrides({"agents": [{"position": np.array([0.0, 0, 1]), "displacement": [0, 0, 0]}, {"position": [2, 0, 1], "displacement": [1, 0, 0]}], "graph": "complete"})
    assert two.size == 2 and two.agents[1].position.tolist() == [2, 0, 1]
    assert sc.with_overrides({"obstacles": []}).obstacles == ()
    # formulation first, then its siblings (paper's defaults, then the given margin)
    p = sc.with_overrides({"controller.collision.margin": 0.2, "controller.formulation": "paper"})
    assert p.get("controller.formulation") == "paper" and p.get("controller.collision.margin") == 0.2
    # keys the table gained later flow through unchanged (issue 13's network)
    lossy = sc.with_overrides({"network": {"drop": 0.3, "delay": 0.2}, "network.seed": 4})
    assert lossy.get("network") == {"drop": 0.3, "delay": 0.2, "seed": 4}
    with pytest.raises(fmpc.ScenarioError, match=r"network.drop: "):
        sc.with_overrides({"network.drop": 1.5})
    # every key of to_dict() goes back in unchanged
    assert sc.with_overrides(sc.to_dict()).to_yaml() == sc.to_yaml()


@pytest.mark.parametrize(
    "overrides, message",
    [
        ({"controller.collision.margin": -1}, "controller.collision.margin: "),
        ({"controller.collision.margin": "wide"}, "controller.collision.margin: "),
        ({"controller.nope": 1}, "controller: unknown key 'nope'"),
        ({"seed": 1.5}, "seed: "),
        ({"dt": float("nan")}, "dt: "),
        ({"controller.collision": 1}, "controller.collision: "),
        ({"controller.collision.margin": 0.1, "controller.collision": {"margin": 0.2}}, "controller.collision"),
        ({"agents..x": 1}, "agents..x: is not a key path"),
    ],
)
def test_with_overrides_errors(overrides, message):
    sc = fmpc.load_scenario(SWAP2)
    with pytest.raises(fmpc.ScenarioError) as e:
        sc.with_overrides(overrides)
    assert str(e.value).startswith(str(SWAP2) + " (overrides): "), str(e.value)
    assert message in str(e.value), str(e.value)


def test_with_overrides_bad_arguments():
    sc = fmpc.load_scenario(SWAP2)
    with pytest.raises(ValueError, match="expected a dict"):
        sc.with_overrides([("seed", 3)])
    with pytest.raises(ValueError, match="keys must be str"):
        sc.with_overrides({3: 1})
    with pytest.raises(ValueError, match="not a scenario value"):
        sc.with_overrides({"seed": object()})


def test_formation_and_noise():
    sc = fmpc.load_scenario(COLUMN)
    f = sc.formation(2)
    assert f.id == 2 and f.neighbours == [0, 1, 3]
    np.testing.assert_array_equal(f.displacement, sc.displacements[2])
    for j in f.neighbours:
        np.testing.assert_array_equal(f.displacements[j], sc.displacements[j])
    assert "Formation(id=2" in repr(f)
    with pytest.raises(ValueError, match="no quadcopter 4"):
        sc.formation(4)
    a = sc.measurement_noise(5, 0, 1)
    assert a.shape == (3,) and np.array_equal(a, sc.measurement_noise(5, 0, 1))  # a pure function
    assert not np.array_equal(a, sc.measurement_noise(5, 1, 0)) and not np.array_equal(a, sc.measurement_noise(6, 0, 1))
    # N(0, 0.01^2 I) per component: the sample standard deviation over many draws
    draws = np.array([sc.measurement_noise(k, 0, 1) for k in range(3000)])
    assert abs(draws.std() - 0.01) < 0.001 and abs(draws.mean()) < 0.001
    assert not sc.with_overrides({"noise.position_stddev": 0}).measurement_noise(5, 0, 1).any()
    with pytest.raises(ValueError):
        sc.measurement_noise(-1, 0, 1)


def test_obstacles():
    s = fmpc.Obstacle.sphere([0, 0, 1], 0.5)
    assert s.type == "sphere" and math.isclose(s.clearance([2, 0, 1], planar=False), 1.5)
    np.testing.assert_allclose(s.nearest_point([2, 0, 1], planar=False), [0.5, 0, 1])
    c = fmpc.Obstacle.cylinder([1, 1], 0.25)
    assert math.isclose(c.clearance([1, 3, 7]), 1.75)
    b = fmpc.Obstacle.box([0, 0, 0], [1, 1, 1])
    assert b.clearance([0.5, 0.5, 0.5], planar=False) == 0.0 and b.min.tolist() == [0, 0, 0]
    assert repr(b) == "Obstacle.box([0, 0, 0], [1, 1, 1])"
    with pytest.raises(ValueError, match="radius"):
        fmpc.Obstacle.sphere([0, 0, 0], -1)
    with pytest.raises(ValueError, match=r"center\[2\]: nan is not finite"):
        fmpc.Obstacle.sphere([0, 0, float("nan")], 1)
    with pytest.raises(ValueError, match="min"):
        fmpc.Obstacle.box([1, 0, 0], [0, 1, 1])
    with pytest.raises(ValueError, match=r"center: expected \[x, y\]"):
        fmpc.Obstacle.cylinder([1, 1, 1], 1)
