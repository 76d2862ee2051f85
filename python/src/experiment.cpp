// fmpc.experiment (python/fmpc/experiment.py) over sim/experiment.hpp: the paper's batches of runs
// on the C++ threads, their CSV handed back as text.
#include "common.hpp"

#include <fmpc/sim/experiment.hpp>
#include <fmpc/sim/paths.hpp>

#include <pybind11/stl.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace fmpc::python {

namespace {

namespace fs = std::filesystem;

py::tuple experiment(const std::string& name, int runs, const std::vector<int>& agents, const std::vector<std::string>& formulations,
                     int threads, py::object out) {
  if (name != "table1" && name != "horizon" && name != "reference")
    throw py::value_error("experiment: '" + name + "' is not one of table1, horizon, reference");
  if (runs < 0) throw py::value_error("runs: " + std::to_string(runs) + " must be at least 1");
  if (threads < 1 || threads > 1024) throw py::value_error("threads: " + std::to_string(threads) + " must be in [1, 1024]");
  sim::ExperimentOptions o;
  o.runs = runs;
  o.threads = threads;
  o.agents = agents;
  o.formulations = formulations;
  o.scenarios = sim::source_path("scenarios");
  std::string tmp;
  if (out.is_none()) {  // the CSV goes to a folder of its own, read back and removed
    tmp = (fs::temp_directory_path() / "fmpc-experiment-XXXXXX").string();
    if (mkdtemp(tmp.data()) == nullptr) throw std::runtime_error("cannot make a temporary folder " + tmp);
    o.out = tmp;
  } else {
    o.out = py::str(py::module_::import("os").attr("fspath")(out)).cast<std::string>();
  }
  std::string table, csv;
  try {
    py::gil_scoped_release free;
    table = name == "table1" ? sim::experiment_table1(o) : name == "horizon" ? sim::experiment_horizon(o) : sim::experiment_reference(o);
    std::ifstream f(o.out + "/" + name + ".csv", std::ios::binary);
    std::ostringstream text;
    text << f.rdbuf();
    csv = text.str();
  } catch (...) {
    if (!tmp.empty()) fs::remove_all(tmp);
    throw;
  }
  if (!tmp.empty()) fs::remove_all(tmp);
  return py::make_tuple(table, csv);
}

}  // namespace

void bind_experiment(py::module_& m) {
  m.def("_experiment", &experiment, py::arg("name"), py::arg("runs"), py::arg("agents"), py::arg("formulations"),
        py::arg("threads"), py::arg("out"),
        "Runs `fmpc experiment NAME` (GIL released, C++ threads); returns (text table, CSV text). Use fmpc.experiment.");
}

}  // namespace fmpc::python
