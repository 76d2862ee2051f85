#pragma once
// Emptiness of a bounded convex polygon {p : a_i' p <= b_i} by vertex enumeration: the cell
// certificate of the controller's fast path (Controller::Impl::certify_by_cells,
// docs/controller.md "Certificate, the cell of one predicted step").

#include <Eigen/Core>

#include <span>

namespace fmpc {

enum class PolygonVerdict {
  kNonempty,  //!< a vertex satisfies every row
  kEmpty,     //!< no vertex does, and no two rows are nearly parallel
  kUnsure,    //!< two rows are nearly parallel (|det| < 1e-6 |a_i| |a_j|): no verdict
};

//! The rows must bound the polygon (the caller includes a box). A bounded nonempty polygon has a
//! vertex, the intersection of two edge lines, so "no vertex satisfies every row" means empty. A
//! vertex counts as inside within 1e-9 relative (generous: a wrong "inside" only costs the
//! certificate). O(k^3) for k rows, no allocation, never throws.
PolygonVerdict polygon_verdict(std::span<const Eigen::Vector2d> a, std::span<const double> b);

}  // namespace fmpc
