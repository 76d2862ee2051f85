// Where the source tree's resources (scripts/, scenarios/) are: $FMPC_SOURCE_DIR if set, else the
// source directory this library was built from.
#pragma once

#include <string>

namespace fmpc::sim {

//! `relative` under the source tree, e.g. source_path("scripts/plot.py").
std::string source_path(const std::string& relative);

}  // namespace fmpc::sim
