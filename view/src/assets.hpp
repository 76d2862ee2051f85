// The page's files, embedded into the library at build time (view/CMakeLists.txt): the HTML
// template viewer/src/replay.html and the script bundle esbuild makes of viewer/src/ and three.js.
#pragma once

#include <string_view>

namespace fmpc::view::detail {

std::string_view replay_template();  //!< viewer/src/replay.html
std::string_view replay_script();    //!< the bundle (three.js included), one classic script

}  // namespace fmpc::view::detail
