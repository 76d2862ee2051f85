// Remembered active sets (issue 4): the final active set of each step in terms that survive a
// step (family, group, predicted step, position in the group; variables; slack of a group),
// mapped onto a later step's rows, and tried first: by the solver's own check of a guessed set
// (qp::Solver::set_warm_start) or, for plain QPs, by qp::WorkingSet with our factor of H.
#include "impl.hpp"

#include <cmath>

namespace fmpc {

using namespace controller;

ActiveMemory& Controller::Impl::memory_slot(bool relaxed) {
  ActiveMemory* slot = &memory[relaxed ? kWarmHistory : 0];
  for (int k = 0; k < kWarmHistory; ++k) {
    ActiveMemory& mem = memory[(relaxed ? kWarmHistory : 0) + k];
    if (!mem.valid || mem.age > slot->age) slot = &mem;
  }
  return *slot;
}

// A fresh memory slot for this step's final active set (entries to be filled by the caller).
ActiveMemory& Controller::Impl::begin_memory(bool relaxed) {
  ActiveMemory& slot = memory_slot(relaxed);
  slot.valid = true;
  slot.relaxed = relaxed;
  slot.age = 0;
  slot.unconstrained = Uunc;
  slot.entries.clear();
  return slot;
}

// Records the active set of the solver's solution used this step.
void Controller::Impl::remember_active(bool relaxed) {
  ActiveMemory* slot = &begin_memory(relaxed);
  for (const qp::ActiveConstraint& c : solver.active_set()) {
    if (slot->entries.size() == slot->entries.capacity()) break;
    MemoryEntry e;
    if (c.kind == qp::ActiveConstraint::Kind::kRow) {
      if (c.index >= m_sel) continue;
      e = memory_entry(sel_kind[c.index], sel_index[c.index], sel_group[c.index]);
    } else if (c.index < n) {
      e.type = c.kind == qp::ActiveConstraint::Kind::kLower ? MemoryEntry::Type::kLower : MemoryEntry::Type::kUpper;
      e.index = c.index;
    } else {
      if (c.kind != qp::ActiveConstraint::Kind::kLower || c.index - n >= n_slots) continue;
      e.type = MemoryEntry::Type::kSlackLower;
      e.index = group_of_slot[c.index - n];
      if (e.index < 0) continue;
    }
    slot->entries.push_back(e);
  }
}

// A row of this step as a memory entry (family, index, group and, for plane rows and
// connectivity faces, where it sits in the horizon), to be found again at a later step.
MemoryEntry Controller::Impl::memory_entry(RowKind kind, int index, int group) const {
  MemoryEntry e;
  e.type = MemoryEntry::Type::kRow;
  e.kind = kind;
  e.index = index;
  e.group = group;
  if (is_plane_row(kind)) {
    const StepRow& r = rows[index];
    e.t = r.t;
    e.sub = r.sub;
    e.stride = 1;
    for (int k = index + 1; k < n_rows && rows[k].group == r.group && rows[k].t == r.t; ++k) ++e.stride;
    e.stride += r.sub;
  } else if (kind == RowKind::kFace) {
    e.t = conn[index / kNormals].t;
    e.sub = index % kNormals;
  }
  return e;
}

// The index of the row of this step that corresponds to a remembered one `shift` steps later in
// the horizon (its step t - shift), or -1.
int Controller::Impl::find_entry(const MemoryEntry& e, int shift) const {
  if (is_plane_row(e.kind)) {
    const int t = e.t - shift;
    const int i = e.index - shift * e.stride;
    if (t >= 0 && i >= 0 && i < n_rows && rows[i].group == e.group && rows[i].t == t && rows[i].sub == e.sub) return i;
    return -1;
  }
  switch (e.kind) {
    case RowKind::kAveraged: return e.index < n_exp && exp_group[e.index] == e.group ? e.index : -1;
    case RowKind::kRate: {
      // Rate rows are fixed at setup, ordered by input step: the same axis and sign on the input
      // `shift` steps earlier.
      const auto& rate = model.rate;
      const int count = static_cast<int>(rate.size());
      if (e.index >= count) return -1;
      const int i = e.index - shift * (count / hu);
      return i >= 0 && rate[i].axis == rate[e.index].axis && rate[i].sign == rate[e.index].sign ? i : -1;
    }
    default: {
      const int b = e.index / kNormals - shift;
      if (b >= 0 && b < n_conn && conn[b].group == e.group && conn[b].t == e.t - shift) return b * kNormals + e.sub;
      return -1;
    }
  }
}

// The row of this step that corresponds to a remembered one `shift` steps later in the horizon,
// selected for the solver; returns its position in the selection or -1.
int Controller::Impl::map_entry(const MemoryEntry& e, int shift, bool relaxed) {
  const int index = find_entry(e, shift);
  if (index < 0) return -1;
  select(e.kind, index, e.group);
  const int pos = selected(e.kind, index) - 1;
  if (pos >= 0 && relaxed) assign_slot(pos, e.group);
  return pos;
}

// Warm start: the remembered active set of the earlier step whose unconstrained optimum is nearest
// to this one, shifted by kWarmShift steps per step of age, mapped onto this step's rows and
// variables and given to the solver as its first working set. Any guess is safe: the solver drops
// what does not belong and adds what is missing (the optimum is the same).
void Controller::Impl::propose_guess(bool relaxed) {
  guess_pending = false;
  const ActiveMemory* best = nullptr;
  double best_distance = kInf;
  for (const auto& mem : memory) {
    if (!mem.valid || mem.relaxed != relaxed || mem.age > kWarmHistory) continue;
    if (!relaxed && static_cast<int>(mem.entries.size()) < kPlainGuessMin) continue;  // small plain sets: our check only
    const double dist = (mem.unconstrained - Uunc).squaredNorm();
    if (dist < best_distance) {
      best_distance = dist;
      best = &mem;
    }
  }
  warm_guess.clear();
  if (!best) return;
  const int shift = kWarmShift * best->age;
  for (const MemoryEntry& e : best->entries) {
    switch (e.type) {
      case MemoryEntry::Type::kRow: {
        const int pos = map_entry(e, shift, relaxed);
        if (pos >= 0) warm_guess.push_back({qp::ActiveConstraint::Kind::kRow, pos});
        break;
      }
      case MemoryEntry::Type::kLower:
      case MemoryEntry::Type::kUpper: {
        const int i = e.index - 3 * shift;
        if (i >= 0)
          warm_guess.push_back({e.type == MemoryEntry::Type::kLower ? qp::ActiveConstraint::Kind::kLower
                                                                    : qp::ActiveConstraint::Kind::kUpper, i});
        break;
      }
      case MemoryEntry::Type::kSlackLower:
        if (relaxed && slot_of_group[e.index] >= 0)
          warm_guess.push_back({qp::ActiveConstraint::Kind::kLower, n + slot_of_group[e.index]});
        break;
    }
  }
  solver.set_warm_start(warm_guess);
}

bool Controller::Impl::plain_guess_available(int min_size) const {
  for (const auto& mem : memory)
    if (mem.valid && !mem.relaxed && mem.age <= kWarmHistory && static_cast<int>(mem.entries.size()) >= min_size)
      return true;
  return false;
}

bool Controller::Impl::recently_relaxed() const {
  for (const auto& mem : memory)
    if (mem.valid && mem.relaxed && mem.age <= kWarmHistory) return true;
  return false;
}

// The plain QP from the remembered active set of a recent step, with our own Cholesky factor of H
// and no solver: qp::WorkingSet on this step's candidate rows (a qp::RowSource: normals on demand,
// the check on predicted positions, only the most violated face of a polytope outside its
// inscribed ball). Its tolerances (qp::Settings: rows and bounds 1e-10 (1 + |b|), faces
// 1e-10 (1 + h), multipliers 1e-9 (1 + max |y|)) are stricter than the solver's acceptance, so the
// answer is the plain path's to rounding. False if no remembered plain set, or the rounds fail:
// the solver decides (only X has changed then, and every later path overwrites it).
bool Controller::Impl::solve_remembered_plain(int& iterations) {
  const ActiveMemory* best = nullptr;
  double best_distance = kInf;
  for (const auto& mem : memory) {
    if (!mem.valid || mem.relaxed || mem.age > kWarmHistory) continue;
    const double dist = (mem.unconstrained - Uunc).squaredNorm();
    if (dist < best_distance) {
      best_distance = dist;
      best = &mem;
    }
  }
  if (!best) return false;
  warm_guess.clear();
  const int shift = kWarmShift * best->age;
  for (const MemoryEntry& e : best->entries) {
    if (e.type == MemoryEntry::Type::kRow) {
      const int index = find_entry(e, shift);
      if (index >= 0) warm_guess.push_back({qp::ActiveConstraint::Kind::kRow, row_id(e.kind, index)});
    } else if (e.type == MemoryEntry::Type::kLower || e.type == MemoryEntry::Type::kUpper) {
      warm_guess.push_back({e.type == MemoryEntry::Type::kLower ? qp::ActiveConstraint::Kind::kLower
                                                                : qp::ActiveConstraint::Kind::kUpper, e.index - 3 * shift});
    }
  }
  // This step's candidate rows, as the routine sees them.
  struct Rows final : qp::RowSource {
    explicit Rows(Impl& impl) : m(impl) {}
    double normal(int row, double* a) override { return m.dense_normal_to(id_kind(row), id_index(row), a); }
    void violated(const double* x, double tolerance, qp::RowVisitor& visit) override {
      const Eigen::Map<const Eigen::VectorXd> u(x, m.n);
      m.hz.positions(m.x0_cache, u, m.X);
      m.remembered_violations(u, tolerance, visit);
    }
    Impl& m;
  } source(*this);
  if (!working_set.solve(Lh.data(), n, Lh_inv.data(), n, Uunc.data(), lb.data(), ub.data(), source, warm_guess,
                         qp_settings))
    return false;
  iterations += working_set.changes();
  U = Eigen::Map<const Eigen::VectorXd>(working_set.x(), n);
  // Remember this set for the next step (as remember_active does for the solver's).
  ActiveMemory* slot = &begin_memory(false);
  for (const qp::ActiveConstraint& c : working_set.members()) {
    if (slot->entries.size() == slot->entries.capacity()) break;
    MemoryEntry e;
    if (c.kind != qp::ActiveConstraint::Kind::kRow) {
      e.type = c.kind == qp::ActiveConstraint::Kind::kLower ? MemoryEntry::Type::kLower : MemoryEntry::Type::kUpper;
      e.index = c.index;
    } else {
      const RowKind kind = id_kind(c.index);
      const int index = id_index(c.index);
      e = memory_entry(kind, index, row_group(kind, index));
    }
    slot->entries.push_back(e);
  }
  return true;
}

}  // namespace fmpc
