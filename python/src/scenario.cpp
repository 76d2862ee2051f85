// fmpc.Scenario, fmpc.load_scenario / parse_scenario, fmpc.AgentSpec, fmpc.Obstacle: scenarios
// read by sim/ (the one key list of scenario_keys.hpp), immutable on the Python side.
#include "common.hpp"

#include <fmpc/sim/agents.hpp>
#include <fmpc/sim/scenario_keys.hpp>
#include <fmpc/sim/simulator.hpp>

#include <pybind11/stl.h>

namespace fmpc::python {

namespace {

const char* type_name(Obstacle::Type t) {
  return t == Obstacle::Type::kSphere ? "sphere" : t == Obstacle::Type::kCylinder ? "cylinder" : "box";
}

std::string repr_vec(const Eigen::Vector3d& v, int size = 3) {
  std::string s = "[";
  for (int i = 0; i < size; ++i) s += (i ? ", " : "") + fields::number_text(v[i]);
  return s + "]";
}

std::string obstacle_repr(const Obstacle& o) {
  switch (o.type) {
    case Obstacle::Type::kSphere: return "Obstacle.sphere(" + repr_vec(o.center) + ", " + fields::number_text(o.radius) + ")";
    case Obstacle::Type::kCylinder: return "Obstacle.cylinder(" + repr_vec(o.center, 2) + ", " + fields::number_text(o.radius) + ")";
    case Obstacle::Type::kBox: return "Obstacle.box(" + repr_vec(o.min) + ", " + repr_vec(o.max) + ")";
  }
  return "Obstacle()";
}

double radius_of(py::handle r) {
  const double v = number(r, "radius");
  if (v < 0.0) throw py::value_error("radius: " + fields::number_text(v) + " must not be negative");
  return v;
}

//! A value of the scenario by key path, as the Python types of python_value; lists and the
//! graph as lists of dicts and an adjacency matrix.
py::object key_value(const sim::Scenario& s, const std::string& path) {
  if (path == "agents") {
    py::list l;
    for (const auto& a : s.agents) {
      py::dict d;
      for (const auto& f : sim::agent_fields()) d[py::str(std::string(f.info.key))] = python_value(f.info, f.member(a));
      l.append(d);
    }
    return l;
  }
  if (path == "obstacles") {
    py::list l;
    for (const auto& o : s.obstacles) {
      py::dict d;
      d["type"] = type_name(o.type);
      if (o.type == Obstacle::Type::kBox) {
        d["min"] = py::make_tuple(o.min.x(), o.min.y(), o.min.z());
        d["max"] = py::make_tuple(o.max.x(), o.max.y(), o.max.z());
      } else {
        d["center"] = o.type == Obstacle::Type::kCylinder ? py::make_tuple(o.center.x(), o.center.y())
                                                           : py::make_tuple(o.center.x(), o.center.y(), o.center.z());
        d["radius"] = o.radius;
      }
      l.append(d);
    }
    return l;
  }
  if (path == "graph") {
    py::list rows;
    for (int i = 0; i < s.adjacency.rows(); ++i) {
      py::list r;
      for (int j = 0; j < s.adjacency.cols(); ++j) r.append(s.adjacency(i, j));
      rows.append(r);
    }
    py::dict d;
    d["adjacency"] = rows;
    return d;
  }
  const sim::ScenarioKey* k = path.empty() ? nullptr : sim::find_scenario_key(path);
  if (!path.empty() && k == nullptr) throw py::value_error("no scenario key '" + path + "' (fmpc schema lists them)");
  if (k != nullptr && k->has_member()) return python_value(*k->info, k->member(s));
  py::dict d;  // a mapping: its keys, in file order
  for (const sim::ScenarioKey& c : sim::scenario_keys()) {
    if (c.parent() != path) continue;
    // A mission is a key only when the scenario has one (the writer omits it likewise).
    if ((c.path == "mission" && !s.mission.enabled) || (c.path == "mission.leader" && !s.mission.has_leader)) continue;
    if (c.has_member() && c.info->has(fields::kOffWhenInfinite)) {
      const fields::Ref member = c.member(s);
      const auto& b = std::get<fields::BoundsRef>(member);
      if (!b.min->array().isFinite().any() && !b.max->array().isFinite().any()) continue;  // off: not a key
    }
    d[py::str(std::string(c.name()))] = key_value(s, c.path);
  }
  return d;
}

py::object make_scenario(sim::Scenario s, std::vector<std::string> warnings) {
  auto p = std::make_unique<PyScenario>();
  p->s = std::make_shared<const sim::Scenario>(std::move(s));
  p->warnings = std::move(warnings);
  for (const auto& w : p->warnings)
    if (PyErr_WarnEx(PyExc_UserWarning, w.c_str(), 1) < 0) throw py::error_already_set();
  return py::cast(std::move(p));
}

const sim::Scenario& sc(const PyScenario& p) { return *p.s; }

}  // namespace

void bind_scenario(py::module_& m) {
  py::class_<Obstacle>(m, "Obstacle", R"doc(
A static convex obstacle (Assumption 4 of the paper), avoided through its nearest point.

Make one with Obstacle.sphere(center, radius), Obstacle.cylinder([x, y], radius) (an infinite
vertical column) or Obstacle.box(min, max). Immutable. Units: metres.
)doc")
      .def_static(
          "sphere", [](py::object c, py::object r) { return Obstacle::sphere(vec3(c, "center"), radius_of(r)); },
          py::arg("center"), py::arg("radius"), "A sphere: center [x, y, z] [m], radius >= 0 [m].")
      .def_static(
          "cylinder",
          [](py::object c, py::object r) {
            const auto seq = py::reinterpret_borrow<py::sequence>(c);
            if (!py::isinstance<py::sequence>(c) || seq.size() != 2)
              throw py::value_error("center: expected [x, y] (2 numbers) for a cylinder");
            return Obstacle::cylinder(Eigen::Vector2d(number(seq[0], "center[0]"), number(seq[1], "center[1]")), radius_of(r));
          },
          py::arg("center"), py::arg("radius"), "An infinite vertical column: axis through center [x, y] [m], radius >= 0 [m].")
      .def_static(
          "box",
          [](py::object lo, py::object hi) {
            const Eigen::Vector3d a = vec3(lo, "min"), b = vec3(hi, "max");
            for (int i = 0; i < 3; ++i)
              if (a[i] > b[i]) throw py::value_error("min[" + std::to_string(i) + "]: " + fields::number_text(a[i]) + " must not exceed max");
            return Obstacle::box(a, b);
          },
          py::arg("min"), py::arg("max"), "An axis-aligned box from its lower corner min to its upper corner max [m].")
      .def_property_readonly("type", [](const Obstacle& o) { return type_name(o.type); }, "'sphere', 'cylinder' or 'box'.")
      .def_property_readonly("center", [](const Obstacle& o) { return array3(o.center); },
                             "Sphere centre / cylinder axis point (z unused) [m], (3,).")
      .def_property_readonly("radius", [](const Obstacle& o) { return o.radius; }, "Sphere / cylinder radius [m].")
      .def_property_readonly("min", [](const Obstacle& o) { return array3(o.min); }, "Box lower corner [m], (3,).")
      .def_property_readonly("max", [](const Obstacle& o) { return array3(o.max); }, "Box upper corner [m], (3,).")
      .def(
          "clearance", [](const Obstacle& o, py::object p, bool planar) { return clearance(o, vec3(p, "position"), planar); },
          py::arg("position"), py::arg("planar") = true,
          "Distance from position [x, y, z] to the obstacle [m], 0 inside; in the x-y plane when planar.")
      .def(
          "nearest_point", [](const Obstacle& o, py::object p, bool planar) { return array3(nearest_point(o, vec3(p, "position"), planar)); },
          py::arg("position"), py::arg("planar") = true, "The obstacle's point nearest to position [m], (3,).")
      .def("__repr__", &obstacle_repr);

  py::class_<sim::AgentSpec>(m, "AgentSpec", "One quadcopter of a scenario (immutable): start position, displacement d_i, controlled.")
      .def_property_readonly("position", [](const sim::AgentSpec& a) { return array3(a.position); }, "x_i(0) [m], (3,).")
      .def_property_readonly("displacement", [](const sim::AgentSpec& a) { return array3(a.displacement); },
                             "d_i [m], (3,) (Eq. 2: the formation is reached when x_i - d_i agree).")
      .def_property_readonly("controlled", [](const sim::AgentSpec& a) { return a.controlled; },
                             "False: hovers in place and still broadcasts (the anchor of Sec. 4.3).")
      .def("__repr__", [](const sim::AgentSpec& a) {
        return "AgentSpec(position=" + repr_vec(a.position) + ", displacement=" + repr_vec(a.displacement) +
               (a.controlled ? "" : ", controlled=False") + ")";
      });

  py::class_<PyScenario>(m, "Scenario", R"doc(
A scenario: quadcopters, formation, graph, obstacles, controller settings, noise, success
criterion (docs/scenario.md). Immutable: with_overrides() returns a changed copy.

Made by fmpc.load_scenario(path) or fmpc.parse_scenario(text); every key is checked as
`fmpc validate` checks it. Units: metres, seconds, m/s.
)doc")
      .def_property_readonly("name", [](const PyScenario& p) { return sc(p).name; }, "The scenario's name.")
      .def_property_readonly("source", [](const PyScenario& p) { return sc(p).source; }, "The file (or name) it was read from.")
      .def_property_readonly("seed", [](const PyScenario& p) { return sc(p).seed; }, "Noise seed.")
      .def_property_readonly("dt", [](const PyScenario& p) { return sc(p).dt; }, "Control period T [s].")
      .def_property_readonly("duration", [](const PyScenario& p) { return sc(p).duration; }, "Simulated time limit [s].")
      .def_property_readonly("steps", [](const PyScenario& p) { return sc(p).steps(); },
                             "Control steps after step 0: round(duration / dt).")
      .def_property_readonly("size", [](const PyScenario& p) { return sc(p).size(); }, "Number of quadcopters n.")
      .def_property_readonly("planar", [](const PyScenario& p) { return sc(p).planar(); },
                             "True when distances are measured in the x-y plane (controller.collision.plane: xy).")
      .def_property_readonly(
          "agents",
          [](PyScenario& p) {
            if (!p.agents_cache) {
              py::list l;
              for (const auto& a : sc(p).agents) l.append(py::cast(a));
              p.agents_cache = py::tuple(l);
            }
            return p.agents_cache;
          },
          "The quadcopters, a tuple of fmpc.AgentSpec (index = id).")
      .def_property_readonly(
          "obstacles",
          [](PyScenario& p) {
            if (!p.obstacles_cache) {
              py::list l;
              for (const auto& o : sc(p).obstacles) l.append(py::cast(o));
              p.obstacles_cache = py::tuple(l);
            }
            return p.obstacles_cache;
          },
          "The obstacles, a tuple of fmpc.Obstacle (the same tuple at every access: pass it to Controller.step).")
      .def_property_readonly(
          "positions",
          [](const PyScenario& p) {
            py::array_t<double> a({sc(p).size(), 3});
            for (int i = 0; i < sc(p).size(); ++i)
              for (int k = 0; k < 3; ++k) a.mutable_at(i, k) = sc(p).agents[static_cast<size_t>(i)].position[k];
            return a;
          },
          "Start positions x(0), (n, 3) [m] (a copy).")
      .def_property_readonly(
          "displacements",
          [](const PyScenario& p) {
            py::array_t<double> a({sc(p).size(), 3});
            for (int i = 0; i < sc(p).size(); ++i)
              for (int k = 0; k < 3; ++k) a.mutable_at(i, k) = sc(p).agents[static_cast<size_t>(i)].displacement[k];
            return a;
          },
          "Displacements d, (n, 3) [m] (a copy).")
      .def_property_readonly(
          "adjacency",
          [](const PyScenario& p) {
            const auto& A = sc(p).adjacency;
            py::array_t<int> a({A.rows(), A.cols()});
            for (int i = 0; i < A.rows(); ++i)
              for (int j = 0; j < A.cols(); ++j) a.mutable_at(i, j) = A(i, j);
            return a;
          },
          "(n, n) adjacency: [i, j] = 1 when i receives from j (j in N_i) (a copy).")
      .def_property_readonly("controller", [](const PyScenario& p) { return controller_dict(sc(p).controller); },
                             "The controller's settings as a dict of the `controller:` keys plus dt (a copy): what "
                             "fmpc.Controller takes.")
      .def_property_readonly("warnings", [](const PyScenario& p) { return py::tuple(py::cast(p.warnings)); },
                             "Warnings of the checks, one line each (also issued as UserWarning).")
      .def(
          "get", [](const PyScenario& p, const std::string& path) { return key_value(sc(p), path); }, py::arg("path"),
          "The value of the key at path (\"controller.collision.margin\", \"noise\", \"agents\"), resolved defaults "
          "included; a mapping as a dict.")
      .def(
          "to_dict", [](const PyScenario& p) { return key_value(sc(p), ""); },
          "Every key as a dict (the dynamics model's own keys only in to_yaml()); with_overrides() takes it back.")
      .def(
          "to_yaml", [](const PyScenario& p) { return sim::write_scenario(sc(p)); },
          "The resolved scenario as YAML, every key explicit: what `fmpc run` writes to scenario.yaml.")
      .def(
          "with_overrides",
          [](const PyScenario& p, py::object overrides) {
            const auto values = key_values(overrides, "");
            sim::Scenario s = sim::with_keys(sc(p), values, (sc(p).source.empty() ? "scenario" : sc(p).source) + " (overrides)");
            auto w = sim::validate_scenario(s);
            return make_scenario(std::move(s), std::move(w));
          },
          py::arg("overrides"), R"doc(
A copy with some keys changed, as a file would set them:
sc.with_overrides({"controller.collision.margin": 0.1, "seed": 3}). Keys are the scenario file's
paths (dotted, or nested dicts: {"controller": {"collision": {"margin": 0.1}}}); only those given
change, formulation first (it sets the defaults its siblings then override), a list (agents,
obstacles) or the graph replaces the whole. Every value is checked as a file's, then the whole
scenario. Raises fmpc.ScenarioError "<file> (overrides): <key.path>: <problem>".
)doc")
      .def(
          "neighbours", [](const PyScenario& p, int i) {
            if (i < 0 || i >= sc(p).size()) throw py::value_error("neighbours: no quadcopter " + std::to_string(i));
            return sc(p).neighbours(i);
          },
          py::arg("i"), "N_i: the ids quadcopter i receives from, increasing.")
      .def(
          "formation",
          [](const PyScenario& p, int i) {
            if (i < 0 || i >= sc(p).size()) throw py::value_error("formation: no quadcopter " + std::to_string(i));
            return sim::formation_data(sc(p), i, sim::scenario_references(sc(p)));
          },
          py::arg("i"), "What quadcopter i knows of the formation (fmpc.Formation), as the simulator builds it.")
      .def(
          "measurement_noise",
          [](const PyScenario& p, int step, int receiver, int sender) {
            if (step < 0 || receiver < 0 || sender < 0) throw py::value_error("measurement_noise: step and ids must not be negative");
            return array3(sim::measurement_noise(sc(p), step, receiver, sender));
          },
          py::arg("step"), py::arg("receiver"), py::arg("sender"), R"doc(
The noise the simulator adds to x_sender(k) when receiver measures it at step k (its message's
position and its sensed one) [m], (3,): noise.position_stddev * N(0, I), a pure function of
(seed, step, receiver, sender). Add it to pass the simulator's messages in a loop of your own.
)doc")
      .def("__repr__", [](const PyScenario& p) {
        return "<fmpc.Scenario '" + sc(p).name + "' from " + sc(p).source + ": " + std::to_string(sc(p).size()) +
               " quadcopters, " + std::to_string(sc(p).steps()) + " steps of " + fields::number_text(sc(p).dt) + " s>";
      });

  m.def(
      "load_scenario",
      [](py::object path) {
        const std::string file = py::str(py::module_::import("os").attr("fspath")(path)).cast<std::string>();
        std::vector<std::string> warnings;
        sim::Scenario s = sim::load_scenario(file, &warnings);
        return make_scenario(std::move(s), std::move(warnings));
      },
      py::arg("path"), R"doc(
Reads and checks a scenario file (docs/scenario.md) as `fmpc validate` does.
Raises fmpc.ScenarioError "file: key.path: problem" on bad input; warnings are issued as
UserWarning and kept in Scenario.warnings.
)doc");
  m.def(
      "parse_scenario",
      [](const std::string& text, const std::string& name) {
        std::vector<std::string> warnings;
        sim::Scenario s = sim::parse_scenario(text, name, &warnings);
        return make_scenario(std::move(s), std::move(warnings));
      },
      py::arg("text"), py::arg("name") = "inline.yaml",
      "load_scenario() from YAML text; name stands for the file in messages. Raises fmpc.ScenarioError.");
}

}  // namespace fmpc::python
