/// @file result_kinds.cpp
/// The table of result kinds (result_kinds.hpp): the one place where a product is registered.
#include "slipsweep/result_kinds.hpp"

#include "slipsweep/atlas.hpp"
#include "slipsweep/boundaries.hpp"
#include "slipsweep/model.hpp"

namespace slipsweep {

const std::vector<ResultKind>& result_kinds() {
  static const std::vector<ResultKind> kinds = {
      {"", "run", "basin results", "", basin_schema().fields.at(0).name,
       [](const Sweep& stored, Sweep& grid) {
         grid = stored;
         return basin_schema();
       }},
      {kAtlasKind, "fixedpoints", "a stability atlas", kAtlasTitleSuffix, kAtlasCountField,
       [](const Sweep& stored, Sweep& grid) {
         AtlasSetup setup = atlas_setup(stored);
         grid = std::move(setup.grid);
         return std::move(setup.schema);
       }},
      {kBoundariesKind, "boundaries", "stability boundaries", kBoundariesTitleSuffix, kBoundariesCountField,
       [](const Sweep& stored, Sweep& grid) {
         BoundarySetup setup = boundaries_setup(stored);
         grid = std::move(setup.rows);
         return std::move(setup.schema);
       }},
  };
  return kinds;
}

const ResultKind& result_kind(const std::string& attribute) {
  for (const ResultKind& k : result_kinds())
    if (k.kind == attribute) return k;
  throw InputError("unknown result kind '" + attribute + "' (the file's attribute 'kind'): written by another "
                   "version of slipsweep?");
}

const ResultKind* result_kind_of_command(const std::string& command) {
  for (const ResultKind& k : result_kinds())
    if (k.command == command) return &k;
  return nullptr;
}

}  // namespace slipsweep
