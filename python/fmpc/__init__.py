"""formation-mpc in Python: distributed model-predictive formation control of quadcopter swarms.

The C++ controller, scenarios, simulator and experiments of formation-mpc (docs/python.md):

    import fmpc
    sc = fmpc.load_scenario("scenarios/swap2.yaml")     # fmpc.ScenarioError on bad input
    res = fmpc.run(sc)                                   # the same simulation as `fmpc run`
    res.positions                                        # numpy (steps, agents, 3) [m]
    ctrl = fmpc.Controller(sc.controller, sc.formation(0))
    out = ctrl.step(time=0.0, position=[0, 0, 1])        # out.command [m/s], out.plan, ...
    rows = fmpc.experiment.table1(runs=20, agents=[2, 3], formulation="robust", threads=2)

Units everywhere: metres, seconds, metres per second; solve times in microseconds.
"""

from ._fmpc import (  # noqa: F401
    AgentMessage,
    AgentSpec,
    Controller,
    Formation,
    Obstacle,
    Result,
    Scenario,
    ScenarioError,
    Simulator,
    StepOutput,
    __version__,
    load_scenario,
    parse_scenario,
    run,
)
from . import experiment  # noqa: F401

__all__ = [
    "AgentMessage",
    "AgentSpec",
    "Controller",
    "Formation",
    "Obstacle",
    "Result",
    "Scenario",
    "ScenarioError",
    "Simulator",
    "StepOutput",
    "experiment",
    "load_scenario",
    "parse_scenario",
    "run",
]

# The classes and functions are documented as fmpc.X (help(), repr, the stub), not fmpc._fmpc.X.
for _name in __all__:
    _obj = globals()[_name]
    if getattr(_obj, "__module__", None) == "fmpc._fmpc":
        try:
            _obj.__module__ = "fmpc"
        except (AttributeError, TypeError):
            pass
del _name, _obj
