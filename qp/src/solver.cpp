// STUB: replaced by the dual active-set implementation (issue 2, qp helper).
#include <fmpc/qp/solver.hpp>
namespace fmpc::qp {
const char* to_string(Status s) {
  switch (s) {
    case Status::kOptimal: return "optimal";
    case Status::kInfeasible: return "infeasible";
    case Status::kIterationLimit: return "iteration_limit";
    case Status::kNonConvex: return "non_convex";
    case Status::kInvalidInput: return "invalid_input";
  }
  return "unknown";
}
}  // namespace fmpc::qp
