// The QP exchange format (issue 4, section 2): one JSON object per line,
//   {"agent":i,"step":k,"n":n,"m":m,"H":[n*n row-major],"f":[n],"lb":[n],"ub":[n],
//    "A":[m*n row-major],"b":[m],"x":[n],"status":"..."}
// for   min 1/2 x'Hx + f'x  s.t.  lb <= x <= ub,  A x <= b.
// Reading: unknown keys are ignored, "name" is carried through; "agent", "step", "x" and
// "status" may be absent; null in lb / ub means unbounded on that side (-inf / +inf); with
// m = 0, "A" and "b" may be absent. Writing: infinite bounds are written as null, numbers with
// round-trip precision.
// Owns: the format. Uses: Eigen, nlohmann-json (privately). Target fmpc::qp_io.
#pragma once

#include <Eigen/Core>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

namespace fmpc::qp {

//! One QP of a file.
struct QpRecord {
  std::optional<std::string> name;  //!< free-form label, carried through
  std::optional<long> agent;        //!< id of the quadcopter that solved it
  std::optional<long> step;         //!< control step
  Eigen::MatrixXd H;                //!< (n x n)
  Eigen::VectorXd f;                //!< (n)
  Eigen::VectorXd lb, ub;           //!< (n), +-infinity for none
  Eigen::MatrixXd A;                //!< (m x n)
  Eigen::VectorXd b;                //!< (m)
  std::optional<Eigen::VectorXd> x; //!< (n) solution found by whoever wrote the file
  std::optional<std::string> status;
  int n() const { return static_cast<int>(H.rows()); }
  int m() const { return static_cast<int>(b.size()); }
};

//! One line of JSON (without the newline) for the QP given by its parts; x may be empty (absent).
std::string qp_to_json(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& f,
                       const Eigen::Ref<const Eigen::VectorXd>& lb, const Eigen::Ref<const Eigen::VectorXd>& ub,
                       const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& b,
                       const Eigen::Ref<const Eigen::VectorXd>& x, std::optional<long> agent = std::nullopt,
                       std::optional<long> step = std::nullopt, const std::string& status = "",
                       const std::string& name = "");
std::string qp_to_json(const QpRecord& record);
//! Writes qp_to_json(record) and a newline.
void write_qp(std::ostream& out, const QpRecord& record);

//! Parses one line. Throws std::invalid_argument "FILE:LINE: key 'K': what" on malformed input.
QpRecord parse_qp_line(const std::string& line, const std::string& file = "<input>", long line_no = 1);
//! Reads every non-empty line of a stream / file (errors name the file and line).
std::vector<QpRecord> read_qp_stream(std::istream& in, const std::string& file);
std::vector<QpRecord> read_qp_file(const std::string& path);

}  // namespace fmpc::qp
