/// @file h5_stored.cpp
/// Chunks as stored (h5_schema.hpp): read and written with H5Dread_chunk / H5Dwrite_chunk,
/// encoded and decoded in memory the way the datasets' filters do (shuffle, deflate), and
/// checksummed, so that a chunk is encoded once and copied without being encoded again.
#include "h5_schema.hpp"
#include <hdf5_hl.h>
#include <zlib.h>
#include <algorithm>
#include <bit>
#include <cstring>
#include <limits>
#include <stdexcept>
#include "slipsweep/model.hpp"
#include "slipsweep/output.hpp"

namespace slipsweep::h5 {

// --- stored chunks ------------------------------------------------------------------------------

namespace {

/// The filters of every chunked field, in pipeline order (create_field): bit 0 of a filter mask
/// is the shuffle, bit 1 the deflate.
constexpr std::uint32_t kShuffleSkipped = 1u << 0, kDeflateSkipped = 1u << 1;

/// Cells of the full grid chunk holding `slab`, and the position in that chunk (C order) of each
/// cell of the slab (C order over slab.count) in `at`.
std::size_t chunk_positions(const Grid& grid, const Slab& slab, std::vector<std::size_t>& at) {
  const std::size_t rank = slab.count.size();
  std::size_t full = 1;
  for (std::size_t d = 0; d < rank; ++d) full *= grid.layout.chunk_dims[d];
  at.resize(slab.cells);
  std::vector<std::size_t> j(rank, 0);
  for (std::size_t c = 0; c < slab.cells; ++c) {
    std::size_t pos = 0;
    for (std::size_t d = 0; d < rank; ++d) pos = pos * grid.layout.chunk_dims[d] + j[d];
    at[c] = pos;
    for (std::size_t d = rank; d-- > 0;) {  // next multi-index of the slab, C order
      if (++j[d] < slab.count[d]) break;
      j[d] = 0;
    }
  }
  return full;
}

/// deflate of `n` bytes into `dst` (room for compressBound(n)): the stream compress2() makes at
/// the datasets' level (HDF5's deflate filter calls compress2), from one z_stream per thread
/// that is reset, not set up again, per chunk (deflateInit allocates and clears ~256 KiB).
std::size_t deflate_chunk(const unsigned char* src, std::size_t n, unsigned char* dst, std::size_t room,
                          std::string_view field) {
  struct Stream {
    z_stream z{};
    bool ready = false;
    ~Stream() {
      if (ready) deflateEnd(&z);
    }
  };
  thread_local Stream s;
  const auto failed = [&] { return RuntimeError("compressing a chunk of '" + std::string(field) + "' failed"); };
  if (!s.ready) {
    if (deflateInit(&s.z, kDeflateLevel) != Z_OK) throw failed();
    s.ready = true;
  } else if (deflateReset(&s.z) != Z_OK) {
    throw failed();
  }
  s.z.next_in = const_cast<unsigned char*>(src);
  s.z.avail_in = static_cast<uInt>(n);
  s.z.next_out = dst;
  s.z.avail_out = static_cast<uInt>(room);
  if (deflate(&s.z, Z_FINISH) != Z_STREAM_END) throw failed();
  return room - s.z.avail_out;
}

/// The chunk offset of `slab` in field `f`: the grid's, then 0 in each trailing dimension.
std::vector<hsize_t> chunk_offset(const Slab& slab, const RecordSchema& schema, std::size_t f) {
  if (slab.start.empty()) throw std::logic_error("stored chunks need a chunked dataset (at least one axis)");
  std::vector<hsize_t> offset = slab.start;
  offset.resize(offset.size() + schema.fields[f].dims.size(), 0);
  return offset;
}

}  // namespace

void read_stored(const ResultObjects& objects, const RecordSchema& schema, const Slab& slab, StoredChunk& out) {
  const std::size_t fields = schema.fields.size();
  out.bytes.resize(fields);
  out.filter_mask.assign(fields, 0);
  for (std::size_t i = 0; i < fields; ++i) {
    const std::vector<hsize_t> offset = chunk_offset(slab, schema, i);
    const std::string what = "reading a chunk of '" + schema.fields[i].name + "'";
    hsize_t nbytes = 0;
    check(H5Dget_chunk_storage_size(objects.fields[i].get(), offset.data(), &nbytes), what);
    out.bytes[i].resize(static_cast<std::size_t>(nbytes));
    check(H5Dread_chunk(objects.fields[i].get(), H5P_DEFAULT, offset.data(), &out.filter_mask[i],
                        out.bytes[i].data()),
          what);
  }
}

void write_stored(const ResultObjects& objects, const RecordSchema& schema, const Slab& slab,
                  const StoredChunk& chunk) {
  if (chunk.bytes.size() != schema.fields.size() || chunk.filter_mask.size() != schema.fields.size())
    throw std::logic_error("write_stored: the chunk does not match the schema's fields");
  for (std::size_t i = 0; i < schema.fields.size(); ++i) {
    const std::vector<hsize_t> offset = chunk_offset(slab, schema, i);
    check(H5Dwrite_chunk(objects.fields[i].get(), H5P_DEFAULT, chunk.filter_mask[i], offset.data(),
                         chunk.bytes[i].size(), chunk.bytes[i].data()),
          "writing a chunk of '" + schema.fields[i].name + "'");
  }
}

std::uint64_t decode_stored(const RecordSchema& schema, const Grid& grid, const Slab& slab, const StoredChunk& chunk,
                            Columns& columns, std::vector<unsigned char>& buf) {
  const std::size_t fields = schema.fields.size();
  if (chunk.bytes.size() != fields || chunk.filter_mask.size() != fields)
    throw std::logic_error("decode_stored: the chunk does not match the schema's fields");
  std::vector<std::size_t> at;
  const std::size_t full = chunk_positions(grid, slab, at);
  std::vector<unsigned char> plain;
  columns.cells = slab.cells;
  columns.data.resize(fields);
  std::uint64_t h = kFnvOffset;
  for (std::size_t i = 0; i < fields; ++i) {
    const RecordField& info = schema.fields[i];
    // A cell's values (its trailing dimensions, C order) are contiguous in the chunk: `record`
    // bytes at cell position * record.
    const std::size_t size = field_bytes(info.type), per_cell = schema.values_per_cell(i);
    const std::size_t values = full * per_cell, bytes = values * size, record = per_cell * size;
    const std::vector<unsigned char>& in = chunk.bytes[i];
    const std::uint32_t mask = chunk.filter_mask[i];
    const auto bad = [&](const char* why) {
      return RuntimeError("a chunk of '" + info.name + "' does not decode (" + why + ")");
    };
    // Inflate (unless the deflate was skipped), then undo the shuffle: byte b of value k is at
    // b * values + k.
    const unsigned char* shuffled = in.data();
    if (!(mask & kDeflateSkipped)) {
      buf.resize(bytes);
      uLongf out_bytes = static_cast<uLongf>(bytes);
      if (uncompress(buf.data(), &out_bytes, in.data(), static_cast<uLong>(in.size())) != Z_OK) throw bad("inflate");
      if (out_bytes != bytes) throw bad("wrong size");
      shuffled = buf.data();
    } else if (in.size() != bytes) {
      throw bad("wrong size");
    }
    plain.resize(bytes);
    if (size > 1 && !(mask & kShuffleSkipped)) {
      for (std::size_t b = 0; b < size; ++b)
        for (std::size_t k = 0; k < values; ++k) plain[k * size + b] = shuffled[b * values + k];
    } else {
      std::memcpy(plain.data(), shuffled, bytes);
    }
    std::vector<unsigned char>& col = columns.data[i];
    col.resize(slab.cells * record);
    for (std::size_t c = 0; c < slab.cells; ++c) std::memcpy(&col[c * record], &plain[at[c] * record], record);
    h = fnv1a_stored(h, col.data(), slab.cells * per_cell, size);
  }
  return h;
}

std::uint64_t encode_stored(const RecordSchema& schema, const Grid& grid, const Slab& slab, const Columns& columns,
                            StoredChunk& out, std::vector<unsigned char>& buf) {
  const std::size_t fields = schema.fields.size();
  if (columns.cells != slab.cells || columns.data.size() != fields)
    throw std::logic_error("encode_stored: the columns do not match the chunk's cells or the schema's fields");
  std::vector<std::size_t> at;
  const std::size_t full = chunk_positions(grid, slab, at);
  out.bytes.resize(fields);
  out.filter_mask.assign(fields, 0);
  std::vector<unsigned char> shuffled;
  std::uint64_t h = kFnvOffset;
  for (std::size_t i = 0; i < fields; ++i) {
    const RecordField& info = schema.fields[i];
    const std::size_t size = field_bytes(info.type), per_cell = schema.values_per_cell(i);
    const std::size_t values = full * per_cell, bytes = values * size, record = per_cell * size;
    const std::vector<unsigned char>& col = columns.data[i];
    if (col.size() != slab.cells * record) throw std::logic_error("encode_stored: column '" + info.name + "' size");
    // The chunk's values (the fill value outside the grid), then shuffled.
    buf.resize(bytes);
    if (slab.cells < full) {
      const Missing fill = missing_of(info.type);
      for (std::size_t k = 0; k < values; ++k) std::memcpy(&buf[k * size], fill.bytes, size);
    }
    for (std::size_t c = 0; c < slab.cells; ++c) std::memcpy(&buf[at[c] * record], &col[c * record], record);
    h = fnv1a_stored(h, col.data(), slab.cells * per_cell, size);
    const unsigned char* src = buf.data();
    if (size > 1) {
      shuffled.resize(bytes);
      for (std::size_t b = 0; b < size; ++b)
        for (std::size_t k = 0; k < values; ++k) shuffled[b * values + k] = buf[k * size + b];
      src = shuffled.data();
    }
    std::vector<unsigned char>& dst = out.bytes[i];
    dst.resize(compressBound(static_cast<uLong>(bytes)));
    dst.resize(deflate_chunk(src, bytes, dst.data(), dst.size(), info.name));
  }
  return h;
}

}  // namespace slipsweep::h5
