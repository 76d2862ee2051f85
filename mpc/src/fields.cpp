#include <fmpc/mpc/fields.hpp>

#include <charconv>
#include <cmath>

namespace fmpc::fields {

std::string number_text(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string Range::problem(double v) const {
  if (std::isnan(v)) return "is not a number (NaN)";
  if (std::isinf(v) && !(infinite && v > 0)) return "must be finite";
  const bool above = lo_open ? v > lo : v >= lo;
  const bool below = hi_open ? v < hi : v <= hi;
  if (above && below) return "";
  const bool has_lo = std::isfinite(lo), has_hi = std::isfinite(hi);
  if (has_lo && has_hi)
    return "must be in " + std::string(lo_open ? "(" : "[") + number_text(lo) + ", " + number_text(hi) + (hi_open ? ")" : "]");
  if (!above) {
    if (lo_open) return "must be greater than " + number_text(lo);
    return lo == 0.0 ? "must not be negative" : "must be at least " + number_text(lo);
  }
  return hi_open ? "must be less than " + number_text(hi) : "must be at most " + number_text(hi);
}

std::string Range::text() const {
  const bool has_lo = std::isfinite(lo), has_hi = std::isfinite(hi);
  std::string t;
  if (has_lo && has_hi)
    t = std::string(lo_open ? "(" : "[") + number_text(lo) + ", " + number_text(hi) + (hi_open ? ")" : "]");
  else if (has_lo)
    t = (lo_open ? "> " : ">= ") + number_text(lo);
  else if (has_hi)
    t = (hi_open ? "< " : "<= ") + number_text(hi);
  else
    t = "any";
  return infinite ? t + " or .inf" : t;
}

std::string IntRange::problem(long long v) const {
  if (v >= lo && v <= hi) return "";
  return "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
}

std::string IntRange::text() const {
  if (hi == std::numeric_limits<long long>::max()) return ">= " + std::to_string(lo);
  return std::to_string(lo) + ".." + std::to_string(hi);
}

BoundsProblem bounds_problem(const Info& info, double min, double max) {
  // Infinite ends mean "no limit" for keys that are off by default (acceleration_limit).
  const bool off_ok = info.has(kOffWhenInfinite);
  if (!(off_ok && min == -kInf))
    if (std::string p = info.min_range.problem(min); !p.empty()) return {"minimum", min, p};
  if (!(off_ok && max == kInf))
    if (std::string p = info.max_range.problem(max); !p.empty()) return {"maximum", max, p};
  if (!(min < max)) return {"minimum", min, "must be less than maximum " + number_text(max)};
  return {};
}

void check_member(const Info& info, const Ref& member, const std::string& path) {
  auto fail = [&](const std::string& at, const std::string& value, const std::string& problem) {
    throw std::invalid_argument(at + ": " + value + " " + problem);
  };
  switch (info.kind) {
    case Kind::kNumber: {
      const double v = *std::get<double*>(member);
      if (std::string p = info.range.problem(v); !p.empty()) fail(path, number_text(v), p);
      break;
    }
    case Kind::kChoice:
      if (const auto* text = std::get_if<std::string*>(&member)) {  // a choice kept as its name
        bool known = false;
        for (const auto c : info.choices) known = known || c == **text;
        if (!known) fail(path, "'" + **text + "'", "is not one of the choices");
        break;
      }
      [[fallthrough]];
    case Kind::kInteger: {
      const IntRef& r = std::get<IntRef>(member);
      const long long v = r.get(r.member);
      if (info.kind == Kind::kInteger) {
        if (std::string p = info.ints.problem(v); !p.empty()) fail(path, std::to_string(v), p);
      } else if (v < 0 || v >= static_cast<long long>(info.choices.size())) {
        fail(path, std::to_string(v), "is not one of the choices");
      }
      break;
    }
    case Kind::kVector: {
      const Eigen::Vector3d& v = *std::get<Eigen::Vector3d*>(member);
      for (int a = 0; a < info.size; ++a)
        if (std::string p = info.range.problem(v[a]); !p.empty())
          fail(path + "[" + std::to_string(a) + "]", number_text(v[a]), p);
      break;
    }
    case Kind::kBounds: {
      const BoundsRef& b = std::get<BoundsRef>(member);
      for (int a = 0; a < 3; ++a)
        if (const BoundsProblem p = bounds_problem(info, (*b.min)[a], (*b.max)[a]); p.end != nullptr)
          fail(path, number_text(p.value) + " (" + p.end + ")", p.problem);
      break;
    }
    case Kind::kFlag:
    case Kind::kText:
    case Kind::kMapping:
    case Kind::kList:
    case Kind::kShape:
      break;
  }
}

}  // namespace fmpc::fields
