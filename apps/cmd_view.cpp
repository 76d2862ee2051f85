// fmpc view DIR [--out FILE] [--plans auto|all|none]: the browser replay of a run folder (view/).
#include "args.hpp"
#include "commands.hpp"

#include <cstdio>
#include <stdexcept>

#if defined(FMPC_HAVE_VIEWER)
#include <fmpc/view/replay.hpp>
#endif

namespace fmpc::app {

int write_view(const std::string& dir, const std::string& out, const std::string& plans) {
#if defined(FMPC_HAVE_VIEWER)
  view::ReplayOptions o;
  o.plans = plans;
  const view::ReplayReport r = view::write_replay(dir, out, o);
  std::printf("view       %s (%.1f MB, data %.1f MB; plans %s)\n", out.c_str(), static_cast<double>(r.bytes) / 1e6,
              static_cast<double>(r.data_bytes) / 1e6, r.plans_included ? "included" : r.plans_note.c_str());
  return 0;
#else
  (void)dir, (void)out, (void)plans;
  throw std::runtime_error("this fmpc was built without the viewer (FMPC_WITH_VIEWER=OFF)");
#endif
}

int cmd_view(const Args& args) {
  const ArgParser p(args, {"--out", "--plans"}, {});
  if (p.positionals().size() != 1) throw std::invalid_argument("expected exactly one run folder");
  const std::string dir = p.positionals()[0];
  const std::string plans = p.value("--plans").value_or("auto");
  if (plans != "auto" && plans != "all" && plans != "none")
    throw std::invalid_argument("option --plans: '" + plans + "' is not one of auto, all, none");
  return write_view(dir, p.value("--out").value_or(dir + "/replay.html"), plans);
}

}  // namespace fmpc::app
