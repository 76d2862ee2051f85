// Conversions at the boundary between Python and the C++ types (common.hpp).
#include "common.hpp"

#include <fmpc/sim/trajectory.hpp>

#include <cmath>
#include <cstdio>
#include <string_view>

namespace fmpc::python {

namespace {

using Api = py::detail::npy_api;

std::string type_name(PyObject* o) { return Py_TYPE(o)->tp_name; }

//! "a list of 2", "a str", "an array of shape (3, 1)": how a wrong value looks, for messages.
std::string describe(PyObject* o) {
  if (Api::get().PyArray_Check_(o)) {
    const auto* a = py::detail::array_proxy(o);
    std::string s = "an array of shape (";
    for (int d = 0; d < a->nd; ++d) s += (d ? ", " : "") + std::to_string(a->dimensions[d]);
    return s + (a->nd == 1 ? ",)" : ")");
  }
  if (PyList_Check(o) || PyTuple_Check(o)) return std::string("a ") + type_name(o) + " of " + std::to_string(PySequence_Size(o));
  return std::string("a ") + type_name(o);
}

//! what[index] (index < 0: what), for messages: made only when there is an error to report.
std::string item_name(const char* what, int index) {
  return index < 0 ? std::string(what) : std::string(what) + "[" + std::to_string(index) + "]";
}

bool not_finite(double v, const char* what, int index) {
  PyErr_Format(PyExc_ValueError, "%s: %R is not finite", item_name(what, index).c_str(), py::float_(v).ptr());
  return false;
}

//! A finite number at `o` (what[index] in the message); false with a ValueError.
bool number_at(PyObject* o, const char* what, int index, double& out) {
  if (PyFloat_CheckExact(o)) {
    out = PyFloat_AS_DOUBLE(o);
  } else {
    out = PyFloat_AsDouble(o);
    if (out == -1.0 && PyErr_Occurred()) {
      PyErr_Clear();
      PyErr_Format(PyExc_ValueError, "%s: expected a number, got %s", item_name(what, index).c_str(), describe(o).c_str());
      return false;
    }
  }
  return std::isfinite(out) || not_finite(out, what, index);
}

bool vec3_error(PyObject* o, const char* what) {
  PyErr_Format(PyExc_ValueError, "%s: expected [x, y, z] (3 numbers), got %s", what, describe(o).c_str());
  return false;
}

}  // namespace

bool read_number(PyObject* o, const char* what, double& out) { return number_at(o, what, -1, out); }

bool read_vec3(PyObject* o, const char* what, Eigen::Vector3d& out) {
  if (PyList_Check(o) || PyTuple_Check(o)) {
    const bool list = PyList_Check(o);
    if ((list ? PyList_GET_SIZE(o) : PyTuple_GET_SIZE(o)) != 3) return vec3_error(o, what);
    for (int i = 0; i < 3; ++i)
      if (!number_at(list ? PyList_GET_ITEM(o, i) : PyTuple_GET_ITEM(o, i), what, i, out[i])) return false;
    return true;
  }
  const Api& api = Api::get();
  if (api.PyArray_Check_(o)) {
    const auto* a = py::detail::array_proxy(o);
    if (a->nd != 1 || a->dimensions[0] != 3) return vec3_error(o, what);
    const auto* d = py::detail::array_descriptor_proxy(a->descr);
    if (d->type_num == Api::NPY_DOUBLE_ && (a->flags & Api::NPY_ARRAY_ALIGNED_) != 0) {  // the usual case: no Python objects
      for (int i = 0; i < 3; ++i) {
        out[i] = *reinterpret_cast<const double*>(a->data + i * a->strides[0]);
        if (!std::isfinite(out[i])) return not_finite(out[i], what, i);
      }
      return true;
    }
  } else if (!PySequence_Check(o) || PyUnicode_Check(o) || PyBytes_Check(o)) {
    return vec3_error(o, what);
  }
  if (PySequence_Size(o) != 3) {
    PyErr_Clear();
    return vec3_error(o, what);
  }
  for (int i = 0; i < 3; ++i) {
    PyObject* e = PySequence_GetItem(o, i);
    if (e == nullptr) return false;
    const bool ok = number_at(e, what, i, out[i]);
    Py_DECREF(e);
    if (!ok) return false;
  }
  return true;
}

double number(py::handle h, const std::string& what) {
  double v = 0.0;
  if (!read_number(h.ptr(), what.c_str(), v)) throw py::error_already_set();
  return v;
}

Eigen::Vector3d vec3(py::handle h, const std::string& what) {
  Eigen::Vector3d v;
  if (!read_vec3(h.ptr(), what.c_str(), v)) throw py::error_already_set();
  return v;
}

std::vector<Eigen::Vector3d> vec3_rows(py::handle h, const std::string& what, size_t max_rows) {
  std::vector<Eigen::Vector3d> rows;
  if (h.is_none()) return rows;
  if (!py::isinstance<py::sequence>(h) || py::isinstance<py::str>(h))
    throw py::value_error(what + ": expected a list of [x, y, z] or an (m, 3) array, got " + describe(h.ptr()));
  const auto seq = py::reinterpret_borrow<py::sequence>(h);
  if (seq.size() > max_rows)
    throw py::value_error(what + ": " + std::to_string(seq.size()) + " rows, at most " + std::to_string(max_rows));
  for (size_t r = 0; r < seq.size(); ++r) rows.push_back(vec3(seq[r], what + "[" + std::to_string(r) + "]"));
  return rows;
}

// ---- numpy views ------------------------------------------------------------------------------

PyObject* raw_view(const void* data, int nd, const Py_intptr_t* dims, PyObject* base, int type) {
  const Api& api = Api::get();
  PyObject* descr = api.PyArray_DescrFromType_(type);
  if (descr == nullptr) return nullptr;
  // No WRITEABLE flag: numpy refuses writes through the view (the buffer is the controller's).
  PyObject* a = api.PyArray_NewFromDescr_(api.PyArray_Type_, descr, nd, dims, nullptr, const_cast<void*>(data),
                                          Api::NPY_ARRAY_C_CONTIGUOUS_ | Api::NPY_ARRAY_ALIGNED_, nullptr);
  if (a == nullptr) return nullptr;
  Py_INCREF(base);
  if (api.PyArray_SetBaseObject_(a, base) < 0) {  // steals base, also on failure
    Py_DECREF(a);
    return nullptr;
  }
  return a;
}

py::array view(const void* data, std::initializer_list<Py_intptr_t> dims, py::handle base, int type) {
  PyObject* a = raw_view(data, static_cast<int>(dims.size()), dims.begin(), base.ptr(), type);
  if (a == nullptr) throw py::error_already_set();
  return py::reinterpret_steal<py::array>(a);
}

py::array view3(const Eigen::Vector3d* data, size_t rows, py::handle base) {
  static_assert(sizeof(Eigen::Vector3d) == 3 * sizeof(double), "Eigen::Vector3d is three packed doubles");
  return view(data, {static_cast<Py_intptr_t>(rows), 3}, base);
}

py::array array3(const Eigen::Vector3d& v) {
  py::array_t<double> a(3);
  for (int i = 0; i < 3; ++i) a.mutable_at(i) = v[i];
  return a;
}

py::array status_array(const void* codes, std::initializer_list<Py_intptr_t> dims) {
  static_assert(sizeof(sim::AgentStatus) == 1);
  static const auto* names = [] {
    py::list l;
    for (auto s : {sim::AgentStatus::kOptimal, sim::AgentStatus::kRelaxed, sim::AgentStatus::kFallback, sim::AgentStatus::kUncontrolled})
      l.append(sim::to_string(s));
    return new py::object(py::module_::import("numpy").attr("array")(l));  // never freed: lives as long as the module
  }();
  const py::array index = view(codes, dims, py::none(), Api::NPY_UBYTE_);
  return (*names)[index];  // fancy indexing: a new array of str
}

// ---- the settings table ---------------------------------------------------------------------

namespace {

void quoted(std::string& out, std::string_view s) {
  out += '"';
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += ch;
    } else if (c < 0x20) {
      char b[8];
      std::snprintf(b, sizeof b, "\\x%02x", c);
      out += b;
    } else {
      out += ch;
    }
  }
  out += '"';
}

void yaml_into(std::string& out, py::handle v, const std::string& path, int depth) {
  if (depth > 32) throw py::value_error(path + ": nested too deeply");
  PyObject* o = v.ptr();
  if (o == Py_None) {
    out += "null";
  } else if (PyBool_Check(o)) {
    out += o == Py_True ? "true" : "false";
  } else if (PyLong_Check(o)) {
    out += py::str(v).cast<std::string>();
  } else if (PyFloat_Check(o)) {
    const double d = PyFloat_AsDouble(o);
    out += std::isnan(d) ? ".nan" : std::isinf(d) ? (d > 0 ? ".inf" : "-.inf") : fields::number_text(d);
  } else if (PyUnicode_Check(o)) {
    quoted(out, v.cast<std::string>());
  } else if (PyDict_Check(o)) {
    out += '{';
    bool first = true;
    for (const auto& [key, value] : py::reinterpret_borrow<py::dict>(v)) {
      if (!PyUnicode_Check(key.ptr())) throw py::value_error(path + ": keys must be str, got " + describe(key.ptr()));
      const std::string k = key.cast<std::string>();
      if (!first) out += ", ";
      first = false;
      quoted(out, k);
      out += ": ";
      yaml_into(out, value, path + "." + k, depth + 1);
    }
    out += '}';
  } else if (PyList_Check(o) || PyTuple_Check(o)) {
    out += '[';
    const auto seq = py::reinterpret_borrow<py::sequence>(v);
    for (size_t i = 0; i < seq.size(); ++i) {
      if (i) out += ", ";
      yaml_into(out, seq[i], path + "[" + std::to_string(i) + "]", depth + 1);
    }
    out += ']';
  } else if (py::hasattr(v, "tolist")) {  // numpy arrays and scalars
    yaml_into(out, v.attr("tolist")(), path, depth + 1);
  } else {
    throw py::value_error(path + ": " + describe(o) + " is not a scenario value (numbers, str, bool, lists, dicts)");
  }
}

std::string choice_name(const fields::Info& info, const fields::Ref& member) {
  if (const auto* text = std::get_if<std::string*>(&member)) return **text;
  const fields::IntRef& m = std::get<fields::IntRef>(member);
  const long long i = m.get(m.member);
  return i >= 0 && i < static_cast<long long>(info.choices.size()) ? std::string(info.choices[static_cast<size_t>(i)]) : "?";
}

//! The dict at the dotted `path`'s parent inside `root` (created as needed), and the last name.
std::pair<py::dict, std::string> slot(py::dict root, std::string_view path) {
  py::dict d = root;
  size_t begin = 0;
  for (size_t dot; (dot = path.find('.', begin)) != std::string_view::npos; begin = dot + 1) {
    const py::str part(std::string(path.substr(begin, dot - begin)));
    if (!d.contains(part)) d[part] = py::dict();
    d = d[part].cast<py::dict>();
  }
  return {d, std::string(path.substr(begin))};
}

}  // namespace

std::string yaml_text(py::handle value, const std::string& path) {
  std::string out;
  yaml_into(out, value, path, 0);
  return out;
}

py::object python_value(const fields::Info& info, const fields::Ref& m) {
  using fields::Kind;
  switch (info.kind) {
    case Kind::kNumber: return py::float_(*std::get<double*>(m));
    case Kind::kInteger: {
      const fields::IntRef& r = std::get<fields::IntRef>(m);
      return py::int_(r.get(r.member));
    }
    case Kind::kFlag: return py::bool_(*std::get<bool*>(m));
    case Kind::kChoice: return py::str(choice_name(info, m));
    case Kind::kText: return py::str(*std::get<std::string*>(m));
    case Kind::kVector: {
      const Eigen::Vector3d& v = *std::get<Eigen::Vector3d*>(m);
      py::list l;
      for (int i = 0; i < info.size; ++i) l.append(v[i]);
      return l;
    }
    case Kind::kBounds: {  // one [min, max] for every axis, as in a file (x's)
      const fields::BoundsRef& b = std::get<fields::BoundsRef>(m);
      py::list l;
      l.append(b.min->x());
      l.append(b.max->x());
      return l;
    }
    case Kind::kMapping:
    case Kind::kList:
    case Kind::kShape: break;
  }
  return py::none();
}

py::dict controller_dict(const ControllerSettings& c) {
  py::dict root;
  for (const auto& f : controller_fields()) {
    if (f.ref == nullptr) continue;  // a group: made by its keys
    const fields::Ref m = f.member(c);
    if (f.info.has(fields::kOffWhenInfinite)) {  // off (infinite ends) is no key at all, as in files
      const auto& b = std::get<fields::BoundsRef>(m);
      if (!b.min->array().isFinite().any() && !b.max->array().isFinite().any()) continue;
    }
    auto [d, name] = slot(root, f.info.key);
    d[py::str(name)] = python_value(f.info, m);
  }
  return root;
}

std::vector<std::pair<std::string, std::string>> key_values(py::handle h, const std::string& prefix) {
  if (!PyDict_Check(h.ptr())) throw py::value_error("expected a dict of keys, got " + describe(h.ptr()));
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& [key, value] : py::reinterpret_borrow<py::dict>(h)) {
    if (!PyUnicode_Check(key.ptr())) throw py::value_error("keys must be str (\"collision.margin\"), got " + describe(key.ptr()));
    const std::string k = key.cast<std::string>();
    std::string path = prefix + k;
    if (!prefix.empty())  // a controller key a file gives at its top level (dt) stays there
      for (const auto& f : controller_fields())
        if (f.info.has(fields::kTopLevel) && f.info.key == k) path = k;
    out.emplace_back(path, yaml_text(value, path));
  }
  return out;
}

}  // namespace fmpc::python
