#pragma once
/// @file fields.hpp
/// The single table of result fields. RunResult's members, the stored types, the HDF5
/// datasets and their CF attributes, the per-field writers and readers, the output size per
/// cell, the table of docs/file-format.md (checked by tests/test_fields_doc.cpp) and analysis/ all follow
/// SLIPSWEEP_RESULT_FIELDS: add a field there and nowhere else.

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <span>
#include <string_view>
#include <type_traits>

#include "slipsweep/outcome.hpp"

namespace slipsweep {

/// How a field is stored (little-endian in the file).
enum class FieldType : std::uint8_t { u8, u32, u64, f64 };

/// No CF flags (a plain quantity).
inline constexpr std::array<std::string_view, 0> kNoFlags{};

/// Initial value of the gait fields, which hold the last stride of a run that ended periodic
/// (reason periodic or converging) and are NaN for every other run.
inline constexpr double kNotPeriodic = std::numeric_limits<double>::quiet_NaN();

#ifdef SLIPSWEEP_TEST_EXTRA_FIELD
/// The test build's extra result field (CMake option SLIPSWEEP_TEST_EXTRA_FIELD): a row that no
/// code but the table knows (neither engine sets it, so it keeps its initial value), to show
/// that a new row needs no other edit; not in docs/file-format.md (tests/test_fields_doc.cpp).
#define SLIPSWEEP_TEST_EXTRA_RESULT_FIELD(X) \
  X(test_extra, std::uint32_t, 7, u32, "1", "a field of the test build only", kNoFlags)
#else
#define SLIPSWEEP_TEST_EXTRA_RESULT_FIELD(X)
#endif

// X(name, C++ member type, initial value, stored type, units (UDUNITS, "1" = dimensionless),
//   long_name, CF flag names (flag k means names[k]) or kNoFlags). Order = dataset and checksum order.
#define SLIPSWEEP_RESULT_FIELDS(X)                                                                              \
  X(outcome, Outcome, Outcome::invalid, u8, "1", "outcome class of the run", kOutcomeNames)                      \
  X(reason, Reason, Reason::no_start, u8, "1", "why the run ended", kReasonNames)                                \
  X(period, std::uint8_t, 0, u8, "1", "period of the periodic orbit in strides (0 if not periodic)", kNoFlags)  \
  X(strides, std::uint32_t, 0, u32, "1", "number of the stride in which the run ended", kNoFlags)               \
  X(apex_height, double, 0.0, f64, "m", "apex height of the periodic orbit, or of the last apex reached",       \
    kNoFlags)                                                                                                   \
  X(apex_speed, double, 0.0, f64, "m s-1", "forward speed at that apex", kNoFlags)                              \
  X(steps, std::uint64_t, 0, u64, "1", "RK4 steps taken, event bisection included", kNoFlags)                   \
  X(peak_grf, double, kNotPeriodic, f64, "1",                                                                   \
    "peak ground reaction force of the last stride, in body weights m g", kNoFlags)                             \
  X(stance_time, double, kNotPeriodic, f64, "s",                                                                \
    "stance time of the last stride", kNoFlags)                                                                 \
  X(flight_time, double, kNotPeriodic, f64, "s",                                                                \
    "flight time of the last stride, apex to touchdown plus liftoff to apex", kNoFlags)                         \
  X(duty_factor, double, kNotPeriodic, f64, "1",                                                                \
    "stance time over stride time (stance + flight) of the last stride", kNoFlags)                              \
  X(stride_length, double, kNotPeriodic, f64, "m",                                                              \
    "forward distance from apex to apex of the last stride", kNoFlags)                                          \
  X(max_leg_compression, double, kNotPeriodic, f64, "m",                                                        \
    "l0 minus the smallest leg length in the stance of the last stride", kNoFlags)                              \
  X(liftoff_angle, double, kNotPeriodic, f64, "degree",                                                         \
    "leg angle from the vertical at the liftoff of the last stride, foot behind", kNoFlags)                     \
  X(average_speed, double, kNotPeriodic, f64, "m s-1",                                                          \
    "stride length over stride time of the last stride", kNoFlags)                                              \
  SLIPSWEEP_TEST_EXTRA_RESULT_FIELD(X)

/// The result of one run: one cell of a sweep, one member per row of SLIPSWEEP_RESULT_FIELDS
/// (strides: number of the stride in which the run ended, stride 1 starting at the start apex;
/// apex_height [m] and apex_speed [m/s]: the periodic apex, or the last apex reached; the gait
/// fields peak_grf .. average_speed: the stride that ended at the apex of a periodic run,
/// docs/model.md "Gait quantities").
struct RunResult {
#define SLIPSWEEP_FIELD_MEMBER(name, ctype, init, stored, units, long_name, flags) ctype name = init;
  SLIPSWEEP_RESULT_FIELDS(SLIPSWEEP_FIELD_MEMBER)
#undef SLIPSWEEP_FIELD_MEMBER
};

/// The C++ type a FieldType is stored as (in native byte order in memory).
template <FieldType T> struct StoredType;
template <> struct StoredType<FieldType::u8> { using type = std::uint8_t; };
template <> struct StoredType<FieldType::u32> { using type = std::uint32_t; };
template <> struct StoredType<FieldType::u64> { using type = std::uint64_t; };
template <> struct StoredType<FieldType::f64> { using type = double; };
template <FieldType T> using stored_t = typename StoredType<T>::type;

/// Bytes of one stored value.
constexpr std::size_t field_bytes(FieldType t) {
  return t == FieldType::u8 ? 1 : t == FieldType::u32 ? 4 : 8;
}
/// NumPy / HDF5-style name of a stored type ("uint8", ..., "float64"), as in docs/file-format.md.
constexpr std::string_view field_type_name(FieldType t) {
  return t == FieldType::u8    ? "uint8"
         : t == FieldType::u32 ? "uint32"
         : t == FieldType::u64 ? "uint64"
                               : "float64";
}

/// Description of one field (a row of the table).
struct FieldInfo {
  std::string_view name;                    ///< dataset name = RunResult member name
  FieldType type;                           ///< stored type
  std::string_view units;                   ///< UDUNITS string ("1" for dimensionless)
  std::string_view long_name;               ///< meaning
  std::span<const std::string_view> flags;  ///< CF flag names (value k = flags[k]); empty if none
};

/// Compile-time index of each field (FieldId::outcome, ...), and their count.
enum class FieldId : std::size_t {
#define SLIPSWEEP_FIELD_ID(name, ctype, init, stored, units, long_name, flags) name,
  SLIPSWEEP_RESULT_FIELDS(SLIPSWEEP_FIELD_ID)
#undef SLIPSWEEP_FIELD_ID
};

inline constexpr std::array kFields{
#define SLIPSWEEP_FIELD_INFO(name, ctype, init, stored, units, long_name, flags) \
  FieldInfo{#name, FieldType::stored, units, long_name, std::span<const std::string_view>(flags)},
    SLIPSWEEP_RESULT_FIELDS(SLIPSWEEP_FIELD_INFO)
#undef SLIPSWEEP_FIELD_INFO
};

/// Typed access to field `Member` of a RunResult as its stored type `Stored` (an enum as its
/// underlying integer; integers never pass through double).
template <auto Member, FieldType Type>
struct FieldAccess {
  using Stored = stored_t<Type>;
  static constexpr FieldType type = Type;
  static Stored get(const RunResult& r) { return static_cast<Stored>(r.*Member); }
  static void set(RunResult& r, Stored v) {
    using Member_t = std::remove_cvref_t<decltype(r.*Member)>;
    r.*Member = static_cast<Member_t>(v);
  }
};

// Each member's type must be its stored type (or an enum over it): no narrowing anywhere.
#define SLIPSWEEP_FIELD_CHECK(name, ctype, init, stored, units, long_name, flags)                                   \
  static_assert(std::is_same_v<std::conditional_t<std::is_enum_v<ctype>, std::underlying_type<ctype>,         \
                                                  std::type_identity<ctype>>::type,                           \
                               stored_t<FieldType::stored>>,                                                  \
                "RunResult::" #name " is not stored as its own type");
SLIPSWEEP_RESULT_FIELDS(SLIPSWEEP_FIELD_CHECK)
#undef SLIPSWEEP_FIELD_CHECK

/// Call `f(info, FieldAccess<...>{})` for every field, in table order.
template <class F>
constexpr void for_each_field(F&& f) {
  std::size_t i = 0;
#define SLIPSWEEP_FIELD_VISIT(name, ctype, init, stored, units, long_name, flags) \
  f(kFields[i++], FieldAccess<&RunResult::name, FieldType::stored>{});
  SLIPSWEEP_RESULT_FIELDS(SLIPSWEEP_FIELD_VISIT)
#undef SLIPSWEEP_FIELD_VISIT
}

/// Whether two results are the same in every field, bit for bit (doubles compared as their bytes,
/// so NaN equals NaN and -0 differs from +0): the check behind "identical across engines".
inline bool identical(const RunResult& a, const RunResult& b) {
  bool same = true;
  for_each_field([&](const FieldInfo&, auto field) {
    const auto x = field.get(a), y = field.get(b);
    same = same && std::memcmp(&x, &y, sizeof x) == 0;
  });
  return same;
}

/// Stored bytes of one cell: the sum over the fields.
inline constexpr std::size_t kResultBytesPerCell = [] {
  std::size_t n = 0;
  for (const FieldInfo& f : kFields) n += field_bytes(f.type);
  return n;
}();

}  // namespace slipsweep
