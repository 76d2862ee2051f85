// A small command-line parser shared by the subcommands: positionals, --key VALUE options and
// --flags; anything not declared is an error naming it (std::invalid_argument, exit status 2).
#pragma once

#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace fmpc::app {

class ArgParser {
 public:
  //! options: names that take a value ("--out"); flags: names that do not ("--plot").
  ArgParser(const std::vector<std::string>& args, std::set<std::string> options, std::set<std::string> flags)
      : options_(std::move(options)), flags_(std::move(flags)) {
    for (size_t i = 0; i < args.size(); ++i) {
      const std::string& a = args[i];
      if (a.rfind("--", 0) == 0) {
        std::string key = a, value;
        const auto eq = a.find('=');
        if (eq != std::string::npos) {
          key = a.substr(0, eq);
          value = a.substr(eq + 1);
        }
        if (flags_.count(key)) {
          set_.insert(key);
        } else if (options_.count(key)) {
          if (eq == std::string::npos) {
            if (i + 1 >= args.size()) throw std::invalid_argument("option " + key + " needs a value");
            value = args[++i];
          }
          values_.push_back({key, value});
        } else {
          throw std::invalid_argument("unknown option '" + key + "'");
        }
      } else {
        positionals_.push_back(a);
      }
    }
  }
  const std::vector<std::string>& positionals() const { return positionals_; }
  bool flag(const std::string& name) const { return set_.count(name) > 0; }
  //! Last value given for an option, if any.
  std::optional<std::string> value(const std::string& name) const {
    std::optional<std::string> v;
    for (const auto& [k, val] : values_)
      if (k == name) v = val;
    return v;
  }
  //! Every value given for a repeatable option (for example --kill 1@5 --kill 2@7).
  std::vector<std::string> values(const std::string& name) const {
    std::vector<std::string> v;
    for (const auto& [k, val] : values_)
      if (k == name) v.push_back(val);
    return v;
  }
  double number(const std::string& name, double fallback) const {
    const auto v = value(name);
    if (!v) return fallback;
    try {
      size_t used = 0;
      const double d = std::stod(*v, &used);
      if (used != v->size()) throw std::invalid_argument("");
      return d;
    } catch (const std::exception&) {
      throw std::invalid_argument("option " + name + ": '" + *v + "' is not a number");
    }
  }
  long integer(const std::string& name, long fallback) const {
    const auto v = value(name);
    if (!v) return fallback;
    try {
      size_t used = 0;
      const long n = std::stol(*v, &used);
      if (used != v->size()) throw std::invalid_argument("");
      return n;
    } catch (const std::exception&) {
      throw std::invalid_argument("option " + name + ": '" + *v + "' is not an integer");
    }
  }

 private:
  std::set<std::string> options_, flags_, set_;
  std::vector<std::pair<std::string, std::string>> values_;
  std::vector<std::string> positionals_;
};

//! A comma-separated list of swarm sizes, each a whole number in [2, max] (`--agents 10,100,1000`).
inline std::vector<int> swarm_sizes(const std::string& flag, const std::string& list, int max) {
  std::vector<int> sizes;
  std::stringstream ss(list);
  for (std::string item; std::getline(ss, item, ',');) {
    size_t used = 0;
    int n = 0;
    try {
      n = std::stoi(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != item.size() || n < 2 || n > max)
      throw std::invalid_argument("option " + flag + ": '" + item + "' is not a swarm size in [2, " + std::to_string(max) + "]");
    sizes.push_back(n);
  }
  return sizes;
}

}  // namespace fmpc::app
