/// @file records.cpp
/// The two record schemas (records.hpp, atlas.hpp) and their codecs: basin results from the
/// field table of fields.hpp, the stability atlas from FixedPointResult through Atlas::set.

#include "slipsweep/records.hpp"

#include <algorithm>
#include <stdexcept>

#include "slipsweep/atlas.hpp"
#include "slipsweep/output.hpp"

namespace slipsweep {

// --- RecordSchema ------------------------------------------------------------------------------

std::size_t RecordSchema::values_per_cell(std::size_t f) const {
  std::size_t n = 1;
  for (std::size_t d : fields.at(f).dims) n *= dimensions.at(d).size;
  return n;
}

std::size_t RecordSchema::bytes_per_cell() const {
  std::size_t n = 0;
  for (std::size_t f = 0; f < fields.size(); ++f) n += values_per_cell(f) * field_bytes(fields[f].type);
  return n;
}

Columns RecordSchema::columns(std::size_t cells) const {
  Columns c;
  c.cells = cells;
  c.data.resize(fields.size());
  for (std::size_t f = 0; f < fields.size(); ++f)
    c.data[f].assign(cells * values_per_cell(f) * field_bytes(fields[f].type), 0);
  return c;
}

std::string RecordSchema::kind() const {
  for (const auto& [name, value] : attributes)
    if (name == "kind") return value;
  return "";
}

bool RecordSchema::has_field(std::string_view name) const {
  return std::any_of(fields.begin(), fields.end(), [&](const RecordField& f) { return f.name == name; });
}

// --- basin results -----------------------------------------------------------------------------

namespace {

constexpr const char* kBasinConventions =
    "SLIP point mass on a massless spring leg (docs/model.md of slipsweep " SLIPSWEEP_VERSION
    "): gamma_td from vertical with the foot ahead (+x); stance state relative to the foot; apex = vertex of "
    "the flight parabola; energy = m v^2/2 + m g y + k (l-l0)^2/2; outcome/reason as CF flags";

RecordSchema make_basin_schema() {
  RecordSchema s;
  for (const FieldInfo& info : kFields) {
    RecordField f;
    f.name = info.name;
    f.type = info.type;
    f.units = info.units;
    f.long_name = info.long_name;
    for (std::string_view flag : info.flags) f.flags.emplace_back(flag);
    s.fields.push_back(std::move(f));
  }
  s.model_conventions = kBasinConventions;
  s.command = "run";
  s.new_summary = [] { return std::make_unique<BasinSummary>(); };
  return s;
}

}  // namespace

const RecordSchema& basin_schema() {
  static const RecordSchema schema = make_basin_schema();
  return schema;
}

Columns basin_columns(std::span<const RunResult> results) {
  const std::size_t n = results.size();
  Columns c;
  c.cells = n;
  c.data.resize(kFields.size());
  std::size_t i = 0;
  for_each_field([&](const FieldInfo&, auto access) {
    using Access = decltype(access);
    using Stored = typename Access::Stored;
    std::vector<unsigned char>& col = c.data[i++];
    col.resize(n * sizeof(Stored));
    for (std::size_t j = 0; j < n; ++j) {
      const Stored v = Access::get(results[j]);
      std::memcpy(&col[j * sizeof(Stored)], &v, sizeof v);
    }
  });
  return c;
}

void basin_records(const Columns& columns, std::vector<RunResult>& results) {
  const std::size_t n = columns.cells;
  if (columns.data.size() != kFields.size()) throw std::logic_error("basin_records: not basin columns");
  results.assign(n, RunResult{});
  std::size_t i = 0;
  for_each_field([&](const FieldInfo&, auto access) {
    using Access = decltype(access);
    using Stored = typename Access::Stored;
    const std::size_t f = i++;
    if (columns.data[f].size() != n * sizeof(Stored)) throw std::logic_error("basin_records: column size");
    for (std::size_t j = 0; j < n; ++j) Access::set(results[j], columns.at<Stored>(f, j));
  });
}

void BasinSummary::add(const Columns& unit) {
  constexpr auto outcome = static_cast<std::size_t>(FieldId::outcome);
  constexpr auto steps = static_cast<std::size_t>(FieldId::steps);
  for (std::size_t j = 0; j < unit.cells; ++j) {
    RunResult r;
    r.outcome = static_cast<Outcome>(unit.at<std::uint8_t>(outcome, j));
    r.steps = unit.at<std::uint64_t>(steps, j);
    totals.add(r);
  }
}

std::string BasinSummary::json() const { return summary_json(totals); }

// --- the stability atlas -----------------------------------------------------------------------

namespace {

constexpr const char* kAtlasConventions =
    "SLIP point mass on a massless spring leg (docs/model.md of slipsweep " SLIPSWEEP_VERSION
    "): fixed points of the apex return map, the 1-D map P_E(y) at the cell's energy for c = tau = 0 "
    "(one multiplier P_E', the second NaN), else the 2-D map P(y, vx) (two eigenvalues of DP); "
    "stable when every multiplier has modulus < 1";

template <class T>
void copy_column(std::vector<unsigned char>& col, const std::vector<T>& v) {
  col.resize(v.size() * sizeof(T));
  if (!v.empty()) std::memcpy(col.data(), v.data(), col.size());
}
template <class T>
void copy_back(std::vector<T>& v, const std::vector<unsigned char>& col) {
  if (col.size() != v.size() * sizeof(T)) throw std::logic_error("atlas columns: wrong column size");
  if (!v.empty()) std::memcpy(v.data(), col.data(), col.size());
}

}  // namespace

RecordSchema atlas_schema(const Sweep& grid, bool dropped_apex_height) {
  RecordSchema s;
  const std::size_t fp = 0, mu = 1;
  s.dimensions = {{"fixed_point", grid.fixed_points.max_fixed_points, "1",
                   "index of the fixed point, by ascending apex height"},
                  {"multiplier", 2, "1", "index of the multiplier, by descending modulus"}};
  const std::vector<std::size_t> dims_of[] = {{}, {fp}, {fp, mu}};  // by AtlasShape
  for (const AtlasFieldInfo& info : kAtlasFields) {
    RecordField f{std::string(info.name), info.type, std::string(info.units), std::string(info.long_name), {},
                  dims_of[static_cast<std::size_t>(info.shape)]};
    for (std::string_view flag : info.flags) f.flags.emplace_back(flag);
    s.fields.push_back(std::move(f));
  }
  s.title_suffix = kAtlasTitleSuffix;
  s.model_conventions = kAtlasConventions;
  s.attributes = {{"kind", kAtlasKind},
                  {"fixed_point_options", fixed_point_options_json(grid.fixed_points)},
                  {"dropped_axes", dropped_apex_height ? "apex_height" : ""}};
  s.command = "fixedpoints";
  const std::size_t kept = grid.fixed_points.max_fixed_points;
  s.new_summary = [kept] { return std::make_unique<AtlasTotals>(kept); };
  return s;
}

AtlasSetup atlas_setup(const Sweep& sweep) {
  AtlasSetup a;
  a.grid = atlas_sweep(sweep, a.dropped);
  a.schema = atlas_schema(a.grid, a.dropped);
  return a;
}

Columns atlas_columns(std::span<const FixedPointResult> results, std::size_t kept) {
  Atlas a(results.size(), kept);
  for (std::size_t j = 0; j < results.size(); ++j) a.set(j, results[j]);
  Columns c;
  c.cells = results.size();
  a.for_each_column([&](const auto& column) { copy_column(c.data.emplace_back(), column); });
  return c;
}

Atlas atlas_of(const Columns& c, std::size_t kept) {
  if (c.data.size() != kAtlasFields.size()) throw std::logic_error("atlas_of: not atlas columns");
  Atlas a(c.cells, kept);
  std::size_t f = 0;
  a.for_each_column([&](auto& column) { copy_back(column, c.data[f++]); });
  return a;
}

void AtlasSummary::add(const AtlasSummary& o) {
  cells += o.cells, stable += o.stable, only_unstable += o.only_unstable, none += o.none;
  map_1d += o.map_1d, map_2d += o.map_2d, rk4_steps += o.rk4_steps;
}

void AtlasTotals::add(const Columns& unit) { totals.add(summarize(atlas_of(unit, kept_))); }
std::string AtlasTotals::json() const { return atlas_summary_json(totals); }

}  // namespace slipsweep
