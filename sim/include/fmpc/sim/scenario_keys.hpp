// Every key of a scenario file in one list: the scenario's own (sim/src/scenario_keys.cpp) with
// the controller's (controller_fields(), mpc/) under `controller.`. The reader and the writer of
// scenario files, their checks and the key tables of docs/scenario.md all come from it.
#pragma once

#include <fmpc/mpc/fields.hpp>
#include <fmpc/sim/scenario.hpp>

#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace fmpc::sim {

//! One key of a scenario file (not inside a list): its full path, its description and its
//! member in a Scenario, either a member of its own or one of Scenario::controller.
struct ScenarioKey {
  std::string path;                                          //!< "controller.collision.margin"
  const fields::Info* info = nullptr;                        //!< info->key is below its table's root
  const fields::Field<Scenario>* own = nullptr;              //!< a member of Scenario, or
  const fields::Field<ControllerSettings>* controller = nullptr;  //!< a member of Scenario::controller

  fields::Ref ref(Scenario& s) const;
  fields::Ref member(const Scenario& s) const { return ref(const_cast<Scenario&>(s)); }  //!< for reading only
  bool has_member() const;
  void on_set(Scenario& s) const;
  bool active(const Scenario& s) const;
  //! The last part of the path, "margin", and the path of its mapping, "controller.collision".
  std::string_view name() const;
  std::string_view parent() const;
  //! The C++ member it maps to: "ControllerSettings::collision.margin".
  std::string field() const;
};

//! Every key outside the lists, parents before children, in the order files are written.
std::span<const ScenarioKey> scenario_keys();
//! The key at `path` (null if none).
const ScenarioKey* find_scenario_key(std::string_view path);

//! `scenario` with some keys set as a file sets them (the Python bindings' with_overrides and
//! settings dictionaries): `values` are (path, value as YAML) pairs, ("controller.collision.margin",
//! "0.1"), ("controller.collision", "{margin: 0.1}"), ("seed", "3"). Only the keys given change; a
//! mapping's keys are read as a file's (formulation before its siblings, workspace on when given,
//! none required); a list (agents, obstacles), the graph or dynamics replaces the whole. Each value
//! is checked as it enters; what needs the whole scenario is not (validate_scenario does it).
//! Throws ScenarioError "<source>: <path>: <problem>".
Scenario with_keys(Scenario scenario, std::span<const std::pair<std::string, std::string>> values, const std::string& source);
//! The keys of each quadcopter (agents[i].<key>) and of each obstacle (obstacles[k].<key>).
std::span<const fields::Field<AgentSpec>> agent_fields();
std::span<const fields::Field<Obstacle>> obstacle_fields();
//! The keys of each mission event (mission.events[e].<key>).
std::span<const fields::Field<MissionEvent>> event_fields();

//! The rules across a scenario's own keys (the controller's: controller_relations(), under
//! `controller.`): duration of at least one period, capacities that fit the graph, dt ==
//! controller.period.
std::span<const fields::Relation<Scenario>> scenario_relations();

//! The key tables of docs/scenario.md as markdown, one per section: "scenario" (the top level,
//! agents, graph, obstacles, noise, success, dynamics.model), "controller" (controller.*) and
//! "mission" (mission.*).
std::vector<std::string> key_table_sections();
std::string key_table(const std::string& section);
//! `markdown` with each generated table (between "<!-- keys: SECTION -->" and "<!-- end keys -->")
//! replaced by key_table(SECTION). Throws std::invalid_argument if a section has no such block.
std::string with_key_tables(const std::string& markdown);

}  // namespace fmpc::sim
