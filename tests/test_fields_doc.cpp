// The README's field table follows include/slipsweep/fields.hpp row for row.
#include <catch2/catch.hpp>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "slipsweep/fields.hpp"

using namespace slipsweep;

TEST_CASE("README field table matches the field list", "[fields]") {
  std::ifstream in(std::string(SLIPSWEEP_SOURCE_DIR) + "/docs/file-format.md");
  REQUIRE(in.good());
  std::vector<std::string> rows;
  bool inside = false;
  for (std::string line; std::getline(in, line);) {
    if (line == "<!-- fields-table -->") inside = true;
    else if (line == "<!-- /fields-table -->") inside = false;
    else if (inside && line.rfind("| `", 0) == 0) rows.push_back(line);
  }
  REQUIRE(rows.size() == kFields.size());
  for (std::size_t i = 0; i < kFields.size(); ++i) {
    const FieldInfo& f = kFields[i];
    std::ostringstream expected;
    expected << "| `" << f.name << "` | " << field_type_name(f.type) << " | " << f.units << " | "
             << f.long_name << " |";
    CHECK(rows[i] == expected.str());
  }
}
