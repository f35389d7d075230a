// The field tables of docs/file-format.md follow the record schemas row for row: the basin
// fields of include/slipsweep/fields.hpp and the atlas fields of include/slipsweep/atlas.hpp.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdio>
#include <cctype>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "slipsweep/atlas.hpp"
#include "slipsweep/fields.hpp"
#include "slipsweep/outcome.hpp"

using namespace slipsweep;

namespace {
/// The rows ("| `..." or "| <digit>...") between <!-- MARK --> and <!-- /MARK --> of docs/`doc`.
std::vector<std::string> table_rows(const std::string& mark, const std::string& doc = "file-format.md") {
  std::ifstream in(std::string(SLIPSWEEP_SOURCE_DIR) + "/docs/" + doc);
  REQUIRE(in.good());
  std::vector<std::string> rows;
  bool inside = false;
  for (std::string line; std::getline(in, line);) {
    if (line == "<!-- " + mark + " -->") inside = true;
    else if (line == "<!-- /" + mark + " -->") inside = false;
    else if (inside && (line.rfind("| `", 0) == 0 || (line.size() > 2 && std::isdigit(static_cast<unsigned char>(line[2])))))
      rows.push_back(line);
  }
  return rows;
}

/// Whether a declared row is documented: all are, but for the rows of the test build option
/// SLIPSWEEP_TEST_EXTRA_FIELD (fields.hpp, atlas.hpp), which docs describing the product lack.
bool documented(std::string_view name) {
#ifdef SLIPSWEEP_TEST_EXTRA_FIELD
  return name != "test_extra" && name != "test_extra_atlas";
#else
  (void)name;
  return true;
#endif
}

/// The expected rows, in table order, of the documented rows of `table` (`row(info)` the line).
template <class Table, class Row>
std::vector<std::string> expected_rows(const Table& table, Row&& row) {
  std::vector<std::string> out;
  for (const auto& info : table)
    if (documented(info.name)) out.push_back(row(info));
  return out;
}
}  // namespace

TEST_CASE("the field table of docs/file-format.md matches the field list", "[fields]") {
  const std::vector<std::string> rows = table_rows("fields-table");
  const std::vector<std::string> expected = expected_rows(kFields, [](const FieldInfo& f) {
    std::ostringstream line;
    line << "| `" << f.name << "` | " << field_type_name(f.type) << " | " << f.units << " | " << f.long_name << " |";
    return line.str();
  });
  REQUIRE(rows.size() == expected.size());
  for (std::size_t i = 0; i < rows.size(); ++i) CHECK(rows[i] == expected[i]);
}

TEST_CASE("the atlas field table matches the atlas schema", "[fields]") {
  Sweep grid;
  grid.fixed_points.max_fixed_points = 3;
  const RecordSchema schema = atlas_schema(grid, false);
  REQUIRE(schema.fields.size() == kAtlasFields.size());  // the schema is the table's
  const std::vector<std::string> rows = table_rows("atlas-fields-table");
  const std::vector<std::string> expected = expected_rows(schema.fields, [&](const RecordField& f) {
    std::string dims = "grid";
    for (std::size_t d : f.dims) dims += " x " + schema.dimensions[d].name;
    std::ostringstream line;
    line << "| `" << f.name << "` | " << field_type_name(f.type) << " | " << dims << " | " << f.units << " | "
         << f.long_name << " |";
    return line.str();
  });
  REQUIRE(rows.size() == expected.size());
  for (std::size_t i = 0; i < rows.size(); ++i) CHECK(rows[i] == expected[i]);
}

TEST_CASE("the flag table lists every outcome and reason at its flag value", "[fields]") {
  const std::vector<std::string> rows = table_rows("flags-table");
  REQUIRE(rows.size() == std::max(kOutcomeNames.size(), kReasonNames.size()));
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const std::string outcome = i < kOutcomeNames.size() ? std::string(kOutcomeNames[i]) + " " : "";
    const std::string reason = i < kReasonNames.size() ? std::string(kReasonNames[i]) + " " : "";
    CHECK(rows[i] == "| " + std::to_string(i) + " | " + outcome + "| " + reason + "|");
  }
}

TEST_CASE("the fixed-point option table of docs/atlas.md matches the option table", "[fields]") {
  const std::vector<std::string> rows = table_rows("fixed-point-options-table", "atlas.md");
  REQUIRE(rows.size() == kFixedPointOptions.size());
  const FixedPointOptions defaults;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const OptionInfo<FixedPointOptions>& o = kFixedPointOptions[i];
    char value[32];
    std::snprintf(value, sizeof value, "%.9g", o.get(defaults));
    CHECK(rows[i] == "| `" + std::string(o.key) + "` | " + value + " | " + std::string(o.rule.text) + " | " +
                         std::string(o.doc) + " |");
    CHECK(satisfies(o.rule, o.get(defaults)));  // the defaults keep their own rules
  }
}
