// Named tensors: the unit in which weights cross the library's border (docs/weights.md). A tensor
// is a name, a shape, an element type and its elements as little-endian bytes in C order (the last
// index varies fastest), which is PyTorch's, numpy's and safetensors' layout, so a tensor read from
// a file, handed to a loader or written out needs no second representation. The element
// conversions between the float types (float64, float32, float16, bfloat16) are here too; they are
// exact where the target can represent the value, and round to nearest (ties to even) otherwise.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace simba {

// Element types, named as safetensors names them (dtype_name). The float types are what the
// loaders convert from; the integer and boolean ones are carried (a file of PyTorch's with an int64
// counter among its tensors reads), but no float store loads them.
enum class DType { kF64, kF32, kF16, kBF16, kI64, kI32, kI16, kI8, kU8, kBool };

inline const char* dtype_name(DType t) {
  switch (t) {
    case DType::kF64:
      return "F64";
    case DType::kF32:
      return "F32";
    case DType::kF16:
      return "F16";
    case DType::kBF16:
      return "BF16";
    case DType::kI64:
      return "I64";
    case DType::kI32:
      return "I32";
    case DType::kI16:
      return "I16";
    case DType::kI8:
      return "I8";
    case DType::kU8:
      return "U8";
    case DType::kBool:
      return "BOOL";
  }
  return "?";
}

// Bytes per element.
inline std::size_t dtype_size(DType t) {
  switch (t) {
    case DType::kF64:
    case DType::kI64:
      return 8;
    case DType::kF32:
    case DType::kI32:
      return 4;
    case DType::kF16:
    case DType::kBF16:
    case DType::kI16:
      return 2;
    case DType::kI8:
    case DType::kU8:
    case DType::kBool:
      return 1;
  }
  return 0;
}

inline bool is_float_dtype(DType t) {
  return t == DType::kF64 || t == DType::kF32 || t == DType::kF16 || t == DType::kBF16;
}

// The dtype called `name` (exact spelling); false if there is none.
inline bool dtype_from_name(const std::string& name, DType& out) {
  for (DType t : {DType::kF64, DType::kF32, DType::kF16, DType::kBF16, DType::kI64, DType::kI32,
                  DType::kI16, DType::kI8, DType::kU8, DType::kBool})
    if (name == dtype_name(t)) {
      out = t;
      return true;
    }
  return false;
}

// The dtype of a C++ float type.
template <typename Scalar>
constexpr DType dtype_of() {
  static_assert(std::is_same_v<Scalar, float> || std::is_same_v<Scalar, double>,
                "named tensors of a store hold float or double");
  return std::is_same_v<Scalar, float> ? DType::kF32 : DType::kF64;
}

// What went wrong while reading, writing or loading named tensors.
//   kIo        a file or stream could not be opened, read or written
//   kTruncated a source ends before the bytes its header declares
//   kFormat    a malformed source: bad JSON, offsets out of range, overlapping or with holes,
//              a byte count that does not match dtype x shape, an unknown dtype, duplicate names
//   kName      a strict load with missing or unexpected names, or names that collide
//   kShape     a tensor whose shape is not the target's
//   kDtype     a tensor of a type the target does not take (an integer, or float64 into a float
//              store without LoadOptions::allow_narrowing)
//   kValue     a value the target cannot hold: float64 beyond float's range, invalid RSNorm
//              statistics
enum class WeightsErrorKind { kIo, kTruncated, kFormat, kName, kShape, kDtype, kValue };

inline const char* to_string(WeightsErrorKind kind) {
  switch (kind) {
    case WeightsErrorKind::kIo:
      return "I/O error";
    case WeightsErrorKind::kTruncated:
      return "truncated";
    case WeightsErrorKind::kFormat:
      return "malformed";
    case WeightsErrorKind::kName:
      return "names do not match";
    case WeightsErrorKind::kShape:
      return "shape mismatch";
    case WeightsErrorKind::kDtype:
      return "dtype mismatch";
    case WeightsErrorKind::kValue:
      return "value out of range";
  }
  return "unknown";
}

// Thrown by everything in simba/io/. what() reads "weights '<source>': <kind>: <detail>", source
// being a path, "<stream>", "<memory>" or "<tensors>" (a list handed to a loader).
class WeightsError : public std::runtime_error {
 public:
  using Kind = WeightsErrorKind;

  WeightsError(Kind kind, const std::string& source, const std::string& detail)
      : std::runtime_error("weights '" + source + "': " + to_string(kind) + ": " + detail),
        kind_(kind),
        source_(source) {}

  Kind kind() const { return kind_; }
  const std::string& source() const { return source_; }

 private:
  Kind kind_;
  std::string source_;
};

// One tensor. `data` holds numel() * dtype_size(dtype) bytes: the elements in C order, each
// little-endian. An empty shape is a scalar (one element); a zero extent makes an empty tensor.
struct NamedTensor {
  std::string name;
  std::vector<std::int64_t> shape;
  DType dtype = DType::kF32;
  std::vector<unsigned char> data;

  // The product of the extents (1 for a scalar). The extents are not checked here:
  // checked_numel() is for tensors from outside.
  std::int64_t numel() const {
    std::int64_t n = 1;
    for (std::int64_t d : shape) n *= d;
    return n;
  }
};

namespace detail {

// "[2, 8]", "[]" for a scalar.
inline std::string shape_string(const std::vector<std::int64_t>& shape) {
  std::string s = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) {
    if (i > 0) s += ", ";
    s += std::to_string(shape[i]);
  }
  return s + "]";
}

// Upper bound on a tensor's byte count and on an extent: 2^62, so that every product below stays
// far from std::int64_t's overflow.
inline constexpr std::uint64_t kMaxTensorBytes = std::uint64_t{1} << 62;

// numel * element_size of `shape`, or false if an extent is negative or the product passes
// kMaxTensorBytes (checked by division before each multiplication).
inline bool checked_byte_count(const std::vector<std::int64_t>& shape, std::size_t element_size,
                               std::uint64_t& bytes) {
  std::uint64_t n = element_size;
  for (std::int64_t d : shape) {
    if (d < 0 || static_cast<std::uint64_t>(d) > kMaxTensorBytes) return false;
    const auto u = static_cast<std::uint64_t>(d);
    if (u != 0 && n > kMaxTensorBytes / u) return false;
    n *= u;
  }
  bytes = n;
  return true;
}

inline std::uint64_t load_le_bytes(const unsigned char* in, std::size_t bytes) {
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < bytes; ++i) v |= std::uint64_t{in[i]} << (8 * i);
  return v;
}

inline void store_le_bytes(unsigned char* out, std::uint64_t v, std::size_t bytes) {
  for (std::size_t i = 0; i < bytes; ++i) out[i] = static_cast<unsigned char>(v >> (8 * i));
}

// An IEEE-style binary float of `exp_bits` exponent and `man_bits` mantissa bits in 16 bits
// (float16: 5, 10; bfloat16: 8, 7), decoded exactly.
inline double decode_float16(std::uint16_t bits, int exp_bits, int man_bits) {
  const int bias = (1 << (exp_bits - 1)) - 1;
  const int e = (bits >> man_bits) & ((1 << exp_bits) - 1);
  const int m = bits & ((1 << man_bits) - 1);
  const bool negative = (bits >> 15) != 0;
  double v;
  if (e == 0)
    v = std::ldexp(static_cast<double>(m), 1 - bias - man_bits);
  else if (e == (1 << exp_bits) - 1)
    v = m == 0 ? std::numeric_limits<double>::infinity() : std::numeric_limits<double>::quiet_NaN();
  else
    v = std::ldexp(static_cast<double>(m + (1 << man_bits)), e - bias - man_bits);
  return negative ? -v : v;
}

// x rounded to the nearest such float (ties to even), inf beyond its range, a quiet NaN for NaN.
// Exact arithmetic: the scalings are by powers of two and std::nearbyint rounds to nearest even in
// the default rounding mode.
inline std::uint16_t encode_float16(double x, int exp_bits, int man_bits) {
  const int bias = (1 << (exp_bits - 1)) - 1;
  const auto sign = static_cast<std::uint16_t>(std::signbit(x) ? 0x8000 : 0);
  const auto inf = static_cast<std::uint16_t>(((1 << exp_bits) - 1) << man_bits);
  if (std::isnan(x)) return static_cast<std::uint16_t>(sign | inf | (1 << (man_bits - 1)));
  const double a = std::fabs(x);
  if (std::isinf(a)) return static_cast<std::uint16_t>(sign | inf);
  const int emin = 1 - bias;
  if (a < std::ldexp(1.0, emin)) {  // subnormal (or rounds up to the smallest normal: same bits)
    const double m = std::nearbyint(std::ldexp(a, man_bits - emin));
    return static_cast<std::uint16_t>(sign | static_cast<std::uint16_t>(m));
  }
  int e2 = 0;
  const double f = std::frexp(a, &e2);  // a = f * 2^e2, f in [0.5, 1)
  int e = e2 - 1;
  double m = std::nearbyint(std::ldexp(2.0 * f - 1.0, man_bits));
  if (m == static_cast<double>(1 << man_bits)) {
    m = 0;
    ++e;
  }
  if (e > bias) return static_cast<std::uint16_t>(sign | inf);
  return static_cast<std::uint16_t>(sign | ((e + bias) << man_bits) | static_cast<int>(m));
}

}  // namespace detail

// Element i (in C order) as a double: exact for every dtype but I64 beyond 2^53. `t.data` must
// hold the element.
inline double tensor_element(const NamedTensor& t, std::size_t i) {
  const std::size_t size = dtype_size(t.dtype);
  const std::uint64_t raw = detail::load_le_bytes(t.data.data() + i * size, size);
  switch (t.dtype) {
    case DType::kF64: {
      double v;
      std::memcpy(&v, &raw, 8);
      return v;
    }
    case DType::kF32: {
      const auto bits = static_cast<std::uint32_t>(raw);
      float v;
      std::memcpy(&v, &bits, 4);
      return v;
    }
    case DType::kF16:
      return detail::decode_float16(static_cast<std::uint16_t>(raw), 5, 10);
    case DType::kBF16:
      return detail::decode_float16(static_cast<std::uint16_t>(raw), 8, 7);
    case DType::kI64:
      return static_cast<double>(static_cast<std::int64_t>(raw));
    case DType::kI32:
      return static_cast<std::int32_t>(static_cast<std::uint32_t>(raw));
    case DType::kI16:
      return static_cast<std::int16_t>(static_cast<std::uint16_t>(raw));
    case DType::kI8:
      return static_cast<std::int8_t>(static_cast<std::uint8_t>(raw));
    case DType::kU8:
    case DType::kBool:
      return static_cast<double>(raw);
  }
  return 0;
}

// Stores `v` as element i of a float tensor, converted to its dtype (rounded to nearest, ties to
// even; beyond the range: inf).
inline void set_tensor_element(NamedTensor& t, std::size_t i, double v) {
  const std::size_t size = dtype_size(t.dtype);
  std::uint64_t raw = 0;
  switch (t.dtype) {
    case DType::kF64:
      std::memcpy(&raw, &v, 8);
      break;
    case DType::kF32: {
      const auto f = static_cast<float>(v);
      std::uint32_t bits;
      std::memcpy(&bits, &f, 4);
      raw = bits;
      break;
    }
    case DType::kF16:
      raw = detail::encode_float16(v, 5, 10);
      break;
    case DType::kBF16:
      raw = detail::encode_float16(v, 8, 7);
      break;
    default:
      throw std::invalid_argument(std::string("set_tensor_element: tensor '") + t.name +
                                  "' has the non-float dtype " + dtype_name(t.dtype));
  }
  detail::store_le_bytes(t.data.data() + i * size, raw, size);
}

// A tensor of `shape` holding `count` values of `values` (C order) as `dtype` (a float type).
// Throws std::invalid_argument if count is not the shape's element count.
template <typename T>
NamedTensor make_tensor(std::string name, std::vector<std::int64_t> shape, const T* values,
                        std::size_t count, DType dtype = dtype_of<T>()) {
  NamedTensor t{std::move(name), std::move(shape), dtype, {}};
  std::uint64_t bytes = 0;
  if (!is_float_dtype(dtype) || !detail::checked_byte_count(t.shape, dtype_size(dtype), bytes) ||
      bytes != count * dtype_size(dtype))
    throw std::invalid_argument("make_tensor '" + t.name + "': " + std::to_string(count) +
                                " values for a " + dtype_name(dtype) + " tensor of shape " +
                                detail::shape_string(t.shape));
  t.data.resize(static_cast<std::size_t>(bytes));
  for (std::size_t i = 0; i < count; ++i) set_tensor_element(t, i, static_cast<double>(values[i]));
  return t;
}

// `t` with its elements converted to the float dtype `to` (rounded to nearest, ties to even).
// A copy when the dtype is already `to`.
inline NamedTensor converted(const NamedTensor& t, DType to) {
  if (!is_float_dtype(t.dtype) || !is_float_dtype(to))
    throw std::invalid_argument(std::string("converted: tensor '") + t.name + "' from " +
                                dtype_name(t.dtype) + " to " + dtype_name(to) +
                                ": only float dtypes convert");
  if (t.dtype == to) return t;
  NamedTensor out{t.name, t.shape, to, {}};
  const std::size_t n = t.data.size() / dtype_size(t.dtype);
  out.data.resize(n * dtype_size(to));
  for (std::size_t i = 0; i < n; ++i) set_tensor_element(out, i, tensor_element(t, i));
  return out;
}

}  // namespace simba
