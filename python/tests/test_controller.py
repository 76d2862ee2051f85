"""fmpc.Controller, Formation, AgentMessage, StepOutput: the step's inputs and outputs, errors at
the boundary, the GIL released in step, no reference leaks, no heap allocation per step."""

import gc
import io
import math
import os
import sys
import threading
import time
from contextlib import redirect_stdout

import numpy as np
import pytest

import fmpc
from conftest import SCENARIOS, run_python

COLUMN = SCENARIOS / "gazebo_column.yaml"


@pytest.fixture(scope="module")
def sc():
    return fmpc.load_scenario(COLUMN)


def first_step(sc, i=0):
    """Quadcopter i's controller after step 0 of the column scenario (messages without plans)."""
    ctrl = fmpc.Controller(sc.controller, sc.formation(i))
    x = sc.positions
    msgs = [fmpc.AgentMessage(j, 0.0, x[j]) for j in sc.neighbours(i)]
    out = ctrl.step(time=0.0, position=x[i], messages=msgs, sensed=[(j, x[j]) for j in sc.neighbours(i)],
                    obstacles=sc.obstacles)
    return ctrl, out


def test_step_outputs(sc):
    ctrl, out = first_step(sc)
    assert isinstance(out, fmpc.StepOutput)
    assert out.command.shape == (3,) and np.isfinite(out.command).all() and np.abs(out.command).max() <= 5.0
    assert out.plan.shape == (10, 3) and out.predicted.shape == (15, 3)
    assert out.status in ("optimal", "relaxed", "fallback") and out.solve_us > 0.0
    assert out.iterations >= 0 and out.constraints > 0 and out.valid
    np.testing.assert_array_equal(out.plan[0], out.command)  # u(k) is the plan's first input (robust)
    # predicted positions integrate the plan: x(k+s+1) = x(k+s) + T u(k+s) (Eq. 6); robust plans end
    # at rest after Hu (docs/controller.md)
    u = np.vstack([out.plan, np.zeros((5, 3))])
    np.testing.assert_allclose(out.predicted, sc.positions[0] + 0.1 * np.cumsum(u, axis=0), atol=1e-12)
    for a in (out.command, out.plan, out.predicted):
        assert not a.flags.writeable
    assert ctrl.steps == 1 and ctrl.id == 0 and ctrl.period == 0.1
    assert ctrl.prediction_horizon == 15 and ctrl.control_horizon == 10
    assert "fmpc.StepOutput" in repr(out)


def test_views_until_the_next_step(sc):
    ctrl, out = first_step(sc)
    command, plan = out.command, np.array(out.plan)
    ctrl.step(time=0.1, position=sc.positions[0])
    assert not out.valid
    with pytest.raises(RuntimeError, match="keep a copy"):
        out.plan
    with pytest.raises(RuntimeError, match="keep a copy"):
        out.predicted
    np.testing.assert_array_equal(out.command, command)  # the command is the output's own
    assert plan.shape == (10, 3)


def test_message(sc):
    ctrl, out = first_step(sc, 1)
    m = ctrl.message(time=0.1, position=[1, 2, 3])
    assert isinstance(m, fmpc.AgentMessage)
    assert m.id == 1 and m.stamp == 0.1 and m.plan_stamp == 0.0 and m.position.tolist() == [1, 2, 3]
    np.testing.assert_array_equal(m.plan, out.plan)
    assert "AgentMessage(id=1" in repr(m)
    dec = fmpc.Controller(sc.with_overrides({"controller.architecture": "decentralized"}).controller, sc.formation(1))
    assert dec.message(time=0.0, position=[0, 0, 0]).plan.shape == (0, 3)  # no plans shared
    a = fmpc.AgentMessage(id=3, stamp=1.0, position=np.array([1.0, 2, 3]), plan=[[1, 0, 0]] * 4)
    assert a.plan_stamp == 1.0 and a.plan.shape == (4, 3) and not a.position.flags.writeable


def test_settings(sc):
    s = sc.controller
    assert fmpc.Controller(sc, sc.formation(0)).settings == s
    assert fmpc.Controller(s, sc.formation(0)).settings == s
    c = fmpc.Controller({"collision.margin": 0.1, "prediction_horizon": 8, "control_horizon": 4, "dt": 0.05},
                        fmpc.Formation(0, [0, 0, 0]))
    assert c.settings["collision"]["margin"] == 0.1 and c.period == 0.05 and c.prediction_horizon == 8
    nested = fmpc.Controller({"collision": {"margin": 0.1}, "prediction_horizon": 8, "control_horizon": 4, "dt": 0.05},
                             fmpc.Formation(0, [0, 0, 0]))
    assert nested.settings == c.settings
    d = fmpc.Controller(None, fmpc.Formation(0, [0, 0, 0])).settings
    assert d["formulation"] == "robust"  # the defaults a file gets
    assert d == fmpc.parse_scenario("dt: 0.1\nduration: 1\ngraph: complete\nagents: [{position: [0, 0, 1], displacement: [0, 0, 0]}]\n").controller
    f = fmpc.Controller(s, sc.formation(2)).formation
    assert f.id == 2 and f.neighbours == [0, 1, 3]


@pytest.mark.parametrize(
    "settings, message",
    [
        ({"collision.margin": -1}, "settings: controller.collision.margin: "),
        ({"prediction_horizon": 0}, "settings: controller.prediction_horizon: "),
        ({"nope": 1}, "settings: controller: unknown key 'nope'"),
        ({"dt": 0}, "settings: dt: "),
        ({"control_horizon": 20, "prediction_horizon": 10}, "settings: "),
        ({"noise": {"position_stddev": 1}}, "settings: controller: unknown key 'noise'"),
    ],
)
def test_settings_errors(settings, message):
    with pytest.raises(fmpc.ScenarioError) as e:
        fmpc.Controller(settings, fmpc.Formation(0, [0, 0, 0]))
    assert str(e.value).startswith(message), str(e.value)


def test_formation_errors():
    f = fmpc.Formation(id=1, displacement=[0, 0, 0], neighbours=[0, 2], displacements={0: [1, 0, 0], 2: (0, 1, 0)})
    assert f.neighbours == [0, 2] and f.displacements[2].tolist() == [0, 1, 0] and f.reference.shape == (0, 3)
    for kwargs, message in [
        (dict(id=-1, displacement=[0, 0, 0]), "id"),
        (dict(id=0, displacement=[0, 0]), r"displacement: expected \[x, y, z\]"),
        (dict(id=0, displacement=[0, 0, math.inf]), r"displacement\[2\]: inf is not finite"),
        (dict(id=0, displacement=[0, 0, 0], neighbours=[1]), "no displacement of neighbour 1"),
        (dict(id=0, displacement=[0, 0, 0], neighbours=[1], displacements={1: [0, 0, 0], 2: [0, 0, 0]}), "2 is not in neighbours"),
        (dict(id=0, displacement=[0, 0, 0], neighbours="12"), "neighbours"),
    ]:
        with pytest.raises(ValueError, match=message):
            fmpc.Formation(**kwargs)
    with pytest.raises(ValueError, match="plan: 51 rows, at most 50"):
        fmpc.AgentMessage(0, 0.0, [0, 0, 0], plan=[[0, 0, 0]] * 51)
    with pytest.raises(ValueError, match="stamp: nan is not finite"):
        fmpc.AgentMessage(0, float("nan"), [0, 0, 0])


def test_step_errors(sc):
    ctrl = fmpc.Controller(sc.controller, sc.formation(0))
    x = [0.0, 0.0, 1.0]
    cases = [
        (dict(time=0.0), TypeError, "time and position are required"),
        (dict(time=0.0, position=[0, 0]), ValueError, r"position: expected \[x, y, z\] \(3 numbers\), got a list of 2"),
        (dict(time=0.0, position=np.zeros((3, 1))), ValueError, r"got an array of shape \(3, 1\)"),
        (dict(time=0.0, position=[0, float("nan"), 0]), ValueError, r"position\[1\]: nan is not finite"),
        (dict(time=0.0, position=np.array([0, 0, np.inf])), ValueError, r"position\[2\]: inf is not finite"),
        (dict(time=float("nan"), position=x), ValueError, "time: nan is not finite"),
        (dict(time="0", position=x), ValueError, "time: expected a number"),
        (dict(time=0.0, position="abc"), ValueError, "position: expected"),
        (dict(time=0.0, position=x, messages=[1]), ValueError, r"messages\[0\]: expected an fmpc.AgentMessage"),
        (dict(time=0.0, position=x, messages=5), ValueError, "messages: expected a list"),
        (dict(time=0.0, position=x, sensed=[(1, [0, 0])]), ValueError, r"sensed\[0\] position: expected"),
        (dict(time=0.0, position=x, sensed=[(-1, [0, 0, 0])]), ValueError, r"sensed\[0\]: the id must be"),
        (dict(time=0.0, position=x, sensed=[[0, 0, 0]]), ValueError, r"sensed\[0\]: expected \(id, \[x, y, z\]\)"),
        (dict(time=0.0, position=x, obstacles=[1]), ValueError, r"obstacles\[0\]: expected an fmpc.Obstacle"),
        (dict(time=0.0, position=x, wind=1), TypeError, "unexpected keyword argument 'wind'"),
    ]
    for kwargs, kind, message in cases:
        with pytest.raises(kind, match=message):
            ctrl.step(**kwargs)
    with pytest.raises(TypeError, match="given twice"):
        ctrl.step(0.0, x, time=0.0)
    with pytest.raises(TypeError, match="at most 5"):
        ctrl.step(0.0, x, [], [], (), 1)
    assert ctrl.steps == 0  # nothing stepped on bad input
    out = ctrl.step(0.0, x, (), (), ())  # positional, tuples, numpy positions all work
    assert np.isfinite(out.command).all()
    with pytest.raises(ValueError, match="position"):
        ctrl.message(time=0.0, position=[0, 0])
    with pytest.raises(TypeError):
        fmpc.Controller(sc.controller, "formation")


def test_help_says_the_units():
    text = io.StringIO()
    with redirect_stdout(text):
        help(fmpc.Controller)
    h = text.getvalue()
    for unit in ("[s]", "[m]", "[m/s]", "[us]"):
        assert unit in h, unit
    assert "step(time, position, messages=(), sensed=(), obstacles=())" in h
    for name in ("Controller", "Formation", "AgentMessage", "StepOutput", "Scenario", "Simulator", "Result", "Obstacle",
                 "AgentSpec", "load_scenario", "parse_scenario", "run"):
        assert getattr(fmpc, name).__doc__, name
        assert getattr(fmpc, name).__module__ == "fmpc", name


def lone_controller(hp=5, hu=3):
    return fmpc.Controller({"prediction_horizon": hp, "control_horizon": hu}, fmpc.Formation(0, [0, 0, 0]))


def test_no_reference_leak_over_100000_steps(sc):
    ctrl = lone_controller()
    x = np.array([0.0, 0.0, 1.0])
    obstacles = (fmpc.Obstacle.sphere([2, 0, 1], 0.5),)
    msg = fmpc.AgentMessage(1, 0.0, [1, 0, 1], plan=[[0, 0, 0]] * 3)
    sensed = [(1, [1.0, 0.0, 1.0])]
    watched = (ctrl, x, obstacles, msg, sensed, sensed[0], obstacles[0])

    def steps(n):
        for k in range(n):
            # at a fixed time: the message stays fresh (a step's cost grows with its messages' age)
            out = ctrl.step(time=0.0, position=x, messages=[msg], sensed=sensed, obstacles=obstacles)
            out.command, out.plan, out.predicted, out.status

    steps(1000)
    gc.collect()
    refs = [sys.getrefcount(o) for o in watched]
    blocks = sys.getallocatedblocks()
    steps(100_000)
    gc.collect()
    assert [sys.getrefcount(o) for o in watched] == refs
    assert sys.getallocatedblocks() - blocks < 100  # a leaked StepOutput or view per step would be 1e5


def test_step_allocates_nothing():
    # The C allocator counted in a fresh interpreter (LD_PRELOAD): steps after warm-up, their
    # outputs and views read, make no malloc of any kind.
    preload = os.environ.get("FMPC_HEAP_PRELOAD")
    if not preload:
        pytest.skip("FMPC_HEAP_PRELOAD is not set: run through ctest")
    code = f"""
import ctypes, numpy as np, fmpc
count = ctypes.CDLL({preload!r}).fmpc_heap_allocations
sc = fmpc.load_scenario({str(COLUMN)!r})
ctrl = fmpc.Controller(sc.controller, sc.formation(0))
x = sc.positions
msgs = [fmpc.AgentMessage(j, 0.0, x[j], plan=[[0.1, 0, 0]] * 10) for j in (1, 2, 3)]
sensed = [(j, x[j]) for j in (1, 2, 3)]
pos = [x[0, 0], x[0, 1], x[0, 2]]
obstacles = sc.obstacles
def steps(n):
    for k in range(n):
        out = ctrl.step(time=0.1 * k, position=pos, messages=msgs, sensed=sensed, obstacles=obstacles)
        out.command[0], out.plan[0, 0], out.predicted[0, 0], out.status
steps(200)
before = count()
steps(2000)
print(count() - before)
"""
    p = run_python(code, env={"LD_PRELOAD": preload})
    # 0 per step; the interpreter itself may grow a pool once in a while (seen: 1 in 1000 steps)
    assert int(p.stdout.strip()) <= 5, p.stdout


def test_step_releases_the_gil():
    # Two threads stepping two controllers (a dense neighbourhood: ~1 ms per C++ step). The C++
    # step runs without the GIL, so (1) both threads are inside it at once: a count the module
    # keeps, never 2 if step held the GIL, whatever the load; (2) given two cores they step
    # faster together than one thread does. On a loaded machine the kernel may not give this
    # process a second core (CPU time / wall time of the two-thread round stays near 1, as with
    # a held GIL), so the speed check applies to the rounds that got more than 1.3 cores' worth.
    rng = np.random.default_rng(1)
    print("seed 1")

    def controller():
        return fmpc.Controller({"prediction_horizon": 30, "control_horizon": 20, "max_sensed": 20}, fmpc.Formation(0, [0, 0, 0]))

    a, b = controller(), controller()
    inputs = [[(j + 1, rng.uniform(-1.5, 1.5, 3) + [0, 0, 1]) for j in range(20)] for _ in range(8)]

    def work(ctrl, n):
        for k in range(n):
            ctrl.step(time=0.1 * k, position=[0.0, 0.0, 1.0], sensed=inputs[k % 8])

    def one_thread(n):
        t0 = time.perf_counter()
        work(a, n)
        work(b, n)
        return time.perf_counter() - t0

    def two_threads(n):
        t0, c0 = time.perf_counter(), time.process_time()
        ts = [threading.Thread(target=work, args=(c, n)) for c in (a, b)]
        for t in ts:
            t.start()
        for t in ts:
            t.join()
        wall = time.perf_counter() - t0
        return wall, (time.process_time() - c0) / wall

    work(a, 8)
    work(b, 8)
    fmpc._fmpc._most_concurrent_steps()
    work(a, 8)
    assert fmpc._fmpc._most_concurrent_steps() == 1
    rounds = []
    for _ in range(5):
        one = one_thread(40)
        two, cores = two_threads(40)
        rounds.append((one / two, cores))
    concurrent = fmpc._fmpc._most_concurrent_steps()
    print(f"two threads / one: (speedup, cores used) {[(round(s, 2), round(c, 2)) for s, c in rounds]}, "
          f"most steps at once {concurrent}, load {os.getloadavg()[0]:.1f}")
    assert concurrent == 2
    for speedup, cores in rounds:
        if cores > 1.3:
            assert speedup > 1.15, rounds
