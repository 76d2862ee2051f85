// fmpc.Controller, fmpc.Formation, fmpc.AgentMessage, fmpc.StepOutput: one quadcopter's MPC
// (mpc/controller.hpp) for a loop of the caller's own.
//
// Controller.step is a plain CPython method (METH_FASTCALL), not a pybind11 one: pybind11's
// dispatcher allocates its argument vectors on every call. It reads its arguments into buffers
// sized at construction, releases the GIL for the C++ step and returns an fmpc.StepOutput, a
// small object of its own type (no C++ heap, pymalloc) whose plan and predicted are read-only
// numpy views of the controller's buffers, valid until its next step.
#include "common.hpp"

#include <fmpc/mpc/controller.hpp>
#include <fmpc/sim/scenario_keys.hpp>

#include <pybind11/stl.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>

namespace fmpc::python {

namespace {

std::string num(double v) { return fields::number_text(v); }

//! The C++ side of an fmpc.Controller: the controller and its input buffers.
struct PyController {
  std::unique_ptr<Controller> c;
  std::vector<AgentMessage> inbox;   //!< messages of the step being read (capacity: the largest seen)
  std::vector<SensedAgent> sensed;   //!< sensed quadcopters
  std::vector<Obstacle> obstacles;   //!< obstacles
  size_t n_obstacles = 0;
  PyObject* obstacles_seen = nullptr;  //!< the tuple obstacles were read from (owned): not read again
  std::span<const Eigen::Vector3d> plan, predicted;  //!< of the last step
  std::uint64_t steps = 0;           //!< steps taken (a StepOutput's views are valid while equal)
  std::atomic<bool> busy{false};     //!< step or message running (the GIL is released in step)

  ~PyController() { Py_XDECREF(obstacles_seen); }  // pybind11 deallocates with the GIL held
};

//! Holds the controller's busy flag for one call; false (with a Python error) if another thread has it.
class Busy {
 public:
  explicit Busy(PyController& c) : c_(c), ok_(!c.busy.exchange(true)) {
    if (!ok_) PyErr_SetString(PyExc_RuntimeError, "Controller: step() or message() is running on this controller in another thread");
  }
  ~Busy() {
    if (ok_) c_.busy.store(false);
  }
  bool ok() const { return ok_; }

 private:
  PyController& c_;
  bool ok_;
};

PyTypeObject* g_message_type = nullptr;   //!< fmpc.AgentMessage
PyTypeObject* g_obstacle_type = nullptr;  //!< fmpc.Obstacle
PyTypeObject* g_output_type = nullptr;    //!< fmpc.StepOutput
PyObject* g_status[3] = {};               //!< "optimal", "relaxed", "fallback" (interned)
PyObject* g_kw[5] = {};                   //!< "time", "position", "messages", "sensed", "obstacles" (interned)
//! C++ steps running now (GIL released), and the most seen at once since the last query: the GIL
//! test's evidence that two threads were inside Controller.step together.
std::atomic<int> g_in_step{0}, g_most_in_step{0};

//! The C++ object of a pybind11 instance of a type we bound (null if not initialised).
template <class T>
T* cpp_of(PyObject* o) {
  auto* inst = reinterpret_cast<py::detail::instance*>(o);
  auto vh = inst->get_value_and_holder(nullptr, false);
  if (!vh || !vh.holder_constructed()) return nullptr;
  return static_cast<T*>(vh.value_ptr());
}

// ---- fmpc.StepOutput ----------------------------------------------------------------------------

struct StepOutputObject {
  PyObject_HEAD
  double command[3];           //!< u_i(k) [m/s]
  double solve_us;             //!< [us]
  int status;                  //!< StepStatus
  int iterations, constraints;
  PyObject* owner;             //!< the fmpc.Controller (its buffers hold plan and predicted)
  PyController* ctrl;
  std::uint64_t step;          //!< ctrl->steps when made
};

StepOutputObject* as_output(PyObject* o) { return reinterpret_cast<StepOutputObject*>(o); }

void output_dealloc(PyObject* self) {
  PyTypeObject* tp = Py_TYPE(self);
  Py_XDECREF(as_output(self)->owner);
  tp->tp_free(self);
  Py_DECREF(tp);
}

PyObject* output_command(PyObject* self, void*) {
  // A new view each time (not cached: a cached view would hold its base, this output, in a cycle).
  const Py_intptr_t dims[1] = {3};
  return raw_view(as_output(self)->command, 1, dims, self);
}

PyObject* stale(const char* what) {
  PyErr_Format(PyExc_RuntimeError,
               "StepOutput.%s: the controller has stepped since this output; its %s is gone (keep a copy, "
               "numpy.array(out.%s), before the next step)",
               what, what, what);
  return nullptr;
}

PyObject* output_plan(PyObject* self, void*) {
  StepOutputObject* o = as_output(self);
  if (o->step != o->ctrl->steps) return stale("plan");
  const Py_intptr_t dims[2] = {static_cast<Py_intptr_t>(o->ctrl->plan.size()), 3};
  return raw_view(o->ctrl->plan.data(), 2, dims, o->owner);
}

PyObject* output_predicted(PyObject* self, void*) {
  StepOutputObject* o = as_output(self);
  if (o->step != o->ctrl->steps) return stale("predicted");
  const Py_intptr_t dims[2] = {static_cast<Py_intptr_t>(o->ctrl->predicted.size()), 3};
  return raw_view(o->ctrl->predicted.data(), 2, dims, o->owner);
}

PyObject* output_status(PyObject* self, void*) {
  PyObject* s = g_status[as_output(self)->status];
  Py_INCREF(s);
  return s;
}
PyObject* output_solve_us(PyObject* self, void*) { return PyFloat_FromDouble(as_output(self)->solve_us); }
PyObject* output_iterations(PyObject* self, void*) { return PyLong_FromLong(as_output(self)->iterations); }
PyObject* output_constraints(PyObject* self, void*) { return PyLong_FromLong(as_output(self)->constraints); }
PyObject* output_valid(PyObject* self, void*) { return PyBool_FromLong(as_output(self)->step == as_output(self)->ctrl->steps); }

PyObject* output_repr(PyObject* self) {
  const StepOutputObject* o = as_output(self);
  return PyUnicode_FromFormat("<fmpc.StepOutput %U, command [%S, %S, %S] m/s, %S us>", g_status[o->status],
                              py::float_(o->command[0]).ptr(), py::float_(o->command[1]).ptr(), py::float_(o->command[2]).ptr(),
                              py::float_(o->solve_us).ptr());
}

PyGetSetDef g_output_getset[] = {
    {"command", output_command, nullptr, "u_i(k), the velocity command [m/s], (3,) (read-only; stays valid).", nullptr},
    {"plan", output_plan, nullptr,
     "U_i*, the planned velocities [m/s], (Hu, 3): a read-only view of the controller's buffer, valid until its next step.",
     nullptr},
    {"predicted", output_predicted, nullptr,
     "x_i(k+1..k+Hp | k), the predicted positions [m], (Hp, 3): a read-only view, valid until the next step.", nullptr},
    {"status", output_status, nullptr, "'optimal', 'relaxed' (soft slacks were needed) or 'fallback' (a safe braking command).",
     nullptr},
    {"solve_us", output_solve_us, nullptr, "Wall time of the C++ step (build + solve) [us].", nullptr},
    {"iterations", output_iterations, nullptr, "Active-set changes of the QP solver.", nullptr},
    {"constraints", output_constraints, nullptr, "Rows handed to the solver.", nullptr},
    {"valid", output_valid, nullptr, "True until the controller steps again (plan and predicted are readable).", nullptr},
    {nullptr, nullptr, nullptr, nullptr, nullptr},
};

void make_output_type(py::module_& m) {
  static PyType_Slot slots[] = {
      {Py_tp_dealloc, reinterpret_cast<void*>(&output_dealloc)},
      {Py_tp_getset, g_output_getset},
      {Py_tp_repr, reinterpret_cast<void*>(&output_repr)},
      {Py_tp_doc, const_cast<char*>("The result of Controller.step(): command [m/s] (3,), plan [m/s] (Hu, 3), predicted [m] "
                                    "(Hp, 3), status, solve_us [us], iterations, constraints.")},
      {0, nullptr},
  };
  static PyType_Spec spec = {"fmpc.StepOutput", sizeof(StepOutputObject), 0,
                             Py_TPFLAGS_DEFAULT | Py_TPFLAGS_DISALLOW_INSTANTIATION, slots};
  PyObject* t = PyType_FromSpec(&spec);
  if (t == nullptr) throw py::error_already_set();
  g_output_type = reinterpret_cast<PyTypeObject*>(t);
  m.add_object("StepOutput", t);
}

// ---- Controller.step ----------------------------------------------------------------------------

bool read_messages(PyController& pc, PyObject* seq, size_t& count) {
  count = 0;
  if (seq == nullptr || seq == Py_None) return true;
  if (!PyList_Check(seq) && !PyTuple_Check(seq)) {
    PyErr_Format(PyExc_ValueError, "messages: expected a list of fmpc.AgentMessage, got %s", Py_TYPE(seq)->tp_name);
    return false;
  }
  const bool list = PyList_Check(seq);
  const Py_ssize_t n = list ? PyList_GET_SIZE(seq) : PyTuple_GET_SIZE(seq);
  if (static_cast<size_t>(n) > pc.inbox.size()) pc.inbox.resize(static_cast<size_t>(n));  // once per new maximum
  for (Py_ssize_t k = 0; k < n; ++k) {
    PyObject* item = list ? PyList_GET_ITEM(seq, k) : PyTuple_GET_ITEM(seq, k);
    const AgentMessage* msg = PyObject_TypeCheck(item, g_message_type) ? cpp_of<AgentMessage>(item) : nullptr;
    if (msg == nullptr) {
      PyErr_Format(PyExc_ValueError, "messages[%zd]: expected an fmpc.AgentMessage, got %s", k, Py_TYPE(item)->tp_name);
      return false;
    }
    AgentMessage& dst = pc.inbox[static_cast<size_t>(k)];  // the header and the valid plan entries only
    dst.id = msg->id;
    dst.stamp = msg->stamp;
    dst.position = msg->position;
    dst.plan_stamp = msg->plan_stamp;
    dst.plan_length = msg->plan_length;
    std::copy_n(msg->plan.begin(), msg->plan_length, dst.plan.begin());
  }
  count = static_cast<size_t>(n);
  return true;
}

bool read_sensed(PyController& pc, PyObject* seq, size_t& count) {
  count = 0;
  if (seq == nullptr || seq == Py_None) return true;
  if (!PyList_Check(seq) && !PyTuple_Check(seq)) {
    PyErr_Format(PyExc_ValueError, "sensed: expected a list of (id, [x, y, z]), got %s", Py_TYPE(seq)->tp_name);
    return false;
  }
  const bool list = PyList_Check(seq);
  const Py_ssize_t n = list ? PyList_GET_SIZE(seq) : PyTuple_GET_SIZE(seq);
  if (static_cast<size_t>(n) > pc.sensed.size()) pc.sensed.resize(static_cast<size_t>(n));
  char what[64];
  for (Py_ssize_t k = 0; k < n; ++k) {
    PyObject* item = list ? PyList_GET_ITEM(seq, k) : PyTuple_GET_ITEM(seq, k);
    const bool pair = (PyTuple_Check(item) && PyTuple_GET_SIZE(item) == 2) || (PyList_Check(item) && PyList_GET_SIZE(item) == 2);
    if (!pair) {
      PyErr_Format(PyExc_ValueError, "sensed[%zd]: expected (id, [x, y, z]), got %s", k, Py_TYPE(item)->tp_name);
      return false;
    }
    PyObject* id = PyTuple_Check(item) ? PyTuple_GET_ITEM(item, 0) : PyList_GET_ITEM(item, 0);
    PyObject* pos = PyTuple_Check(item) ? PyTuple_GET_ITEM(item, 1) : PyList_GET_ITEM(item, 1);
    const long v = PyLong_Check(id) ? PyLong_AsLong(id) : -1;
    if (v < 0 || v > std::numeric_limits<std::int32_t>::max()) {
      if (PyErr_Occurred()) PyErr_Clear();
      PyErr_Format(PyExc_ValueError, "sensed[%zd]: the id must be an int in [0, 2^31), got %R", k, id);
      return false;
    }
    SensedAgent& dst = pc.sensed[static_cast<size_t>(k)];
    dst.id = static_cast<std::int32_t>(v);
    if (!read_vec3(pos, "sensed position", dst.position)) {  // again, to name the item (errors only)
      PyErr_Clear();
      std::snprintf(what, sizeof what, "sensed[%zd] position", k);
      read_vec3(pos, what, dst.position);
      return false;
    }
  }
  count = static_cast<size_t>(n);
  return true;
}

bool read_obstacles(PyController& pc, PyObject* seq) {
  if (seq == nullptr || seq == Py_None) {
    pc.n_obstacles = 0;
    return true;
  }
  if (seq == pc.obstacles_seen) return true;  // the same tuple (sc.obstacles): immutable, already read
  if (!PyList_Check(seq) && !PyTuple_Check(seq)) {
    PyErr_Format(PyExc_ValueError, "obstacles: expected a list of fmpc.Obstacle, got %s", Py_TYPE(seq)->tp_name);
    return false;
  }
  const bool list = PyList_Check(seq);
  const Py_ssize_t n = list ? PyList_GET_SIZE(seq) : PyTuple_GET_SIZE(seq);
  if (static_cast<size_t>(n) > pc.obstacles.size()) pc.obstacles.resize(static_cast<size_t>(n));
  for (Py_ssize_t k = 0; k < n; ++k) {
    PyObject* item = list ? PyList_GET_ITEM(seq, k) : PyTuple_GET_ITEM(seq, k);
    const Obstacle* o = PyObject_TypeCheck(item, g_obstacle_type) ? cpp_of<Obstacle>(item) : nullptr;
    if (o == nullptr) {
      PyErr_Format(PyExc_ValueError, "obstacles[%zd]: expected an fmpc.Obstacle, got %s", k, Py_TYPE(item)->tp_name);
      return false;
    }
    pc.obstacles[static_cast<size_t>(k)] = *o;
  }
  pc.n_obstacles = static_cast<size_t>(n);
  Py_XDECREF(pc.obstacles_seen);
  pc.obstacles_seen = nullptr;
  if (!list) {  // a tuple of immutable obstacles cannot change: remember it
    Py_INCREF(seq);
    pc.obstacles_seen = seq;
  }
  return true;
}

//! step(time, position, messages=(), sensed=(), obstacles=()); cpp_ns (if not null) receives the
//! wall time of the C++ step alone [ns] (the overhead benchmark).
PyObject* step_impl(PyObject* self, PyObject* const* args, Py_ssize_t nargs, PyObject* kwnames, std::int64_t* cpp_ns) {
  PyController* pc = cpp_of<PyController>(self);
  if (pc == nullptr || !pc->c) {
    PyErr_SetString(PyExc_RuntimeError, "Controller.step: the controller is not initialised");
    return nullptr;
  }
  PyObject* a[5] = {nullptr, nullptr, nullptr, nullptr, nullptr};
  if (nargs > 5) {
    PyErr_Format(PyExc_TypeError, "Controller.step: at most 5 arguments, got %zd", nargs);
    return nullptr;
  }
  for (Py_ssize_t i = 0; i < nargs; ++i) a[i] = args[i];
  const Py_ssize_t nkw = kwnames == nullptr ? 0 : PyTuple_GET_SIZE(kwnames);
  for (Py_ssize_t k = 0; k < nkw; ++k) {
    PyObject* name = PyTuple_GET_ITEM(kwnames, k);
    int slot = -1;
    for (int s = 0; s < 5 && slot < 0; ++s)
      if (name == g_kw[s]) slot = s;  // interned: pointer equality is the usual case
    for (int s = 0; s < 5 && slot < 0; ++s)
      if (PyUnicode_Compare(name, g_kw[s]) == 0) slot = s;
    if (slot < 0) {
      PyErr_Format(PyExc_TypeError, "Controller.step: unexpected keyword argument '%U'", name);
      return nullptr;
    }
    if (a[slot] != nullptr) {
      PyErr_Format(PyExc_TypeError, "Controller.step: argument '%U' given twice", name);
      return nullptr;
    }
    a[slot] = args[nargs + k];
  }
  if (a[0] == nullptr || a[1] == nullptr) {
    PyErr_SetString(PyExc_TypeError, "Controller.step: time and position are required");
    return nullptr;
  }
  const Busy busy(*pc);
  if (!busy.ok()) return nullptr;
  StepInput in;
  size_t n_messages = 0, n_sensed = 0;
  if (!read_number(a[0], "time", in.time) || !read_vec3(a[1], "position", in.position) || !read_messages(*pc, a[2], n_messages) ||
      !read_sensed(*pc, a[3], n_sensed) || !read_obstacles(*pc, a[4]))
    return nullptr;
  in.messages = {pc->inbox.data(), n_messages};
  in.sensed = {pc->sensed.data(), n_sensed};
  in.obstacles = {pc->obstacles.data(), pc->n_obstacles};

  PyThreadState* ts = PyEval_SaveThread();  // the C++ step never throws and never touches Python
  const auto t0 = cpp_ns != nullptr ? std::chrono::steady_clock::now() : std::chrono::steady_clock::time_point{};
  const int inside = g_in_step.fetch_add(1, std::memory_order_relaxed) + 1;
  for (int most = g_most_in_step.load(std::memory_order_relaxed);
       inside > most && !g_most_in_step.compare_exchange_weak(most, inside, std::memory_order_relaxed);) {
  }
  const StepOutput& out = pc->c->step(in);
  g_in_step.fetch_sub(1, std::memory_order_relaxed);
  if (cpp_ns != nullptr) *cpp_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0).count();
  PyEval_RestoreThread(ts);

  ++pc->steps;
  pc->plan = out.plan;
  pc->predicted = out.predicted;
  PyObject* r = g_output_type->tp_alloc(g_output_type, 0);
  if (r == nullptr) return nullptr;
  StepOutputObject* o = as_output(r);
  for (int i = 0; i < 3; ++i) o->command[i] = out.command[i];
  o->solve_us = out.solve_us;
  o->status = static_cast<int>(out.status);
  o->iterations = out.iterations;
  o->constraints = out.constraints;
  Py_INCREF(self);
  o->owner = self;
  o->ctrl = pc;
  o->step = pc->steps;
  return r;
}

PyObject* controller_step(PyObject* self, PyObject* const* args, Py_ssize_t nargs, PyObject* kwnames) {
  return step_impl(self, args, nargs, kwnames, nullptr);
}

PyObject* controller_step_timed(PyObject* self, PyObject* const* args, Py_ssize_t nargs, PyObject* kwnames) {
  std::int64_t ns = 0;
  PyObject* out = step_impl(self, args, nargs, kwnames, &ns);
  if (out == nullptr) return nullptr;
  PyObject* t = PyTuple_New(2);
  if (t == nullptr) {
    Py_DECREF(out);
    return nullptr;
  }
  PyTuple_SET_ITEM(t, 0, out);
  PyTuple_SET_ITEM(t, 1, PyLong_FromLongLong(ns));
  return t;
}

template <class F>
PyCFunction fastcall(F* f) {  // through void(*)(void): the documented way to store a METH_FASTCALL function
  return reinterpret_cast<PyCFunction>(reinterpret_cast<void (*)(void)>(f));
}

PyMethodDef g_step_def = {
    "step", fastcall(&controller_step), METH_FASTCALL | METH_KEYWORDS,
    "step(time, position, messages=(), sensed=(), obstacles=()) -> fmpc.StepOutput\n\n"
    "One control step of this quadcopter at time t_k [s] from its position x_i(k) [x, y, z] [m]:\n"
    "  messages   the latest fmpc.AgentMessage of each neighbour (others are ignored);\n"
    "  sensed     other quadcopters seen now, a list of (id, [x, y, z] [m]), nearest first, to avoid;\n"
    "  obstacles  a list or tuple of fmpc.Obstacle (sc.obstacles: the same tuple is read once).\n"
    "Returns command [m/s] (3,), plan [m/s] (Hu, 3), predicted [m] (Hp, 3), status, solve_us [us].\n"
    "Releases the GIL during the C++ step; allocates nothing beyond the returned StepOutput and the\n"
    "views made when command, plan, predicted are read. Raises ValueError for a bad argument (a\n"
    "wrong shape or type, a non-finite number), TypeError for a wrong call (missing or unknown\n"
    "keywords); never returns NaN."};
PyMethodDef g_step_timed_def = {
    "_step_timed", fastcall(&controller_step_timed), METH_FASTCALL | METH_KEYWORDS,
    "step() that also returns the wall time of the C++ step alone [ns]: (StepOutput, ns). For the overhead benchmark."};

void add_method(py::handle cls, PyMethodDef* def) {
  PyObject* d = PyDescr_NewMethod(reinterpret_cast<PyTypeObject*>(cls.ptr()), def);
  if (d == nullptr) throw py::error_already_set();
  py::setattr(cls, def->ml_name, py::reinterpret_steal<py::object>(d));
}

// ---- settings and formation ---------------------------------------------------------------------

ControllerSettings settings_from(py::handle h, const FormationData& f) {
  if (h.is_none()) return ControllerSettings{};
  if (py::isinstance<PyScenario>(h)) return h.cast<const PyScenario&>().s->controller;
  const auto values = key_values(h, "controller.");
  bool given_neighbours = false, given_sensed = false;
  for (const auto& [path, text] : values) {
    const std::string top = path.substr(0, path.find('.', std::string("controller.").size()));
    const sim::ScenarioKey* k = sim::find_scenario_key(top);
    if (k != nullptr && k->own != nullptr && top != "dt")  // a scenario key under controller: (second_pass)
      throw sim::ScenarioError("settings: " + top + ": the simulator's key, not a controller setting");
    given_neighbours |= path == "controller.max_neighbours";
    given_sensed |= path == "controller.max_sensed";
  }
  ControllerSettings c = sim::with_keys(sim::Scenario{}, values, "settings").controller;
  // Capacities follow the formation unless given, as they follow a scenario's graph.
  if (!given_neighbours) c.max_neighbours = std::max(c.max_neighbours, static_cast<int>(f.neighbours.size()));
  if (!given_sensed) c.max_sensed = std::max(c.max_sensed, c.max_neighbours);
  try {
    c.validate();
  } catch (const std::invalid_argument& e) {
    throw sim::ScenarioError(std::string("settings: ") + e.what());
  }
  return c;
}

FormationData make_formation(long id, py::object displacement, py::object neighbours, py::object displacements, py::object reference) {
  FormationData f;
  if (id < 0 || id > std::numeric_limits<std::int32_t>::max()) throw py::value_error("id: " + std::to_string(id) + " must be in [0, 2^31)");
  f.id = static_cast<std::int32_t>(id);
  f.displacement = vec3(displacement, "displacement");
  py::dict d;
  if (!displacements.is_none()) {
    if (!PyDict_Check(displacements.ptr())) throw py::value_error("displacements: expected a dict {id: [x, y, z]}");
    d = py::reinterpret_borrow<py::dict>(displacements);
  }
  std::vector<long> ids;
  if (!neighbours.is_none()) {
    if (!py::isinstance<py::sequence>(neighbours) || py::isinstance<py::str>(neighbours))
      throw py::value_error("neighbours: expected a list of ids");
    for (const auto& j : py::reinterpret_borrow<py::sequence>(neighbours)) {
      if (!PyLong_Check(j.ptr()) && !PyIndex_Check(j.ptr())) throw py::value_error("neighbours: ids must be ints");
      ids.push_back(py::int_(j).cast<long>());
    }
  }
  for (const long j : ids) {
    if (j < 0 || j > std::numeric_limits<std::int32_t>::max()) throw py::value_error("neighbours: id " + std::to_string(j) + " must be in [0, 2^31)");
    const py::int_ key(j);
    if (!d.contains(key)) throw py::value_error("displacements: no displacement of neighbour " + std::to_string(j));
    f.neighbours.push_back({static_cast<std::int32_t>(j), vec3(d[key], "displacements[" + std::to_string(j) + "]")});
  }
  for (const auto& [key, value] : d) {
    const long j = PyLong_Check(key.ptr()) ? key.cast<long>() : -1;
    if (std::find(ids.begin(), ids.end(), j) == ids.end())
      throw py::value_error("displacements: " + py::repr(key).cast<std::string>() + " is not in neighbours");
  }
  f.predefined_reference = vec3_rows(reference, "reference", 10'000'000);
  return f;
}

py::dict displacement_dict(const FormationData& f) {
  py::dict d;
  for (const auto& nb : f.neighbours) d[py::int_(nb.id)] = array3(nb.displacement);
  return d;
}

AgentMessage make_message(long id, py::object stamp, py::object position, py::object plan_stamp, py::object plan) {
  AgentMessage msg;
  if (id < 0 || id > std::numeric_limits<std::int32_t>::max()) throw py::value_error("id: " + std::to_string(id) + " must be in [0, 2^31)");
  msg.id = static_cast<std::int32_t>(id);
  msg.stamp = number(stamp, "stamp");
  msg.position = vec3(position, "position");
  msg.plan_stamp = plan_stamp.is_none() ? msg.stamp : number(plan_stamp, "plan_stamp");
  const auto rows = vec3_rows(plan, "plan", kMaxHorizon);
  msg.plan_length = static_cast<std::int32_t>(rows.size());
  std::copy(rows.begin(), rows.end(), msg.plan.begin());
  return msg;
}

std::string vec_text(const Eigen::Vector3d& v) { return "[" + num(v.x()) + ", " + num(v.y()) + ", " + num(v.z()) + "]"; }

}  // namespace

void bind_controller(py::module_& m) {
  make_output_type(m);
  const char* names[] = {"optimal", "relaxed", "fallback"};
  for (int s = 0; s < 3; ++s) {
    if (std::string(to_string(static_cast<StepStatus>(s))) != names[s]) throw std::logic_error("StepStatus order changed");
    g_status[s] = PyUnicode_InternFromString(names[s]);
  }
  const char* kw[] = {"time", "position", "messages", "sensed", "obstacles"};
  for (int s = 0; s < 5; ++s) g_kw[s] = PyUnicode_InternFromString(kw[s]);
  g_obstacle_type = reinterpret_cast<PyTypeObject*>(py::type::of<Obstacle>().ptr());

  py::class_<FormationData>(m, "Formation", R"doc(
What one quadcopter knows of the formation at setup.

Formation(id, displacement, neighbours=[], displacements={}, reference=None):
  id             this quadcopter's id (>= 0)
  displacement   d_i [x, y, z] [m] (Eq. 2: the formation is reached when every x_j - d_j agrees)
  neighbours     N_i, the ids it receives messages from
  displacements  {j: d_j [m]} for every neighbour j
  reference      the predefined reference r_i(k) [m] at steps 0, 1, ... (m, 3), only with
                 controller reference: predefined (Eq. 33)
Scenario.formation(i) gives quadcopter i's as the simulator builds it.
)doc")
      .def(py::init(&make_formation), py::arg("id"), py::arg("displacement"), py::arg("neighbours") = py::tuple(),
           py::arg("displacements") = py::dict(), py::arg("reference") = py::none())
      .def_property_readonly("id", [](const FormationData& f) { return f.id; }, "This quadcopter's id.")
      .def_property_readonly("displacement", [](const FormationData& f) { return array3(f.displacement); }, "d_i [m], (3,).")
      .def_property_readonly(
          "neighbours",
          [](const FormationData& f) {
            std::vector<int> ids;
            for (const auto& nb : f.neighbours) ids.push_back(nb.id);
            return ids;
          },
          "N_i: the ids it receives from.")
      .def_property_readonly("displacements", &displacement_dict, "{j: d_j [m]} of the neighbours.")
      .def_property_readonly(
          "reference",
          [](const FormationData& f) {
            py::array_t<double> a({static_cast<py::ssize_t>(f.predefined_reference.size()), py::ssize_t{3}});
            for (size_t k = 0; k < f.predefined_reference.size(); ++k)
              for (int i = 0; i < 3; ++i) a.mutable_at(k, i) = f.predefined_reference[k][i];
            return a;
          },
          "Predefined reference r_i(k) [m], (m, 3) (empty unless reference: predefined).")
      .def("__repr__", [](const FormationData& f) {
        std::string s = "Formation(id=" + std::to_string(f.id) + ", displacement=" + vec_text(f.displacement) + ", neighbours=[";
        for (size_t a = 0; a < f.neighbours.size(); ++a) s += (a ? ", " : "") + std::to_string(f.neighbours[a].id);
        return s + "])";
      });

  py::class_<AgentMessage>(m, "AgentMessage", R"doc(
What quadcopter id tells its neighbours (immutable).

AgentMessage(id, stamp, position, plan_stamp=None, plan=()):
  stamp       time of position [s]
  position    x_id(stamp) [x, y, z] [m], world frame
  plan_stamp  time the plan starts [s] (default: stamp)
  plan        the planned velocities U* [m/s], (L, 3), L <= 50: plan[s] applies over
              [plan_stamp + s T, plan_stamp + (s + 1) T), the last one held after the end;
              empty: no plan shared (the decentralized architecture)
Controller.message() makes this quadcopter's after a step.
)doc")
      .def(py::init(&make_message), py::arg("id"), py::arg("stamp"), py::arg("position"), py::arg("plan_stamp") = py::none(),
           py::arg("plan") = py::tuple())
      .def_property_readonly("id", [](const AgentMessage& a) { return a.id; }, "The sender's id.")
      .def_property_readonly("stamp", [](const AgentMessage& a) { return a.stamp; }, "Time of position [s].")
      .def_property_readonly(
          "position", [](py::object self) { return view(&self.cast<const AgentMessage&>().position, {3}, self); },
          "x(stamp) [m], (3,), read-only.")
      .def_property_readonly("plan_stamp", [](const AgentMessage& a) { return a.plan_stamp; }, "Time the plan starts [s].")
      .def_property_readonly(
          "plan",
          [](py::object self) {
            const auto& a = self.cast<const AgentMessage&>();
            return view3(a.plan.data(), static_cast<size_t>(a.plan_length), self);
          },
          "Planned velocities [m/s], (L, 3), read-only.")
      .def("__repr__", [](const AgentMessage& a) {
        return "AgentMessage(id=" + std::to_string(a.id) + ", stamp=" + num(a.stamp) + ", position=" + vec_text(a.position) +
               ", plan_stamp=" + num(a.plan_stamp) + ", plan=<" + std::to_string(a.plan_length) + " x 3>)";
      });
  g_message_type = reinterpret_cast<PyTypeObject*>(py::type::of<AgentMessage>().ptr());

  auto cls = py::class_<PyController>(m, "Controller", R"doc(
The MPC of one quadcopter (the paper's Sec. 3 and Appendix A) for a simulator of your own.

Controller(settings, formation):
  settings   a dict of the `controller:` keys of a scenario file, nested or dotted
             ({"collision": {"margin": 0.1}} or {"collision.margin": 0.1}) plus "dt", the
             control period T [s]; or Scenario.controller; None: the defaults. Checked as a
             file's keys are (fmpc.ScenarioError "settings: controller.<key>: <problem>").
  formation  an fmpc.Formation (Scenario.formation(i) for a scenario's quadcopter i)

Each period: out = ctrl.step(time=t, position=x, messages=[...], sensed=[...], obstacles=...),
then apply out.command, then broadcast ctrl.message(time=t, position=x) to the quadcopters
that have this one as a neighbour (docs/python.md, "your own simulator").

Units: time, stamps, dt [s]; positions, displacements, distances [m]; command and plan
velocities [m/s]; predicted positions [m]; solve_us [us]. The model is the paper's single
integrator x(k+1) = x(k) + T u(k) (Eq. 6).
)doc");
  cls.def(py::init([](py::object settings, const FormationData& formation) {
            auto pc = std::make_unique<PyController>();
            const ControllerSettings s = settings_from(settings, formation);
            pc->c = std::make_unique<Controller>(s, formation);  // std::invalid_argument: ValueError
            pc->inbox.resize(static_cast<size_t>(std::max<int>(16, static_cast<int>(formation.neighbours.size()))));
            pc->sensed.resize(static_cast<size_t>(std::max(16, s.max_sensed)));
            pc->obstacles.resize(static_cast<size_t>(std::max(16, s.max_obstacles)));
            return pc;
          }),
          py::arg("settings"), py::arg("formation"))
      .def_property_readonly("settings", [](const PyController& c) { return controller_dict(c.c->settings()); },
                             "The settings in use, as a dict of the controller keys plus dt (a copy).")
      .def_property_readonly("formation", [](const PyController& c) { return c.c->formation(); }, "The fmpc.Formation (a copy).")
      .def_property_readonly("id", [](const PyController& c) { return c.c->formation().id; }, "This quadcopter's id.")
      .def_property_readonly("period", [](const PyController& c) { return c.c->settings().period; }, "T [s].")
      .def_property_readonly("prediction_horizon", [](const PyController& c) { return c.c->settings().prediction_horizon; },
                             "Hp: predicted has Hp rows.")
      .def_property_readonly("control_horizon", [](const PyController& c) { return c.c->settings().control_horizon; },
                             "Hu: plan has Hu rows.")
      .def_property_readonly("steps", [](const PyController& c) { return c.steps; }, "Steps taken so far.")
      .def_property_readonly("safety_reach", [](const PyController& c) { return safety_reach(c.c->settings()); },
                             "[m] (collision plane): the robust formulation's safety cells need every quadcopter within "
                             "it in sensed (docs/controller.md).")
      .def_property_readonly("sensing_capacity", [](const PyController& c) { return safety_sensing_capacity(c.c->settings()); },
                             "How many sensed quadcopters a caller should be able to pass: max_sensed nearest first and, "
                             "robust, every one within safety_reach, at most this many.")
      .def(
          "message",
          [](PyController& c, py::object time, py::object position) {
            StepInput in;
            in.time = number(time, "time");
            in.position = vec3(position, "position");
            const Busy busy(c);
            if (!busy.ok()) throw py::error_already_set();
            return c.c->message(in);
          },
          py::arg("time"), py::arg("position"), R"doc(
The message to broadcast after a step: AgentMessage(id, stamp=time, position, plan_stamp=the
last step's time, plan=the last step's plan (none in the decentralized architecture)).
time [s], position [x, y, z] [m].
)doc");
  m.def(
      "_most_concurrent_steps", [] { return g_most_in_step.exchange(0); },
      "The most Controller.step calls seen inside the C++ step at once (GIL released) since the last call; resets it.");
  add_method(cls, &g_step_def);
  add_method(cls, &g_step_timed_def);
}

}  // namespace fmpc::python
