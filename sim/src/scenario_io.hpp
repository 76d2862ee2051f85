// Scenario files in and out, internal to sim/: the reader (scenario_read.cpp), the writer
// (scenario_write.cpp) and the checks (scenario.cpp) over the one key list of scenario_keys.hpp.
#pragma once

#include <fmpc/sim/scenario.hpp>
#include <fmpc/sim/scenario_keys.hpp>

#include "yaml_read.hpp"

#include <string>
#include <vector>

namespace fmpc::sim::detail {

//! Reads the scenario at `root`: every key is read and checked as it enters (its kind, range,
//! choices, required keys). What needs the whole scenario is check_whole()'s. Throws ScenarioError.
Scenario read_scenario(const YAML::Node& root, const std::string& file);

//! Reads one value of a key into its member, checking kind and range. Throws ScenarioError.
void read_value(const Reader& r, const YAML::Node& n, const std::string& path, const fields::Info& info,
                const fields::Ref& member);

//! The checks once every key is in, run once per scenario: the rules across keys (the
//! scenario's and the controller's), the graph's spanning tree, the dynamics model's own keys, the
//! start positions. Throws ScenarioError; returns warnings, one line each.
std::vector<std::string> check_whole(const Scenario& s);

//! A key's value as a file writes it ("0.05", ".inf", "[0, 0, 1]", "robust"), for the docs.
std::string value_text(const fields::Info& info, const fields::Ref& member);

//! The entry of an obstacle key ("type", "center", ...).
const fields::Field<Obstacle>& obstacle_field(std::string_view key);

//! The name of a choice key's value (an enum's index, or a text).
std::string choice_name(const fields::Info& info, const fields::Ref& member);

}  // namespace fmpc::sim::detail
