// fmpc.run, fmpc.Simulator, fmpc.Result: the simulation `fmpc run` flies (sim/simulator.hpp), with
// its outputs written by the same functions (sim/metrics.hpp write_run, predicted.hpp).
#include "common.hpp"

#include <fmpc/sim/metrics.hpp>
#include <fmpc/sim/paths.hpp>
#include <fmpc/sim/plant.hpp>
#include <fmpc/sim/predicted.hpp>
#include <fmpc/sim/simulator.hpp>

#include <pybind11/stl.h>

#include <cstdlib>
#include <filesystem>
#include <optional>

namespace fmpc::python {

namespace {

namespace fs = std::filesystem;
using Api = py::detail::npy_api;

//! One run: the scenario it flies, the simulator, and predicted.f32 written as it flies into a
//! folder of its own under the temporary directory (removed with the run), as `fmpc run` writes
//! it into its output folder; Result.write copies it.
struct RunState {
  std::shared_ptr<const sim::Scenario> sc;
  std::string tmpdir;                           //!< "" without predicted plans
  std::unique_ptr<sim::PredictedWriter> plans;  //!< predicted.f32 of this run
  std::unique_ptr<sim::Simulator> sim;
  std::optional<sim::Summary> summary;          //!< once finished

  ~RunState() {
    sim.reset();
    plans.reset();
    if (!tmpdir.empty()) {
      std::error_code ec;
      fs::remove_all(tmpdir, ec);
    }
  }
  std::string predicted_path() const { return tmpdir.empty() ? std::string() : tmpdir + "/predicted.f32"; }

  //! One step (GIL released by the caller); false once the run is over (then finished: the
  //! plans file complete and the summary computed).
  bool step() {
    if (summary) return false;
    const bool more = sim->step();
    if (plans) plans->record(sim->trajectory());
    if (!more) {
      if (plans) plans->finish();
      summary = sim::summarize(*sc, sim->trajectory());
    }
    return more;
  }
};

std::shared_ptr<RunState> start(const PyScenario& p, py::object seed, int threads, int log_every, bool predicted) {
  auto st = std::make_shared<RunState>();
  if (seed.is_none()) {
    st->sc = p.s;
  } else {
    if (!PyLong_Check(seed.ptr())) throw py::value_error("seed: expected an int >= 0 or None");
    const long long v = seed.cast<long long>();
    if (v < 0) throw py::value_error("seed: " + std::to_string(v) + " must not be negative");
    auto s = std::make_shared<sim::Scenario>(*p.s);
    s->seed = static_cast<std::uint64_t>(v);  // any seed is valid: the scenario stays checked
    st->sc = std::move(s);
  }
  if (threads < 1 || threads > 256) throw py::value_error("threads: " + std::to_string(threads) + " must be in [1, 256]");
  if (log_every < 1) throw py::value_error("log_every: " + std::to_string(log_every) + " must be at least 1");
  sim::SimulatorOptions opt;
  opt.check_scenario = false;  // load_scenario / with_overrides checked every value once
  opt.threads = threads;
  opt.record_every = log_every;
  if (predicted) {
    std::string tmpl = (fs::temp_directory_path() / "fmpc-run-XXXXXX").string();
    if (mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("cannot make a temporary folder " + tmpl);
    st->tmpdir = tmpl;
    st->plans = std::make_unique<sim::PredictedWriter>(st->predicted_path(), st->sc->size(), st->sc->controller.prediction_horizon,
                                                       st->sc->dt);
    opt.plan_sink = st->plans.get();
  }
  st->sim = std::make_unique<sim::Simulator>(*st->sc, opt);
  return st;
}

//! Steps to the end without the GIL, taking it back every 64 steps for Ctrl-C.
void run_to_end(RunState& st) {
  for (;;) {
    bool more = true;
    {
      py::gil_scoped_release free;
      for (int k = 0; k < 64 && more; ++k) more = st.step();
    }
    if (!more) return;
    if (PyErr_CheckSignals() != 0) throw py::error_already_set();
  }
}

py::object scenario_of(const RunState& st) {
  auto p = std::make_unique<PyScenario>();
  p->s = st.sc;
  return py::cast(std::move(p));
}

struct PySimulator {
  std::shared_ptr<RunState> st;
};
struct PyResult {
  std::shared_ptr<RunState> st;
  const sim::Trajectory& tr() const { return st->sim->trajectory(); }
  Py_intptr_t records() const { return tr().records(); }
  Py_intptr_t agents() const { return tr().agents; }
};

PyResult result_of(const std::shared_ptr<RunState>& st) {
  if (!st->summary) throw std::runtime_error("Simulator.result: the run is not over yet (step until step() returns False)");
  return PyResult{st};
}

py::object write(const PyResult& r, py::object out_dir, bool plot) {
  const std::string out = py::str(py::module_::import("os").attr("fspath")(out_dir)).cast<std::string>();
  const RunState& st = *r.st;
  sim::write_run(out, *st.sc, r.tr(), *st.summary);  // trajectory.csv, summary.json, scenario.yaml
  if (st.plans) {  // predicted.f32, through a temporary name as every output
    fs::copy_file(st.predicted_path(), out + "/predicted.f32.tmp", fs::copy_options::overwrite_existing);
    fs::rename(out + "/predicted.f32.tmp", out + "/predicted.f32");
  }
  st.sim->plant().write_outputs(out);  // rigid bodies: vehicles.csv
  if (plot) {  // the figures, by the script `fmpc run --plot` runs
    const py::module_ sys = py::module_::import("sys");
    const py::object done = py::module_::import("subprocess")
                                .attr("run")(py::make_tuple(sys.attr("executable"), sim::source_path("scripts/plot.py"), out));
    if (done.attr("returncode").cast<int>() != 0)
      throw std::runtime_error("Result.write: scripts/plot.py failed (exit " + py::str(done.attr("returncode")).cast<std::string>() + ")");
  }
  return py::str(out);
}

constexpr const char* kRunDoc = R"doc(
run(scenario, seed=None, threads=1, log_every=1, predicted=True) -> fmpc.Result

The same simulation as `fmpc run SCENARIO [--seed S] [--threads N] [--log-every K]`: one
controller per quadcopter, synchronous two-phase steps (docs/simulation.md), to the end of the
scenario. seed (an int >= 0) replaces the scenario's; threads are the simulator's C++ worker
threads. Releases the GIL while it flies (Ctrl-C is seen every 64 steps). predicted=False keeps no
predicted plans (Result.predicted is None and write() writes no predicted.f32).
)doc";

}  // namespace

void bind_run(py::module_& m) {
  py::class_<PyResult>(m, "Result", R"doc(
A finished run (fmpc.run, Simulator.run). Arrays are read-only views of the recorded trajectory,
one row per recorded step (every step, or every log_every-th and the last):
  t          (steps,) time t_k [s]
  step       (steps,) control step index k
  positions  (steps, agents, 3) x_i(k) [m], equal to trajectory.csv's x, y, z
  commands   (steps, agents, 3) u_i(k) [m/s], computed at step k
  status     (steps, agents) str: optimal | relaxed | fallback | uncontrolled
  solve_us   (steps, agents) float32, controller wall time [us] (0 if uncontrolled)
  summary    dict, equal to summary.json
  predicted  (steps, agents, Hp, 3) float32, the predicted positions [m] (predicted.f32), or None
write(out_dir, plot=False) writes what `fmpc run --out out_dir [--plot]` writes.
)doc")
      .def_property_readonly("t", [](py::object self) {
        const auto& r = self.cast<const PyResult&>();
        return view(r.tr().time.data(), {r.records()}, self);
      }, "(steps,) t_k [s].")
      .def_property_readonly("step", [](py::object self) {
        const auto& r = self.cast<const PyResult&>();
        return view(r.tr().step.data(), {r.records()}, self, Api::NPY_INT32_);
      }, "(steps,) control step index k.")
      .def_property_readonly("positions", [](py::object self) {
        const auto& r = self.cast<const PyResult&>();
        return view(r.tr().position.data(), {r.records(), r.agents(), 3}, self);
      }, "(steps, agents, 3) x_i(k) [m].")
      .def_property_readonly("commands", [](py::object self) {
        const auto& r = self.cast<const PyResult&>();
        return view(r.tr().command.data(), {r.records(), r.agents(), 3}, self);
      }, "(steps, agents, 3) u_i(k) [m/s].")
      .def_property_readonly("status", [](const PyResult& r) {
        return status_array(r.tr().status.data(), {r.records(), r.agents()});
      }, "(steps, agents) str: optimal | relaxed | fallback | uncontrolled (a copy).")
      .def_property_readonly("solve_us", [](py::object self) {
        const auto& r = self.cast<const PyResult&>();
        return view(r.tr().solve_us.data(), {r.records(), r.agents()}, self, Api::NPY_FLOAT_);
      }, "(steps, agents) float32 controller wall time [us].")
      .def_property_readonly("summary", [](const PyResult& r) {
        return py::module_::import("json").attr("loads")(sim::summary_json(*r.st->summary, *r.st->sc));
      }, "The run's metrics as a dict, equal to summary.json (docs/simulation.md).")
      .def_property_readonly("predicted", [](const PyResult& r) -> py::object {
        if (!r.st->plans) return py::none();
        const sim::PredictedPlans p = sim::read_predicted(r.st->predicted_path());
        py::array_t<float> a({static_cast<py::ssize_t>(p.records()), static_cast<py::ssize_t>(p.agents),
                              static_cast<py::ssize_t>(p.horizon), py::ssize_t{3}});
        std::copy(p.xyz.begin(), p.xyz.end(), a.mutable_data());
        return a;
      }, "(steps, agents, Hp, 3) float32 predicted positions x_i(k+1..k+Hp | k) [m] (a copy), or None.")
      .def_property_readonly("scenario", [](const PyResult& r) { return scenario_of(*r.st); },
                             "The scenario flown (with the run's seed).")
      .def("write", &write, py::arg("out_dir"), py::arg("plot") = false, R"doc(
Writes the run's files into out_dir (created if needed), as `fmpc run --out out_dir` does:
trajectory.csv, summary.json, scenario.yaml, predicted.f32 (unless predicted=False), the rigid
bodies' vehicles.csv (dynamics: mujoco); with plot=True also the figures (scripts/plot.py, as
--plot). Every file is written under a temporary name and renamed. Returns out_dir.
)doc")
      .def("__repr__", [](const PyResult& r) {
        const auto& s = *r.st->summary;
        return "<fmpc.Result '" + r.st->sc->name + "': " + (s.success ? "success" : "failure") + ", " +
               std::to_string(s.steps) + " steps, " + std::to_string(r.st->sc->size()) + " quadcopters>";
      });

  py::class_<PySimulator>(m, "Simulator", R"doc(
The simulation of fmpc.run, step by step.

sim = fmpc.Simulator(scenario, seed=None, threads=1, log_every=1, predicted=True)
while sim.step():       # False (without advancing) once the run is over
    sim.positions       # (agents, 3) [m], a read-only view valid until the next step
result = sim.result()   # the fmpc.Result of the finished run

Each step(): every quadcopter computes u(k) from x(k) and the plans of step k-1 (phase 1), the
step is recorded, then all move (phase 2). After it, positions and time are the new state
x(k+1), t_{k+1}, and commands, statuses and solve_us those of the step just taken (u(k)); the
last step() computes u(K) and returns False without moving. Units: [m], [m/s], [s].
)doc")
      .def(py::init([](const PyScenario& p, py::object seed, int threads, int log_every, bool predicted) {
             return PySimulator{start(p, seed, threads, log_every, predicted)};
           }),
           py::arg("scenario"), py::arg("seed") = py::none(), py::arg("threads") = 1, py::arg("log_every") = 1,
           py::arg("predicted") = true)
      .def(
          "step",
          [](PySimulator& s) {
            py::gil_scoped_release free;
            return s.st->step();
          },
          "One step (GIL released); False, without advancing, once the run is over.")
      .def(
          "run",
          [](PySimulator& s) {
            run_to_end(*s.st);
            return result_of(s.st);
          },
          "Steps to the end; returns the fmpc.Result.")
      .def("result", [](const PySimulator& s) { return result_of(s.st); }, "The fmpc.Result of the finished run.")
      .def_property_readonly("finished", [](const PySimulator& s) { return s.st->summary.has_value(); }, "True once the run is over.")
      .def_property_readonly("time", [](const PySimulator& s) { return s.st->sim->time(); }, "The time of positions [s].")
      .def_property_readonly("step_index", [](const PySimulator& s) { return s.st->sim->step_index(); }, "k of positions.")
      .def_property_readonly("positions", [](py::object self) {
        const auto x = self.cast<const PySimulator&>().st->sim->positions();
        return view3(x.data(), x.size(), self);
      }, "(agents, 3) the positions now [m], read-only, valid until the next step.")
      .def_property_readonly("commands", [](py::object self) {
        const auto u = self.cast<const PySimulator&>().st->sim->commands();
        return view3(u.data(), u.size(), self);
      }, "(agents, 3) u(k) [m/s] of the last step, read-only, valid until the next step.")
      .def_property_readonly("statuses", [](const PySimulator& s) {
        const auto st = s.st->sim->statuses();
        return status_array(st.data(), {static_cast<Py_intptr_t>(st.size())});
      }, "(agents,) str statuses of the last step (a copy).")
      .def_property_readonly("solve_us", [](py::object self) {
        const auto us = self.cast<const PySimulator&>().st->sim->solve_us();
        return view(us.data(), {static_cast<Py_intptr_t>(us.size())}, self, Api::NPY_FLOAT_);
      }, "(agents,) float32 controller wall time of the last step [us], read-only.")
      .def_property_readonly("scenario", [](const PySimulator& s) { return scenario_of(*s.st); }, "The scenario flown.");

  m.def(
      "run",
      [](const PyScenario& p, py::object seed, int threads, int log_every, bool predicted) {
        auto st = start(p, seed, threads, log_every, predicted);
        run_to_end(*st);
        return result_of(st);
      },
      py::arg("scenario"), py::arg("seed") = py::none(), py::arg("threads") = 1, py::arg("log_every") = 1,
      py::arg("predicted") = true, kRunDoc);
}

}  // namespace fmpc::python
