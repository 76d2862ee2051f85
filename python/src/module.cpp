// The extension module fmpc._fmpc (the package fmpc, python/fmpc/, re-exports it).
#include "common.hpp"

PYBIND11_MODULE(_fmpc, m) {
  namespace fp = fmpc::python;
  m.doc() = "formation-mpc: distributed MPC formation control of quadcopter swarms (C++ core of the package fmpc).";
  const auto error = pybind11::register_exception<fmpc::sim::ScenarioError>(m, "ScenarioError", PyExc_ValueError);
  error.attr("__doc__") =
      "Invalid input: a scenario file, overrides or controller settings. The message reads \"file: key.path: problem\". "
      "A ValueError.";
  error.attr("__module__") = "fmpc";
  fp::bind_scenario(m);
  fp::bind_controller(m);
  fp::bind_run(m);
  fp::bind_experiment(m);
  m.attr("__version__") = FMPC_VERSION;
}
