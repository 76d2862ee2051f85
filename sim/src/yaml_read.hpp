// Small typed readers over yaml-cpp nodes that report "file: key.path: problem" (internal to sim/).
#pragma once

#include <fmpc/sim/scenario.hpp>

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <initializer_list>
#include <string>
#include <string_view>
#include <vector>

namespace fmpc::sim::detail {

//! Shortest decimal text that reads back to the same double ("0.1", "1e-09", ".inf").
std::string format_number(double v);
//! Levenshtein distance, for "did you mean" suggestions.
int edit_distance(std::string_view a, std::string_view b);
//! The closest candidate within a small edit distance, or "".
std::string closest(std::string_view word, const std::vector<std::string>& candidates);

class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}
  const std::string& file() const { return file_; }

  [[noreturn]] void fail(const std::string& path, const std::string& problem) const;

  //! Checks that `node` is a mapping whose keys are all in `known` (unknown: suggestion), no duplicates.
  void keys(const YAML::Node& node, const std::string& path, const std::vector<std::string>& known) const;
  //! node[key] must exist.
  YAML::Node required(const YAML::Node& map, const std::string& path, const std::string& key) const;

  double number(const YAML::Node& n, const std::string& path, bool allow_infinity = false) const;
  double positive(const YAML::Node& n, const std::string& path, bool allow_infinity = false) const;
  double non_negative(const YAML::Node& n, const std::string& path) const;
  long long integer(const YAML::Node& n, const std::string& path, long long lo, long long hi) const;
  bool boolean(const YAML::Node& n, const std::string& path) const;
  std::string text(const YAML::Node& n, const std::string& path) const;
  //! One of `options`, with a suggestion when it is close to one.
  std::string choice(const YAML::Node& n, const std::string& path, const std::vector<std::string>& options) const;
  //! A list of exactly `size` finite numbers.
  Eigen::VectorXd vector(const YAML::Node& n, const std::string& path, int size) const;
  Eigen::Vector3d vec3(const YAML::Node& n, const std::string& path) const;

  static std::string key(const std::string& path, const std::string& k) { return path.empty() ? k : path + "." + k; }
  static std::string index(const std::string& path, size_t i) { return path + "[" + std::to_string(i) + "]"; }
  //! How a node looks, for messages: its scalar text, "a list", "a mapping" or "nothing".
  static std::string describe(const YAML::Node& n);

 private:
  std::string file_;
};

}  // namespace fmpc::sim::detail
