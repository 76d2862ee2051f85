// Settings as data (after Drake's one Serialize field list): a table of Field entries, one per
// key - its path, the member it maps to, kind, allowed range, unit, one-line meaning - that every
// front end reads instead of keeping its own list: the scenario reader and writer (sim/), the
// key tables of docs/scenario.md, validate(), later the Python bindings and with_overrides().
// The default of a key is the member's initial value (the struct's, as in Drake). No file format
// here: a front end reads a text or a number and hands it to the entry's member through Ref.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <variant>

namespace fmpc::fields {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

//! Allowed numbers: an interval with open or closed ends (an infinite end is no bound). A value
//! must be finite unless `infinite`, which also allows +inf ("no limit", written .inf).
struct Range {
  double lo = -kInf;
  double hi = kInf;
  bool lo_open = false;
  bool hi_open = false;
  bool infinite = false;
  //! "" if v is allowed, else what is wrong: "must be greater than 0", "must be in (0, 1]",
  //! "must be finite", "is not a number (NaN)".
  std::string problem(double v) const;
  //! The range for a reader: "> 0", ">= 0", "(0, 1]", "> 0 or .inf", "any" (finite).
  std::string text() const;
};

//! Allowed whole numbers: [lo, hi].
struct IntRange {
  long long lo = std::numeric_limits<long long>::min();
  long long hi = std::numeric_limits<long long>::max();
  std::string problem(long long v) const;  //!< "" or "must be in [lo, hi]"
  std::string text() const;                //!< "1..50", ">= 0"
};

inline constexpr Range kAnyFinite{};
inline constexpr Range kPositive{0.0, kInf, true};
inline constexpr Range kNonNegative{0.0, kInf};
inline constexpr Range kPositiveOrInfinite{0.0, kInf, true, false, true};

//! What a key holds, and so how a front end reads and writes it.
enum class Kind : std::uint8_t {
  kNumber,   //!< a double, within `range`
  kInteger,  //!< a whole number (int, std::uint64_t), within `ints`
  kFlag,     //!< true | false
  kChoice,   //!< one of `choices`: an enum class (IntRef, the names in declaration order) or a text
  kText,     //!< free text
  kVector,   //!< `size` numbers [x, y(, z)], each within `range`
  kBounds,   //!< [min, max], the same on every axis (min within min_range, max within max_range,
             //!< min < max), or a > 0 (within `range`) for [-a, a]
  kMapping,  //!< a group: the keys whose path continues this one's
  kList,     //!< a list of mappings (agents, obstacles), read by its front end's own code
  kShape,    //!< a shape of its own (graph), read by its front end's own code
};

//! Properties of a key beyond its kind (bits of Info::flags).
enum Flag : unsigned {
  kRequired = 1u << 0,        //!< must be given whenever its mapping is (at the top level: always)
  kScalarForm = 1u << 1,      //!< kMapping: a number stands for every required key of it (consensus_weight: 10)
  kFirst = 1u << 2,           //!< read before its siblings, which may then override what it set (formulation)
  kOffWhenInfinite = 1u << 3, //!< kBounds: infinite ends (the default) mean off: no rows, not written, not
                              //!< accepted in files (absent = off)
  kExtra = 1u << 4,           //!< ours, beyond the paper (docs: *extra*)
  kBlock = 1u << 5,           //!< kMapping: written one key a line (else on one line)
  kTopLevel = 1u << 6,        //!< a member of these settings that scenario files give at their top level (dt)
  kOnWhenGiven = 1u << 7,     //!< kFlag: true as soon as its mapping is given, unless given itself (workspace.enabled)
};

//! The description of one key, the same for every object it describes.
struct Info {
  std::string_view key{};           //!< path below the table's root, "collision.margin"
  std::string_view member{};        //!< the member it maps to, "collision.margin" ("" for a group)
  Kind kind = Kind::kNumber;
  std::string_view unit{};          //!< "m", "s", "m/s", "" if none
  std::string_view doc{};           //!< what it means, one line
  unsigned flags = 0;
  Range range{};                  //!< kNumber; each element of kVector; the scalar form of kBounds
  IntRange ints{};                //!< kInteger
  std::span<const std::string_view> choices{};  //!< kChoice, in enum order
  int size = 3;                   //!< kVector: 2 or 3 elements
  Range min_range{}, max_range{}; //!< kBounds: its two ends
  std::string_view default_text{};  //!< the docs' default when it is not the member's initial value
  bool has(Flag f) const { return (flags & f) != 0; }
};

//! A whole-number member (int, std::uint64_t, or an enum class as the index of its choice),
//! read and written as long long.
struct IntRef {
  void* member = nullptr;
  long long (*get)(const void*) = nullptr;
  void (*set)(void*, long long) = nullptr;
};
//! The two per-axis vectors of a kBounds key.
struct BoundsRef {
  Eigen::Vector3d* min = nullptr;
  Eigen::Vector3d* max = nullptr;
};
//! A key's member in one settings object.
using Ref = std::variant<std::monostate, double*, IntRef, bool*, std::string*, Eigen::Vector3d*, BoundsRef>;

inline Ref ref(double& v) { return &v; }
inline Ref ref(bool& v) { return &v; }
inline Ref ref(std::string& v) { return &v; }
inline Ref ref(Eigen::Vector3d& v) { return &v; }
template <class T>
  requires(std::is_integral_v<T> || std::is_enum_v<T>)
Ref ref(T& v) {
  return IntRef{&v, [](const void* p) { return static_cast<long long>(*static_cast<const T*>(p)); },
                [](void* p, long long x) { *static_cast<T*>(p) = static_cast<T>(x); }};
}
inline Ref ref(Eigen::Vector3d& min, Eigen::Vector3d& max) { return BoundsRef{&min, &max}; }

//! One key of settings type S: its description and its member.
template <class S>
struct Field {
  Info info;
  Ref (*ref)(S&) = nullptr;         //!< null for kMapping, kList, kShape
  void (*on_set)(S&) = nullptr;     //!< after a front end sets it (formulation: apply its defaults)
  bool (*active)(const S&) = nullptr;  //!< null: always; else read and checked only while true
  bool is_active(const S& s) const { return active == nullptr || active(s); }
  Ref member(const S& s) const { return ref(const_cast<S&>(s)); }  //!< for reading only
};

//! A rule across keys (E > D, Hu <= Hp): checked once every key of a mapping is in.
template <class S>
struct Relation {
  std::string_view key{};               //!< the key its message names
  std::string (*problem)(const S&);   //!< "" if it holds, else "<value> <problem>" naming the values
};

//! Shortest text that reads back to the same double ("0.1", "1e-09"); "nan", "inf", "-inf".
std::string number_text(double v);

//! The problem of a kBounds key's value min..max on one axis, or "": which end and what is
//! wrong ("must be less than maximum 3", "must be greater than 0").
struct BoundsProblem {
  const char* end = nullptr;  //!< "minimum", "maximum", or null if none
  double value = 0.0;
  std::string problem;
};
BoundsProblem bounds_problem(const Info& info, double min, double max);

//! Checks every active key of `object` (ranges, choices, bounds) and then every relation;
//! throws std::invalid_argument("<prefix><key>: <value> <problem>") at the first problem.
//! For settings built in code (ControllerSettings::validate()); files are checked as they are read.
template <class S>
void check(std::span<const Field<S>> fields, std::span<const Relation<S>> relations, const S& object,
           const std::string& prefix);

//! check() for one key: throws std::invalid_argument("<path>: <value> <problem>"); a vector's
//! element is named "<path>[i]", a bound's end "<path>: <value> (minimum) <problem>".
void check_member(const Info& info, const Ref& member, const std::string& path);

template <class S>
void check(std::span<const Field<S>> fields, std::span<const Relation<S>> relations, const S& object,
           const std::string& prefix) {
  for (const Field<S>& f : fields)
    if (f.ref != nullptr && f.is_active(object)) check_member(f.info, f.member(object), prefix + std::string(f.info.key));
  for (const Relation<S>& r : relations)
    if (const std::string p = r.problem(object); !p.empty()) throw std::invalid_argument(prefix + std::string(r.key) + ": " + p);
}

}  // namespace fmpc::fields
