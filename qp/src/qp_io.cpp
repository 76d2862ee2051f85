#include <fmpc/qp/qp_io.hpp>

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace fmpc::qp {
namespace {

using json = nlohmann::ordered_json;
constexpr double kInf = std::numeric_limits<double>::infinity();

json numbers(const double* data, Eigen::Index count, bool nulls_for_inf) {
  json a = json::array();
  a.get_ref<json::array_t&>().reserve(static_cast<size_t>(count));
  for (Eigen::Index i = 0; i < count; ++i) {
    const double v = data[i];
    if (nulls_for_inf && std::isinf(v)) a.push_back(nullptr);
    else a.push_back(v);
  }
  return a;
}
json row_major(const Eigen::Ref<const Eigen::MatrixXd>& M) {
  json a = json::array();
  a.get_ref<json::array_t&>().reserve(static_cast<size_t>(M.size()));
  for (Eigen::Index i = 0; i < M.rows(); ++i)
    for (Eigen::Index j = 0; j < M.cols(); ++j) a.push_back(M(i, j));
  return a;
}
json vec(const Eigen::Ref<const Eigen::VectorXd>& v, bool nulls_for_inf = false) {
  Eigen::VectorXd c = v;  // contiguous copy
  return numbers(c.data(), c.size(), nulls_for_inf);
}

struct Where {
  const std::string& file;
  long line;
  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw std::invalid_argument(file + ":" + std::to_string(line) + ": key '" + key + "': " + what);
  }
};

long get_int(const json& j, const char* key, const Where& w, bool required, long fallback = 0) {
  const auto it = j.find(key);
  if (it == j.end()) {
    if (required) w.fail(key, "missing");
    return fallback;
  }
  if (!it->is_number_integer()) w.fail(key, "expected an integer, got " + it->dump());
  return it->get<long>();
}

//! Reads exactly `count` numbers; null allowed (as null_value) if allow_null.
void get_numbers(const json& j, const char* key, long count, const std::string& size_text, const Where& w,
                 double* out, bool allow_null, double null_value) {
  const auto it = j.find(key);
  if (it == j.end()) w.fail(key, "missing (expected " + std::to_string(count) + " numbers, " + size_text + ")");
  if (!it->is_array()) w.fail(key, "expected an array of " + std::to_string(count) + " numbers");
  if (static_cast<long>(it->size()) != count)
    w.fail(key, "expected " + std::to_string(count) + " numbers (" + size_text + "), got " + std::to_string(it->size()));
  long i = 0;
  for (const json& v : *it) {
    if (v.is_number()) {
      out[i] = v.get<double>();
    } else if (v.is_null() && allow_null) {
      out[i] = null_value;
    } else {
      w.fail(key, "element " + std::to_string(i) + " is " + v.dump() + ", expected a number" +
                      (allow_null ? " or null" : ""));
    }
    ++i;
  }
}

}  // namespace

std::string qp_to_json(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& f,
                       const Eigen::Ref<const Eigen::VectorXd>& lb, const Eigen::Ref<const Eigen::VectorXd>& ub,
                       const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& b,
                       const Eigen::Ref<const Eigen::VectorXd>& x, std::optional<long> agent, std::optional<long> step,
                       const std::string& status, const std::string& name) {
  json j = json::object();
  if (!name.empty()) j["name"] = name;
  if (agent) j["agent"] = *agent;
  if (step) j["step"] = *step;
  j["n"] = H.rows();
  j["m"] = b.size();
  j["H"] = row_major(H);
  j["f"] = vec(f);
  j["lb"] = vec(lb, true);
  j["ub"] = vec(ub, true);
  j["A"] = b.size() > 0 ? row_major(A) : json::array();
  j["b"] = vec(b);
  if (x.size() > 0) j["x"] = vec(x);
  if (!status.empty()) j["status"] = status;
  return j.dump();
}

std::string qp_to_json(const QpRecord& r) {
  const Eigen::VectorXd none(0);
  return qp_to_json(r.H, r.f, r.lb, r.ub, r.A, r.b, r.x ? *r.x : none, r.agent, r.step, r.status.value_or(""),
                    r.name.value_or(""));
}

void write_qp(std::ostream& out, const QpRecord& record) { out << qp_to_json(record) << '\n'; }

QpRecord parse_qp_line(const std::string& line, const std::string& file, long line_no) {
  const Where w{file, line_no};
  json j;
  try {
    j = json::parse(line);
  } catch (const json::parse_error& e) {
    throw std::invalid_argument(file + ":" + std::to_string(line_no) + ": not valid JSON: " + e.what());
  }
  if (!j.is_object()) throw std::invalid_argument(file + ":" + std::to_string(line_no) + ": expected a JSON object");
  QpRecord r;
  if (const auto it = j.find("name"); it != j.end() && !it->is_null())
    r.name = it->is_string() ? it->get<std::string>() : it->dump();
  if (j.contains("agent")) r.agent = get_int(j, "agent", w, true);
  if (j.contains("step")) r.step = get_int(j, "step", w, true);
  const long n = get_int(j, "n", w, true);
  const long m = get_int(j, "m", w, true);
  if (n < 1) w.fail("n", "must be >= 1, got " + std::to_string(n));
  if (m < 0) w.fail("m", "must be >= 0, got " + std::to_string(m));
  const std::string nt = "n = " + std::to_string(n), mt = "m = " + std::to_string(m);
  // Row-major arrays into column-major matrices.
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Hr(n, n);
  get_numbers(j, "H", n * n, "n*n with " + nt, w, Hr.data(), false, 0.0);
  r.H = Hr;
  r.f.resize(n);
  get_numbers(j, "f", n, nt, w, r.f.data(), false, 0.0);
  r.lb.resize(n);
  r.ub.resize(n);
  get_numbers(j, "lb", n, nt, w, r.lb.data(), true, -kInf);
  get_numbers(j, "ub", n, nt, w, r.ub.data(), true, kInf);
  r.b.resize(m);
  r.A.resize(m, n);
  if (m > 0 || j.contains("A")) {
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Ar(m, n);
    get_numbers(j, "A", m * n, "m*n with " + mt + ", " + nt, w, Ar.data(), false, 0.0);
    r.A = Ar;
  }
  if (m > 0 || j.contains("b")) get_numbers(j, "b", m, mt, w, r.b.data(), false, 0.0);
  if (const auto it = j.find("x"); it != j.end() && !it->is_null()) {
    Eigen::VectorXd x(n);
    get_numbers(j, "x", n, nt, w, x.data(), false, 0.0);
    r.x = x;
  }
  if (const auto it = j.find("status"); it != j.end() && !it->is_null()) {
    if (!it->is_string()) w.fail("status", "expected a string, got " + it->dump());
    r.status = it->get<std::string>();
  }
  return r;
}

std::vector<QpRecord> read_qp_stream(std::istream& in, const std::string& file) {
  std::vector<QpRecord> out;
  std::string line;
  long no = 0;
  while (std::getline(in, line)) {
    ++no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    out.push_back(parse_qp_line(line, file, no));
  }
  return out;
}

std::vector<QpRecord> read_qp_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument(path + ": cannot open the QP file");
  return read_qp_stream(in, path);
}

}  // namespace fmpc::qp
