// The field tables of docs/file-format.md follow the record schemas row for row: the basin
// fields of include/slipsweep/fields.hpp and the atlas fields of atlas_schema().
#include <catch2/catch.hpp>

#include <algorithm>
#include <cctype>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "slipsweep/atlas.hpp"
#include "slipsweep/fields.hpp"
#include "slipsweep/outcome.hpp"

using namespace slipsweep;

namespace {
/// The rows ("| `..." or "| <digit>...") between <!-- MARK --> and <!-- /MARK --> of docs/file-format.md.
std::vector<std::string> table_rows(const std::string& mark) {
  std::ifstream in(std::string(SLIPSWEEP_SOURCE_DIR) + "/docs/file-format.md");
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
}  // namespace

TEST_CASE("the field table of docs/file-format.md matches the field list", "[fields]") {
  const std::vector<std::string> rows = table_rows("fields-table");
  REQUIRE(rows.size() == kFields.size());
  for (std::size_t i = 0; i < kFields.size(); ++i) {
    const FieldInfo& f = kFields[i];
    std::ostringstream expected;
    expected << "| `" << f.name << "` | " << field_type_name(f.type) << " | " << f.units << " | "
             << f.long_name << " |";
    CHECK(rows[i] == expected.str());
  }
}

TEST_CASE("the atlas field table matches the atlas schema", "[fields]") {
  Sweep grid;
  grid.fixed_points.max_fixed_points = 3;
  const RecordSchema schema = atlas_schema(grid, false);
  const std::vector<std::string> rows = table_rows("atlas-fields-table");
  REQUIRE(rows.size() == schema.fields.size());
  for (std::size_t i = 0; i < schema.fields.size(); ++i) {
    const RecordField& f = schema.fields[i];
    std::string dims = "grid";
    for (std::size_t d : f.dims) dims += " x " + schema.dimensions[d].name;
    std::ostringstream expected;
    expected << "| `" << f.name << "` | " << field_type_name(f.type) << " | " << dims << " | " << f.units << " | "
             << f.long_name << " |";
    CHECK(rows[i] == expected.str());
  }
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
