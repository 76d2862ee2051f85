// Embeds the page's files (paths from view/CMakeLists.txt) with the assembler's .incbin: the
// files are read when this object is compiled, and CMake recompiles it when they change.
#include "assets.hpp"

#define FMPC_INCBIN(name, file)                                   \
  __asm__(".section .rodata\n"                                    \
          ".global " #name "_begin\n" #name "_begin:\n"           \
          ".incbin \"" file "\"\n"                                \
          ".global " #name "_end\n" #name "_end:\n"               \
          ".byte 0\n"                                             \
          ".previous\n");                                         \
  extern "C" const char name##_begin[];                           \
  extern "C" const char name##_end[];

// FMPC_VIEW_TEMPLATE, FMPC_VIEW_SCRIPT: string literals, the absolute paths of the two files.
FMPC_INCBIN(fmpc_view_template, FMPC_VIEW_TEMPLATE)
FMPC_INCBIN(fmpc_view_script, FMPC_VIEW_SCRIPT)

namespace fmpc::view::detail {

std::string_view replay_template() {
  return {fmpc_view_template_begin, static_cast<std::size_t>(fmpc_view_template_end - fmpc_view_template_begin)};
}
std::string_view replay_script() {
  return {fmpc_view_script_begin, static_cast<std::size_t>(fmpc_view_script_end - fmpc_view_script_begin)};
}

}  // namespace fmpc::view::detail
