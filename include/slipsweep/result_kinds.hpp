#pragma once
/// @file result_kinds.hpp
/// The registry of result kinds: every product that streams a result file through the record
/// protocol (output.hpp) is one row of a table (result_kinds.cpp). The HDF5 layer, the merge
/// and `status` look a file's kind up by its root attribute `kind` and know nothing else of the
/// products: a new kind gets streaming, checkpoints, resume, shards, merge and status from its
/// row alone.

#include <functional>
#include <string>
#include <vector>

#include "slipsweep/records.hpp"
#include "slipsweep/sweep.hpp"

namespace slipsweep {

/// One result kind.
struct ResultKind {
  std::string kind;     ///< the root attribute `kind` of its files ("" for basin results, whose
                        ///< files predate the attribute)
  std::string command;  ///< the subcommand that computes it: named in refusals and hints
  std::string label;    ///< what a file of it holds, for messages: "basin results"
  std::string title_suffix;  ///< the file's `title` is the sweep's name + this
  std::string cell_field;    ///< a field with one value per cell: `status` reads the grid's shape
                             ///< from it without building the schema
  /// The schema of a file of this kind for the stored sweep `stored`, and (into `grid`) the
  /// sweep of its grid (an atlas drops an apex_height axis).
  std::function<RecordSchema(const Sweep& stored, Sweep& grid)> schema;
};

/// Every registered kind, the default (basin results) first.
const std::vector<ResultKind>& result_kinds();
/// The kind whose `kind` attribute is `attribute`; InputError naming it when none is.
const ResultKind& result_kind(const std::string& attribute);
/// The kind computed by subcommand `command`; nullptr when none is.
const ResultKind* result_kind_of_command(const std::string& command);

}  // namespace slipsweep
