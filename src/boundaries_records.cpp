/// @file boundaries_records.cpp
/// The result file of `slipsweep boundaries` as a record schema (boundaries.hpp): one cell per
/// row of the sweep, the row's variable-length records in fixed slots with counts; its codec,
/// its summary and the setup (the grid, the rows, the map of each row).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <stdexcept>

#include "slipsweep/atlas.hpp"
#include "slipsweep/boundaries.hpp"
#include "boundaries_row.hpp"

namespace slipsweep {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::uint8_t kNone = 255;

constexpr const char* kBoundariesConventions =
    "SLIP point mass on a massless spring leg (docs/model.md of slipsweep " SLIPSWEEP_VERSION
    "): stability boundaries of the fixed points of the apex map along the sweep's last axis (docs/boundaries.md), "
    "one cell per row of the other axes; a row's boundaries, stable intervals and branch points in fixed slots "
    "along boundary, interval and branch_point, the unused slots NaN (255 for flags)";

// Field order of the schema (the codec's column order).
enum Field : std::size_t {
  kBCount, kICount, kPCount, kMapDim, kStrides, kSteps,                      // per row
  kValue, kKind, kHeight, kSpeed, kMultRe, kMultIm, kSide,                   // per boundary
  kLo, kHi, kLoKind, kHiKind,                                                // per interval
  kBranch, kParam, kPHeight, kPSpeed, kPMultRe, kPMultIm, kPStable, kBoundaryFields  // per branch point
};

std::vector<std::string> kind_flags() {
  std::vector<std::string> f;
  for (int k = 0; k <= static_cast<int>(BoundaryKind::range); ++k)
    f.emplace_back(boundary_kind_name(static_cast<BoundaryKind>(k)));
  return f;
}

/// The stored branch points of a row: all of them, or an even subsample with both ends.
std::vector<std::pair<std::size_t, const BranchPoint*>> stored_points(const RowBoundaries& r) {
  std::vector<std::pair<std::size_t, const BranchPoint*>> all;
  for (std::size_t b = 0; b < r.branches.size(); ++b)
    for (const BranchPoint& q : r.branches[b]) all.push_back({b, &q});
  if (all.size() <= kMaxRowBranchPoints) return all;
  std::vector<std::pair<std::size_t, const BranchPoint*>> kept;
  for (std::size_t i = 0; i < kMaxRowBranchPoints; ++i)
    kept.push_back(all[i * (all.size() - 1) / (kMaxRowBranchPoints - 1)]);
  return kept;
}

template <class T>
void put(Columns& c, std::size_t f, std::size_t i, T v) {
  std::memcpy(c.data[f].data() + i * sizeof(T), &v, sizeof v);
}

/// The summary of a boundaries file. Its units come in unit order (one row each), so that once
/// every row of a 2-axis grid is in, the existence limits follow from the rows' stable intervals
/// and the grid (solving trial rows: existence_limits): the summary of a complete file, of one
/// run, resumed or merged from shards alike, holds them.
class BoundaryTotals final : public RecordSummary {
 public:
  explicit BoundaryTotals(std::shared_ptr<const Sweep> grid) : grid_(std::move(grid)) {}
  void add(const Columns& unit) override {
    for (const RowBoundaries& r : boundary_rows(unit)) totals.add(r), has_stable_.push_back(!r.stable.empty());
  }
  std::string json() const override {
    std::string s = totals.json();
    if (!grid_ || grid_->axes.size() != 2 || has_stable_.size() != grid_->axes.front().values.size()) return s;
    s.pop_back();  // the closing brace
    return s + ", \"existence_limits\": " + existence_json(existence_limits(*grid_, has_stable_, 0)) + "}";
  }
  BoundarySummary totals;

 private:
  std::shared_ptr<const Sweep> grid_;
  std::vector<char> has_stable_;
};

}  // namespace

RecordSchema boundaries_schema(const Sweep& rows, const Axis& last) {
  (void)rows;
  RecordSchema s;
  const std::size_t bd = 0, iv = 1, bp = 2;
  s.dimensions = {{"boundary", kMaxRowBoundaries, "1", "index of the boundary of the row, by ascending value"},
                  {"interval", kMaxRowIntervals, "1", "index of the stable interval of the row, ascending"},
                  {"branch_point", kMaxRowBranchPoints, "1", "index of the stored branch point of the row"}};
  const auto field = [&](const char* name, FieldType type, std::string units, const char* long_name,
                         std::vector<std::size_t> dims, std::vector<std::string> flags = {}) {
    s.fields.push_back({name, type, std::move(units), long_name, std::move(flags), std::move(dims)});
  };
  using enum FieldType;
  const std::string pu = last.units.empty() ? "1" : last.units;
  const std::vector<std::string> kinds = kind_flags();
  field(kBoundariesCountField, u8, "1", "boundaries of the row (slots beyond boundary's size are not stored)", {});
  field("interval_count", u8, "1", "stable intervals of the row", {});
  field("branch_point_count", u32, "1", "points of the row's branches (at most branch_point's size stored)", {});
  field("map_dimension", u8, "1", "dimension of the row's apex map: 1 (P_E at fixed energy) or 2 (P(y, vx))", {});
  field("strides", u64, "1", "strides spent by the row's continuation", {});
  field("steps", u64, "1", "RK4 steps spent on the row (seeds and continuation)", {});
  field("value", f64, pu, "value of the last axis at the boundary", {bd});
  field("kind", u8, "1", "kind of the boundary", {bd}, kinds);
  field("apex_height", f64, "m", "apex height of the fixed point at the boundary", {bd});
  field("apex_speed", f64, "m s-1", "forward apex speed of the fixed point at the boundary", {bd});
  field("multiplier_real", f64, "1", "real part of the critical multiplier", {bd});
  field("multiplier_imag", f64, "1", "imaginary part of the critical multiplier", {bd});
  field("stable_side", u8, "1", "side of value on which the fixed point is stable", {bd}, {"below", "above"});
  field("stable_lo", f64, pu, "lower end of the stable interval", {iv});
  field("stable_hi", f64, pu, "upper end of the stable interval", {iv});
  field("stable_lo_kind", u8, "1", "kind of the interval's lower end", {iv}, kinds);
  field("stable_hi_kind", u8, "1", "kind of the interval's upper end", {iv}, kinds);
  field("branch", u8, "1", "index of the branch (within the row) of the point", {bp});
  field("branch_param", f64, pu, "value of the last axis at the branch point", {bp});
  field("branch_apex_height", f64, "m", "apex height of the fixed point", {bp});
  field("branch_apex_speed", f64, "m s-1", "forward apex speed of the fixed point", {bp});
  field("branch_multiplier_real", f64, "1", "real part of the monitored multiplier", {bp});
  field("branch_multiplier_imag", f64, "1", "imaginary part of the monitored multiplier", {bp});
  field("branch_stable", u8, "1", "stability of the fixed point", {bp}, {"unstable", "stable"});
  s.title_suffix = kBoundariesTitleSuffix;
  s.model_conventions = kBoundariesConventions;
  s.attributes = {{"kind", kBoundariesKind}, {"param", last.name}, {"param_units", last.units}};
  s.command = "boundaries";
  s.new_summary = [] { return std::make_unique<BoundaryTotals>(nullptr); };  // boundaries_setup adds the grid
  return s;
}

Columns boundary_columns(std::span<const RowBoundaries> rows) {
  Columns c;
  c.cells = rows.size();
  c.data.resize(kBoundaryFields);
  const auto size = [&](std::size_t f, std::size_t per, std::size_t bytes) { c.data[f].resize(rows.size() * per * bytes); };
  for (std::size_t f : {kBCount, kICount, kMapDim}) size(f, 1, 1);
  size(kPCount, 1, 4), size(kStrides, 1, 8), size(kSteps, 1, 8);
  for (std::size_t f : {kValue, kHeight, kSpeed, kMultRe, kMultIm}) size(f, kMaxRowBoundaries, 8);
  for (std::size_t f : {kKind, kSide}) size(f, kMaxRowBoundaries, 1);
  for (std::size_t f : {kLo, kHi}) size(f, kMaxRowIntervals, 8);
  for (std::size_t f : {kLoKind, kHiKind}) size(f, kMaxRowIntervals, 1);
  for (std::size_t f : {kParam, kPHeight, kPSpeed, kPMultRe, kPMultIm}) size(f, kMaxRowBranchPoints, 8);
  for (std::size_t f : {kBranch, kPStable}) size(f, kMaxRowBranchPoints, 1);
  for (std::size_t j = 0; j < rows.size(); ++j) {
    const RowBoundaries& r = rows[j];
    std::size_t points = 0;
    for (const auto& b : r.branches) points += b.size();
    put<std::uint8_t>(c, kBCount, j, static_cast<std::uint8_t>(std::min<std::size_t>(r.boundaries.size(), 254)));
    put<std::uint8_t>(c, kICount, j, static_cast<std::uint8_t>(std::min<std::size_t>(r.stable.size(), 254)));
    put<std::uint32_t>(c, kPCount, j, static_cast<std::uint32_t>(std::min<std::size_t>(points, 0xffffffffu)));
    put<std::uint8_t>(c, kMapDim, j, r.two_dimensional ? 2 : 1);
    put<std::uint64_t>(c, kStrides, j, r.strides);
    put<std::uint64_t>(c, kSteps, j, r.steps);
    for (std::size_t i = 0; i < kMaxRowBoundaries; ++i) {
      const std::size_t at = j * kMaxRowBoundaries + i;
      const bool has = i < r.boundaries.size();
      const Boundary b = has ? r.boundaries[i] : Boundary{kNaN, BoundaryKind::end, kNaN, kNaN, kNaN, kNaN, false};
      put(c, kValue, at, b.value), put(c, kHeight, at, b.apex_height), put(c, kSpeed, at, b.apex_speed);
      put(c, kMultRe, at, b.multiplier_real), put(c, kMultIm, at, b.multiplier_imag);
      put<std::uint8_t>(c, kKind, at, has ? static_cast<std::uint8_t>(b.kind) : kNone);
      put<std::uint8_t>(c, kSide, at, has ? (b.stable_above ? 1 : 0) : kNone);
    }
    for (std::size_t i = 0; i < kMaxRowIntervals; ++i) {
      const std::size_t at = j * kMaxRowIntervals + i;
      const bool has = i < r.stable.size();
      put(c, kLo, at, has ? r.stable[i].lo : kNaN), put(c, kHi, at, has ? r.stable[i].hi : kNaN);
      put<std::uint8_t>(c, kLoKind, at, has ? static_cast<std::uint8_t>(r.stable[i].lo_kind) : kNone);
      put<std::uint8_t>(c, kHiKind, at, has ? static_cast<std::uint8_t>(r.stable[i].hi_kind) : kNone);
    }
    const auto kept = stored_points(r);
    for (std::size_t i = 0; i < kMaxRowBranchPoints; ++i) {
      const std::size_t at = j * kMaxRowBranchPoints + i;
      const bool has = i < kept.size();
      const BranchPoint q = has ? *kept[i].second : BranchPoint{kNaN, kNaN, kNaN, kNaN, false, kNaN};
      put(c, kParam, at, q.param), put(c, kPHeight, at, q.apex_height), put(c, kPSpeed, at, q.apex_speed);
      put(c, kPMultRe, at, q.multiplier), put(c, kPMultIm, at, q.multiplier_imag);
      put<std::uint8_t>(c, kBranch, at, has ? static_cast<std::uint8_t>(std::min<std::size_t>(kept[i].first, 254)) : kNone);
      put<std::uint8_t>(c, kPStable, at, has ? (q.stable ? 1 : 0) : kNone);
    }
  }
  return c;
}

std::vector<RowBoundaries> boundary_rows(const Columns& c) {
  if (c.data.size() != kBoundaryFields) throw std::logic_error("boundary_rows: not boundaries columns");
  std::vector<RowBoundaries> rows(c.cells);
  for (std::size_t j = 0; j < c.cells; ++j) {
    RowBoundaries& r = rows[j];
    r.two_dimensional = c.at<std::uint8_t>(kMapDim, j) == 2;
    r.strides = c.at<std::uint64_t>(kStrides, j), r.steps = c.at<std::uint64_t>(kSteps, j);
    const std::size_t nb = std::min<std::size_t>(c.at<std::uint8_t>(kBCount, j), kMaxRowBoundaries);
    for (std::size_t i = 0; i < nb; ++i) {
      const std::size_t at = j * kMaxRowBoundaries + i;
      r.boundaries.push_back({c.at<double>(kValue, at), static_cast<BoundaryKind>(c.at<std::uint8_t>(kKind, at)),
                              c.at<double>(kHeight, at), c.at<double>(kSpeed, at), c.at<double>(kMultRe, at),
                              c.at<double>(kMultIm, at), c.at<std::uint8_t>(kSide, at) == 1});
    }
    const std::size_t ni = std::min<std::size_t>(c.at<std::uint8_t>(kICount, j), kMaxRowIntervals);
    for (std::size_t i = 0; i < ni; ++i) {
      const std::size_t at = j * kMaxRowIntervals + i;
      r.stable.push_back({c.at<double>(kLo, at), c.at<double>(kHi, at),
                          static_cast<BoundaryKind>(c.at<std::uint8_t>(kLoKind, at)),
                          static_cast<BoundaryKind>(c.at<std::uint8_t>(kHiKind, at))});
    }
    for (std::size_t i = 0; i < kMaxRowBranchPoints; ++i) {
      const std::size_t at = j * kMaxRowBranchPoints + i;
      const std::uint8_t b = c.at<std::uint8_t>(kBranch, at);
      if (b == kNone) break;
      if (r.branches.size() <= b) r.branches.resize(b + 1u);
      r.branches[b].push_back({c.at<double>(kParam, at), c.at<double>(kPHeight, at), c.at<double>(kPSpeed, at),
                               c.at<double>(kPMultRe, at), c.at<std::uint8_t>(kPStable, at) == 1,
                               c.at<double>(kPMultIm, at)});
    }
  }
  return rows;
}

void BoundarySummary::add(const RowBoundaries& r) {
  ++rows;
  stable_rows += !r.stable.empty();
  boundaries += r.boundaries.size();
  for (const Boundary& b : r.boundaries) ++by_kind[static_cast<std::size_t>(b.kind) % 6];
  strides += r.strides, rk4_steps += r.steps;
}

std::string existence_json(const std::vector<ExistenceLimit>& limits) {
  std::string s = "[";
  char b[160];
  for (std::size_t i = 0; i < limits.size(); ++i) {
    const ExistenceLimit& e = limits[i];
    std::snprintf(b, sizeof b, "%s{\"value\": %.17g, \"row_lo\": %.17g, \"row_hi\": %.17g, \"stable_above\": %s}",
                  i ? ", " : "", e.value, e.row_lo, e.row_hi, e.stable_above ? "true" : "false");
    s += b;
  }
  return s + "]";
}

std::string BoundarySummary::json() const {
  std::string s = "{\"rows\": " + std::to_string(rows) + ", \"rows_with_stable_interval\": " +
                  std::to_string(stable_rows) + ", \"boundaries\": " + std::to_string(boundaries) + ", \"by_kind\": {";
  for (int k = 0; k < 5; ++k)
    s += std::string(k ? ", " : "") + "\"" + boundary_kind_name(static_cast<BoundaryKind>(k)) +
         "\": " + std::to_string(by_kind[k]);
  return s + "}, \"strides\": " + std::to_string(strides) + ", \"rk4_steps\": " + std::to_string(rk4_steps) + "}";
}

BoundarySetup boundaries_setup(const Sweep& sweep) {
  BoundarySetup s;
  bool dropped = false;
  s.grid = atlas_sweep(sweep, dropped);
  const Sweep& grid = s.grid;
  if (grid.axes.empty()) throw InputError("boundaries: the sweep '" + sweep.name + "' has no axis to follow");
  const Axis& last = grid.axes.back();
  if (dropped && sweep.axes.back().param == Param::apex_height)
    throw InputError("boundaries: the last axis is apex_height, which does not change the apex map");
  if (last.values.size() < 2)
    throw InputError("boundaries: the last axis " + last.name + " has " + std::to_string(last.values.size()) +
                     " value; give it at least 2");
  if (!(std::abs(last.values.back() - last.values.front()) > 0))
    throw InputError("boundaries: the last axis " + last.name + " spans no range (its first and last values are equal)");
  const std::size_t n = last.values.size(), rows = grid.cell_count() / n;
  s.two_d.assign(rows, 0);  // the row's map: P(y, vx) (all cells with c or tau nonzero) or P_E
  for (std::size_t c = 0; c < grid.cell_count(); ++c) {
    const ModelParams p = grid.cell_params(c);
    const char d = p.c != 0.0 || p.tau != 0.0;
    if (c % n != 0 && d != s.two_d[c / n])
      throw InputError("boundaries: the row of cell " + std::to_string(c) +
                       " mixes cells with c = tau = 0 and cells with c or tau nonzero (the 1-D and the 2-D map): give " +
                       last.name + " a range on one side");
    s.two_d[c / n] = d;
  }
  s.rows = grid;
  s.rows.axes.pop_back();
  s.schema = boundaries_schema(s.rows, last);
  const auto grid_copy = std::make_shared<const Sweep>(s.grid);
  s.schema.new_summary = [grid_copy] { return std::make_unique<BoundaryTotals>(grid_copy); };
  return s;
}

}  // namespace slipsweep
