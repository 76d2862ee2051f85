#include "yaml_read.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <set>

namespace fmpc::sim::detail {

std::string format_number(double v) {
  if (std::isnan(v)) return ".nan";  // YAML's spellings of the special values
  if (std::isinf(v)) return v > 0 ? ".inf" : "-.inf";
  return fields::number_text(v);
}

int edit_distance(std::string_view a, std::string_view b) {
  std::vector<int> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = static_cast<int>(j);
  for (size_t i = 1; i <= a.size(); ++i) {
    int diag = row[0];
    row[0] = static_cast<int>(i);
    for (size_t j = 1; j <= b.size(); ++j) {
      const int up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

std::string closest(std::string_view word, const std::vector<std::string>& candidates) {
  std::string best;
  int best_d = std::numeric_limits<int>::max();
  for (const auto& c : candidates) {
    const int d = edit_distance(word, c);
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  const int limit = std::max(2, static_cast<int>(word.size()) / 3);
  return best_d <= limit ? best : std::string();
}

void Reader::fail(const std::string& path, const std::string& problem) const {
  throw ScenarioError(file_ + ": " + (path.empty() ? std::string() : path + ": ") + problem);
}

std::string Reader::describe(const YAML::Node& n) {
  if (!n.IsDefined() || n.IsNull()) return "nothing";
  if (n.IsSequence()) return "a list";
  if (n.IsMap()) return "a mapping";
  return "'" + n.Scalar() + "'";
}

void Reader::keys(const YAML::Node& node, const std::string& path, const std::vector<std::string>& known) const {
  if (!node.IsMap()) fail(path, "expected a mapping, got " + describe(node));
  std::set<std::string> seen;
  for (const auto& kv : node) {
    if (!kv.first.IsScalar()) fail(path, "keys must be names, got " + describe(kv.first));
    const std::string k = kv.first.Scalar();
    if (std::find(known.begin(), known.end(), k) == known.end()) {
      std::string msg = "unknown key '" + k + "'";
      const std::string s = closest(k, known);
      if (!s.empty()) msg += " (did you mean '" + s + "'?)";
      else {
        msg += " (known keys:";
        for (const auto& c : known) msg += " " + c;
        msg += ")";
      }
      fail(path, msg);
    }
    if (!seen.insert(k).second) fail(key(path, k), "given twice");
  }
}

YAML::Node Reader::required(const YAML::Node& map, const std::string& path, const std::string& k) const {
  const YAML::Node n = map[k];
  if (!n.IsDefined() || n.IsNull()) fail(key(path, k), "required key is missing");
  return n;
}

double Reader::number(const YAML::Node& n, const std::string& path, bool allow_infinity) const {
  if (!n.IsDefined() || !n.IsScalar()) fail(path, "expected a number, got " + describe(n));
  std::string s = n.Scalar();
  double v = 0.0;
  // YAML 1.2 spellings of the special values, then ordinary decimal numbers.
  std::string lower = s;
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
  if (lower == ".nan" || lower == "nan") {
    v = std::numeric_limits<double>::quiet_NaN();
  } else if (lower == ".inf" || lower == "+.inf" || lower == "inf" || lower == "+inf" || lower == "infinity") {
    v = std::numeric_limits<double>::infinity();
  } else if (lower == "-.inf" || lower == "-inf" || lower == "-infinity") {
    v = -std::numeric_limits<double>::infinity();
  } else {
    const char* b = s.data();
    const char* e = b + s.size();
    if (b != e && *b == '+') ++b;
    const auto r = std::from_chars(b, e, v);
    if (r.ec != std::errc() || r.ptr != e) fail(path, "expected a number, got '" + s + "'");
  }
  if (std::isnan(v)) fail(path, s + " is not a number (NaN)");
  if (std::isinf(v) && !(allow_infinity && v > 0)) fail(path, s + " must be finite");
  return v;
}

double Reader::positive(const YAML::Node& n, const std::string& path, bool allow_infinity) const {
  const double v = number(n, path, allow_infinity);
  if (!(v > 0.0)) fail(path, format_number(v) + " must be greater than 0");
  return v;
}

double Reader::non_negative(const YAML::Node& n, const std::string& path) const {
  const double v = number(n, path);
  if (!(v >= 0.0)) fail(path, format_number(v) + " must not be negative");
  return v;
}

long long Reader::integer(const YAML::Node& n, const std::string& path, long long lo, long long hi) const {
  if (!n.IsDefined() || !n.IsScalar()) fail(path, "expected an integer, got " + describe(n));
  const std::string& s = n.Scalar();
  long long v = 0;
  const char* b = s.data();
  const char* e = b + s.size();
  if (b != e && *b == '+') ++b;
  const auto r = std::from_chars(b, e, v);
  if (r.ec != std::errc() || r.ptr != e) fail(path, "expected an integer, got '" + s + "'");
  if (v < lo || v > hi)
    fail(path, s + " must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return v;
}

bool Reader::boolean(const YAML::Node& n, const std::string& path) const {
  if (n.IsDefined() && n.IsScalar()) {
    const std::string& s = n.Scalar();
    if (s == "true" || s == "True" || s == "TRUE") return true;
    if (s == "false" || s == "False" || s == "FALSE") return false;
  }
  fail(path, "expected true or false, got " + describe(n));
}

std::string Reader::text(const YAML::Node& n, const std::string& path) const {
  if (!n.IsDefined() || !n.IsScalar()) fail(path, "expected text, got " + describe(n));
  return n.Scalar();
}

std::string Reader::choice(const YAML::Node& n, const std::string& path, const std::vector<std::string>& options) const {
  const std::string s = text(n, path);
  if (std::find(options.begin(), options.end(), s) != options.end()) return s;
  std::string msg = "'" + s + "' is not one of";
  for (size_t i = 0; i < options.size(); ++i) msg += (i ? " | " : " ") + options[i];
  const std::string c = closest(s, options);
  if (!c.empty()) msg += " (did you mean '" + c + "'?)";
  fail(path, msg);
}

Eigen::VectorXd Reader::vector(const YAML::Node& n, const std::string& path, int size) const {
  if (!n.IsDefined() || !n.IsSequence() || static_cast<int>(n.size()) != size)
    fail(path, "expected a list of " + std::to_string(size) + " numbers, got " +
                   (n.IsSequence() ? "a list of " + std::to_string(n.size()) : describe(n)));
  Eigen::VectorXd v(size);
  for (int i = 0; i < size; ++i) v[i] = number(n[i], index(path, static_cast<size_t>(i)));
  return v;
}

Eigen::Vector3d Reader::vec3(const YAML::Node& n, const std::string& path) const {
  return vector(n, path, 3);
}

}  // namespace fmpc::sim::detail
