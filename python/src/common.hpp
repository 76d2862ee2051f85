// The Python module fmpc (python/): what the binding files share. Conversions between Python
// values and the C++ types at the boundary (every number checked finite, every shape checked),
// read-only numpy views of C++ buffers, and the settings table (fields.hpp) in Python terms.
// Uses mpc/ and sim/; nothing of ours uses it.
#pragma once

#include <fmpc/mpc/fields.hpp>
#include <fmpc/mpc/settings.hpp>
#include <fmpc/sim/scenario.hpp>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Core>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace fmpc::python {

namespace py = pybind11;

// ---- numbers and vectors in ----------------------------------------------------------------

//! A finite number; throws (a Python ValueError) "<what>: ..." for a non-number or a non-finite one.
double number(py::handle h, const std::string& what);
//! [x, y, z]: a sequence or 1-D array of 3 finite numbers [unit]; throws py::value_error naming what.
Eigen::Vector3d vec3(py::handle h, const std::string& what);
//! (m x 3): a sequence of [x, y, z] or an (m, 3) array, every number finite, m <= max_rows.
std::vector<Eigen::Vector3d> vec3_rows(py::handle h, const std::string& what, size_t max_rows);

//! Allocation-free readers for the control step (Controller.step): false with a Python error set.
bool read_number(PyObject* o, const char* what, double& out);
bool read_vec3(PyObject* o, const char* what, Eigen::Vector3d& out);

// ---- numpy views out -----------------------------------------------------------------------

//! A read-only C-ordered numpy array over `data` (float64 unless `type` says otherwise) that
//! keeps `base` alive. No copy, no heap allocation of ours. New reference, or null with an error.
PyObject* raw_view(const void* data, int nd, const Py_intptr_t* dims, PyObject* base,
                   int type = py::detail::npy_api::NPY_DOUBLE_);
//! raw_view as a py::array.
py::array view(const void* data, std::initializer_list<Py_intptr_t> dims, py::handle base,
               int type = py::detail::npy_api::NPY_DOUBLE_);
//! (rows x 3) float64 view of Eigen 3-vectors (contiguous doubles).
py::array view3(const Eigen::Vector3d* data, size_t rows, py::handle base);
//! A copy of a vector as a (3,) float64 array.
py::array array3(const Eigen::Vector3d& v);
//! sim::AgentStatus codes as a numpy array of their names (optimal | relaxed | fallback |
//! uncontrolled), shaped `dims` (a copy: numpy str arrays hold their characters).
py::array status_array(const void* codes, std::initializer_list<Py_intptr_t> dims);

// ---- the settings table in Python terms ------------------------------------------------------

//! A Python value as YAML text for sim::with_keys: numbers (shortest round trip, .inf, .nan),
//! booleans, strings, lists, tuples, numpy arrays and dicts. Throws py::value_error naming `path`.
std::string yaml_text(py::handle value, const std::string& path);
//! A key's member as a Python value: float, int, bool, str, [x, y, z], [min, max].
py::object python_value(const fields::Info& info, const fields::Ref& member);
//! The controller's settings as the nested dict of the `controller:` keys, plus dt (the period):
//! {"formulation": "robust", "dt": 0.1, "collision": {"margin": 0.05, ...}, ...}.
py::dict controller_dict(const ControllerSettings& settings);
//! A dict of settings (nested, or with dotted keys "collision.margin") as (path, YAML) pairs
//! below `prefix` ("controller." for controller keys; dt stays at the top). Throws py::value_error.
std::vector<std::pair<std::string, std::string>> key_values(py::handle dict, const std::string& prefix);

// ---- the module's parts ------------------------------------------------------------------------

//! The Python side of a Scenario: immutable, shared by the simulators and results made from it.
struct PyScenario {
  std::shared_ptr<const sim::Scenario> s;
  std::vector<std::string> warnings;
  py::object agents_cache, obstacles_cache;  //!< tuples made on first access (immutable)
};

void bind_scenario(py::module_& m);
void bind_controller(py::module_& m);
void bind_run(py::module_& m);
void bind_experiment(py::module_& m);

}  // namespace fmpc::python
