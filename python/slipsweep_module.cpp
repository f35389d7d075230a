// slipsweep._core: thin pybind11 bindings over the library. Every computing call releases the
// GIL; results come back as NumPy arrays in the memory image of the HDF5 file's fields (the
// record schema's columns), which the pure-Python layer (python/slipsweep/__init__.py) wraps
// as xarray Datasets. InputError becomes ValueError with the library's message.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/complex.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <atomic>
#include <thread>
#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "progress.hpp"
#include "slipsweep/atlas.hpp"
#include "slipsweep/boundaries.hpp"
#include "slipsweep/files.hpp"
#include "slipsweep/fixedpoints.hpp"
#include "slipsweep/output.hpp"
#include "slipsweep/runner.hpp"
#include "slipsweep/sweep.hpp"
#include "slipsweep/trace.hpp"

namespace py = pybind11;
using namespace slipsweep;

namespace {

const char* dtype_name(FieldType t) {
  return t == FieldType::u8 ? "uint8" : t == FieldType::u32 ? "uint32" : t == FieldType::u64 ? "uint64" : "float64";
}

/// The records of a result kind over its grid: one buffer per field, filled unit by unit.
struct Records {
  const Sweep* grid = nullptr;
  RecordSchema schema;
  std::vector<std::vector<unsigned char>> data;  // per field: cells x values_per_cell x bytes
  std::unique_ptr<RecordSummary> summary;

  Records(const Sweep& g, RecordSchema s) : grid(&g), schema(std::move(s)), summary(schema.new_summary()) {
    const std::size_t cells = grid->cell_count();
    for (std::size_t f = 0; f < schema.fields.size(); ++f)
      data.emplace_back(cells * schema.values_per_cell(f) * field_bytes(schema.fields[f].type));
  }
  /// Copy the columns of unit `begin ..` into the buffers (one thread at a time).
  void put(std::size_t begin, const Columns& c) {
    for (std::size_t f = 0; f < schema.fields.size(); ++f) {
      const std::size_t bytes = schema.values_per_cell(f) * field_bytes(schema.fields[f].type);
      std::memcpy(data[f].data() + begin * bytes, c.data[f].data(), c.data[f].size());
    }
    summary->add(c);
  }
};

/// Ctrl-C while the GIL is released: the calling thread checks Python's signals whenever it
/// opens a unit (taking the GIL for that moment); once a handler raised, no new unit starts.
struct Interrupt {
  std::thread::id caller = std::this_thread::get_id();
  std::atomic<bool> raised{false};
  bool operator()() {
    if (!raised.load() && std::this_thread::get_id() == caller) {
      py::gil_scoped_acquire gil;
      if (PyErr_CheckSignals() != 0) raised = true;  // the exception stays set for the caller
    }
    return raised.load();
  }
};

/// Compute every cell of `grid` for `schema` (basin results or the atlas), in memory and, with
/// `output`, into a result file written by the library's ResultFile (the CLI's file). Returns
/// false when interrupted (a file then stays "<output>.partial", resumable by the CLI).
bool compute(Records& rec, bool atlas, int threads, bool progress, const std::string& output, bool force) {
  const Sweep& grid = *rec.grid;
  const std::size_t kept = grid.fixed_points.max_fixed_points;
  Interrupt interrupt;
  // In memory: one unit's results as columns (the file's codec), into the buffers.
  auto run_todo = [&](const ChunkLayout& layout, const std::vector<std::size_t>& todo,
                      const std::function<void(std::size_t, const Columns&)>& sink) {
    const std::function<bool()> stop = [&] { return interrupt(); };
    if (atlas)
      run_atlas_units(grid, threads, layout, todo, stop, [&](std::size_t unit, std::span<const FixedPointResult> r) {
        sink(unit, atlas_columns(r, kept));
      });
    else
      run_units(grid, EngineKind::batch, threads, layout, todo, stop,
                [&](std::size_t unit, std::span<const RunResult> r) { sink(unit, basin_columns(r)); });
  };
  if (!output.empty()) {
    ResultFile file = ResultFile::create(output, grid, force, 0, {}, rec.schema);
    RunnerOptions options;
    options.threads = threads;
    options.quiet = !progress;
    stream_units(file, options, grid.cell_count(), [&](const auto& todo, const auto& file_stop, const auto& written) {
      const std::function<bool()> stop = [&] { return interrupt() || file_stop(); };
      // As the CLI's run and fixedpoints: each unit encoded on the thread that finished it; under
      // the writer lock its write, then its copy into the buffers.
      const auto keep = [&](std::size_t unit, Columns columns) {
        auto copy = std::make_shared<const Columns>(columns);
        const std::size_t begin = file.layout().units[unit].begin;
        return std::pair(std::move(columns), std::function<void()>([&rec, begin, copy] { rec.put(begin, *copy); }));
      };
      if (atlas)
        run_atlas_units_staged(grid, threads, file.layout(), todo, stop,
                               encode_then_write<FixedPointResult>(
                                   file, written, [&](std::size_t unit, std::span<const FixedPointResult> r) {
                                     return keep(unit, atlas_columns(r, kept));
                                   }));
      else
        run_units_staged(
            grid, EngineKind::batch, threads, file.layout(), todo, stop,
            encode_then_write<RunResult>(file, written, [&](std::size_t unit, std::span<const RunResult> r) {
              return keep(unit, basin_columns(r));
            }));
    });
    if (interrupt.raised) return false;
    file.finish_records();
    return true;
  }
  const ChunkLayout layout = chunk_layout(grid.shape(), default_chunk_target(grid.cell_count()));
  std::vector<std::size_t> todo(layout.units.size());
  for (std::size_t u = 0; u < todo.size(); ++u) todo[u] = u;
  Progress bar(grid.cell_count(), 0, !progress);
  run_todo(layout, todo, [&](std::size_t unit, const Columns& c) {
    rec.put(layout.units[unit].begin, c);
    bar.advance(c.cells);
  });
  bar.finish();
  return !interrupt.raised;
}

/// The records as a dict: "fields" (name -> (array, dims, attrs)), "coords", "attrs".
py::dict records_dict(Records& rec) {
  const Sweep& grid = *rec.grid;
  py::list axis_dims;
  py::dict coords;
  std::vector<py::ssize_t> grid_shape;
  for (const Axis& axis : grid.axes) {
    const std::string name = coordinate_name(axis);
    axis_dims.append(name);
    grid_shape.push_back(py::ssize_t(axis.values.size()));
    const ParamForm* form = find_param_form(axis.name);
    py::dict attrs;
    attrs["units"] = axis.units;
    attrs["long_name"] = std::string(form != nullptr ? form->long_name : param_info(axis.param).long_name);
    coords[py::str(name)] = py::make_tuple(py::array_t<double>(py::ssize_t(axis.values.size()), axis.values.data()),
                                           attrs);
  }
  for (const IndexDimension& d : rec.schema.dimensions) {
    py::array_t<std::int32_t> idx(py::ssize_t(d.size));
    for (std::size_t i = 0; i < d.size; ++i) idx.mutable_at(i) = std::int32_t(i);
    py::dict attrs;
    attrs["units"] = d.units;
    attrs["long_name"] = d.long_name;
    coords[py::str(d.name)] = py::make_tuple(idx, attrs);
  }
  py::dict fields;
  for (std::size_t f = 0; f < rec.schema.fields.size(); ++f) {
    const RecordField& field = rec.schema.fields[f];
    std::vector<py::ssize_t> shape = grid_shape;
    py::list dims = axis_dims.attr("copy")();
    for (std::size_t d : field.dims) {
      shape.push_back(py::ssize_t(rec.schema.dimensions[d].size));
      dims.append(rec.schema.dimensions[d].name);
    }
    py::array a(py::dtype(dtype_name(field.type)), shape);
    std::memcpy(a.mutable_data(), rec.data[f].data(), rec.data[f].size());
    std::vector<unsigned char>().swap(rec.data[f]);  // free as we go: one copy at a time
    py::dict attrs;
    attrs["units"] = field.units;
    attrs["long_name"] = field.long_name;
    if (!field.flags.empty()) {
      py::array_t<std::uint8_t> values(py::ssize_t(field.flags.size()));
      std::string meanings;
      for (std::size_t k = 0; k < field.flags.size(); ++k) {
        values.mutable_at(k) = std::uint8_t(k);
        meanings += (k ? " " : "") + field.flags[k];
      }
      attrs["flag_values"] = values;
      attrs["flag_meanings"] = meanings;
    }
    fields[py::str(field.name)] = py::make_tuple(a, dims, attrs);
  }
  py::dict attrs;
  attrs["title"] = grid.name + rec.schema.title_suffix;
  attrs["sweep"] = grid.normalized_json;
  attrs["slipsweep_version"] = SLIPSWEEP_VERSION;
  attrs["model_conventions"] = rec.schema.model_conventions;
  attrs["Conventions"] = "CF-1.8";
  for (const auto& [k, v] : rec.schema.attributes) attrs[py::str(k)] = v;
  attrs["complete"] = 1;
  attrs["summary"] = rec.summary->json();
  py::dict out;
  out["fields"] = fields;
  out["coords"] = coords;
  out["attrs"] = attrs;
  return out;
}

py::dict run_records(const Sweep& sweep, bool atlas, int threads, bool progress, const std::string& output,
                     bool force, const std::vector<std::string>& inputs) {
  std::unique_ptr<AtlasSetup> setup;
  std::unique_ptr<Records> rec;
  if (atlas) {
    setup = std::make_unique<AtlasSetup>(atlas_setup(sweep));
    rec = std::make_unique<Records>(setup->grid, setup->schema);
  } else {
    rec = std::make_unique<Records>(sweep, basin_schema());
  }
  if (!output.empty()) {
    refuse_output_is_input(output, inputs, "output");  // as the command line's -o
    check_output_fits(*rec->grid, output, rec->schema.bytes_per_cell());
  }
  bool complete = false;
  {
    py::gil_scoped_release release;
    complete = compute(*rec, atlas, threads, progress, output, force);
  }
  if (!complete) throw py::error_already_set();  // KeyboardInterrupt (or the handler's exception)
  return records_dict(*rec);
}

/// The cell named by (name, value) pairs (the library's choose_cell, as the command line's --at).
std::size_t cell_at(const Sweep& sweep, const std::vector<std::pair<std::string, double>>& given) {
  return choose_cell(sweep, given, "at").cell;
}

/// Series columns (trace_columns, return_map_columns) as a dict name -> NumPy array.
py::dict columns_dict(const std::vector<Column>& columns) {
  py::dict cols;
  for (const Column& c : columns) cols[py::str(c.name)] = py::array_t<double>(py::ssize_t(c.values.size()), c.values.data());
  return cols;
}

py::dict model_params_dict(const ModelParams& p) {
  py::dict d;
  for (const ParamInfo& info : kParams) d[py::str(std::string(info.name))] = p.*info.member;
  return d;
}

py::dict trace_dict(const Sweep& sweep, const std::vector<std::pair<std::string, double>>& at, bool samples,
                    double flight_dt, std::uint32_t strides) {
  const std::size_t cell = cell_at(sweep, at);
  TraceOptions options;
  options.samples = samples;
  options.flight_dt = flight_dt;
  options.strides = strides;
  Trace t;
  {
    py::gil_scoped_release release;
    t = trace_run(sweep.cell_params(cell), sweep.options, options);
  }
  py::dict out;
  out["columns"] = columns_dict(trace_columns(t, samples));
  out["params"] = model_params_dict(t.params);
  out["cell"] = cell;
  out["index"] = sweep.unravel(cell);
  out["outcome"] = std::string(kOutcomeNames[std::size_t(t.result.outcome)]);
  out["reason"] = std::string(kReasonNames[std::size_t(t.result.reason)]);
  out["strides"] = t.result.strides;
  out["strides_recorded"] = t.strides_recorded;
  return out;
}

/// The sampled apex return map of one cell with its fixed points (the library's
/// sample_return_map, as the command line's returnmap).
py::dict return_map_dict(const Sweep& sweep, const std::vector<std::pair<std::string, double>>& at,
                         std::size_t samples) {
  const std::size_t cell = cell_at(sweep, at);
  ReturnMap map;
  {
    py::gil_scoped_release release;
    map = sample_return_map(sweep.cell_params(cell), sweep.options, sweep.fixed_points, samples);
  }
  py::list points;
  for (const FixedPoint& fp : map.fixed_points.points) {
    py::dict d;
    d["apex_height"] = fp.apex_height;
    d["apex_speed"] = fp.apex_speed;
    d["multiplier"] = fp.multiplier[0];
    d["multiplier2"] = fp.multiplier[1];
    d["spectral_radius"] = fp.spectral_radius;
    d["stable"] = fp.stable;
    points.append(d);
  }
  py::dict out = columns_dict(return_map_columns(map));
  out["fixed_points"] = points;
  out["map_dimension"] = map.fixed_points.two_dimensional ? 2 : 1;
  out["y_touchdown"] = map.y_touchdown;
  out["y_max"] = map.y_max;
  out["cell"] = cell;
  out["params"] = model_params_dict(map.params);
  return out;
}

py::dict boundaries_dict(const Sweep& sweep, int threads, bool progress) {
  BoundaryOptions options;
  options.threads = threads;
  options.quiet = !progress;
  BoundaryResult r;
  {
    py::gil_scoped_release release;
    r = find_boundaries(sweep, options);
  }
  py::list rows;
  for (std::size_t i = 0; i < r.rows.size(); ++i) {
    for (const Boundary& b : r.rows[i].boundaries) {
      py::dict row;  // the columns of the command line's CSV (h5_boundaries.cpp)
      for (std::size_t j = 0; j < r.row_params.size(); ++j) row[py::str(r.row_params[j])] = r.rows[i].row_values[j];
      row["param"] = r.param;
      row["value"] = b.value;
      row["kind"] = boundary_kind_name(b.kind);
      row["apex_height"] = b.apex_height;
      row["apex_speed"] = b.apex_speed;
      row["multiplier_real"] = b.multiplier_real;
      row["multiplier_imag"] = b.multiplier_imag;
      row["stable_side"] = b.stable_above ? "above" : "below";
      rows.append(row);
    }
  }
  py::list existence;
  for (const ExistenceLimit& e : r.existence) {
    py::dict d;
    d["value"] = e.value;
    d["row_lo"] = e.row_lo;
    d["row_hi"] = e.row_hi;
    d["stable_above"] = e.stable_above;
    existence.append(d);
  }
  py::dict out;
  out["param"] = r.param;
  out["units"] = r.units;
  out["row_params"] = r.row_params;
  out["boundaries"] = rows;
  out["existence"] = existence;
  return out;
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "slipsweep's compiled core (use the slipsweep package)";
  py::register_exception<InputError>(m, "InputError", PyExc_ValueError);

  py::class_<Sweep>(m, "Sweep", "A parsed and validated sweep (slipsweep.sweep() makes one).")
      .def_readonly("name", &Sweep::name)
      .def_readonly("output", &Sweep::output)
      .def_readonly("normalized_json", &Sweep::normalized_json, "the sweep with defaults filled in")
      .def_readonly("warnings", &Sweep::warnings)
      .def_property_readonly("shape", &Sweep::shape)
      .def_property_readonly("cell_count", &Sweep::cell_count)
      .def_property_readonly("axes",
                             [](const Sweep& s) {
                               py::list axes;
                               for (const Axis& a : s.axes)
                                 axes.append(py::make_tuple(a.name, coordinate_name(a), a.units, a.values));
                               return axes;
                             })
      .def("cell_params", [](const Sweep& s, std::size_t cell) { return model_params_dict(s.cell_params(cell)); })
      .def("__repr__", [](const Sweep& s) {
        std::string text = "<slipsweep.Sweep '" + s.name + "'";
        for (const Axis& a : s.axes) text += " " + a.name + "[" + std::to_string(a.values.size()) + "]";
        return text + ">";
      });

  m.def("parse_sweep",
        [](const std::string& text, const std::string& source, const std::vector<ParamOverride>& overrides) {
          return parse_sweep(text, source, overrides, "set");
        },
        py::arg("json_text"), py::arg("source"), py::arg("overrides") = std::vector<ParamOverride>{},
        "Parse and validate the JSON text of a sweep (`source` names it in error messages), with fixed "
        "parameters overridden by (name, value) pairs as the command line's --set does.");
  m.def("read_sweep_file", &read_sweep_file, py::arg("path"));
  m.def("param_forms", [] {
    py::list forms;
    for (const ParamForm& f : param_forms())
      forms.append(py::make_tuple(std::string(f.name), std::string(param_info(f.param).name), std::string(f.units)));
    return forms;
  }, "(input name, parameter name, units) of every accepted model parameter input form");
  m.def("run_records", &run_records, py::arg("sweep"), py::arg("atlas"), py::arg("threads"), py::arg("progress"),
        py::arg("output"), py::arg("force"), py::arg("inputs") = std::vector<std::string>{});
  m.def("trace", &trace_dict, py::arg("sweep"), py::arg("at"), py::arg("samples"), py::arg("flight_dt"),
        py::arg("strides"));
  m.def("return_map", &return_map_dict, py::arg("sweep"), py::arg("at"), py::arg("samples"));
  m.def("boundaries", &boundaries_dict, py::arg("sweep"), py::arg("threads"), py::arg("progress"));
  m.def("default_threads", &default_threads);
  m.attr("__version__") = SLIPSWEEP_VERSION;
}
