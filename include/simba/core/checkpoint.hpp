// Binary checkpoint container: named sections of typed values in a little-endian image, protected
// by CRC-32 checksums. An image goes to a file (written atomically, see atomic_file.hpp), to any
// std::ostream (e.g. inside a file or message of the user's own format) or to memory, and is read
// back from the same three sources.
//
// File format, version 1 (all integers little-endian):
//   offset  0  magic, 8 bytes: 0x89 'S' 'I' 'M' 'B' 'A' '\r' '\n'
//   offset  8  u32 format version
//   offset 12  u64 file size in bytes, header and trailer included
//   offset 20  u32 CRC-32 of bytes [0, 20)
//   offset 24  sections, each: u32 name length, name bytes, u64 payload length, payload
//   last 4     u32 CRC-32 of every preceding byte
// The first 24 bytes keep this meaning in every version, so any reader can tell a file from a newer
// version (kVersion) from a damaged one (kCorrupt). The header has its own checksum so that a
// damaged size field is reported as corruption, not as truncation. Section payloads are sequences
// of tagged values (a one-byte type tag, then the value), so reading a value of the wrong type is
// reported instead of silently reinterpreting bytes.
#pragma once

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <istream>
#include <limits>
#include <new>
#include <ostream>
#include <set>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "simba/core/atomic_file.hpp"  // defines SIMBA_POSIX_IO and includes the POSIX headers
#include "simba/core/crc32.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"

namespace simba {

inline constexpr std::uint32_t kCheckpointFormatVersion = 1;
inline constexpr unsigned char kCheckpointMagic[8] = {0x89, 'S', 'I', 'M', 'B', 'A', '\r', '\n'};

// Upper bound on the number of sections in a checkpoint (65536). The library's own checkpoints have
// at most 17 (a trainer of SimbaV2 SAC with two critics); the rest is room for a user's own
// sections, which name parts of a state, not records (a table of records is an array in one
// section). A file with more is refused as corrupt, which also bounds the memory the section table
// takes, whatever the file's size; the writer refuses to write more.
inline constexpr std::size_t kMaxCheckpointSections = std::size_t{1} << 16;

// Upper bound on the size a header may declare (1 TiB). A larger one is refused as corrupt before
// anything is allocated.
inline constexpr std::uint64_t kMaxCheckpointBytes = std::uint64_t{1} << 40;

// Upper bound on every counter stored in a checkpoint (steps, updates, episodes, window counts):
// 2^53, so that a count is exact as a double and can be incremented for centuries without
// overflowing std::int64_t. Larger (or negative) counts are refused on load.
inline constexpr std::int64_t kMaxCheckpointCount = std::int64_t{1} << 53;

// What went wrong while reading or writing a checkpoint.
//   kIo        the file could not be opened, read, written, synced or renamed
//   kTruncated the file is shorter than its header says (or than a header)
//   kCorrupt   bad magic, a checksum mismatch, or a malformed section table
//   kVersion   an intact file written in a format version this code cannot read
//   kLayout    an intact file whose content does not fit what is being loaded: a missing section,
//              a value of another type or size, different parameter groups, invalid statistics
enum class CheckpointErrorKind { kIo, kTruncated, kCorrupt, kVersion, kLayout };

inline const char* to_string(CheckpointErrorKind kind) {
  switch (kind) {
    case CheckpointErrorKind::kIo:
      return "I/O error";
    case CheckpointErrorKind::kTruncated:
      return "truncated";
    case CheckpointErrorKind::kCorrupt:
      return "corrupt";
    case CheckpointErrorKind::kVersion:
      return "unsupported version";
    case CheckpointErrorKind::kLayout:
      return "layout mismatch";
  }
  return "unknown";
}

// Thrown by everything in this header. what() reads "checkpoint '<path>': <kind>: <detail>".
class CheckpointError : public std::runtime_error {
 public:
  using Kind = CheckpointErrorKind;

  CheckpointError(Kind kind, const std::string& path, const std::string& detail)
      : std::runtime_error("checkpoint '" + path + "': " + to_string(kind) + ": " + detail),
        kind_(kind),
        path_(path) {}

  Kind kind() const { return kind_; }
  const std::string& path() const { return path_; }

 private:
  Kind kind_;
  std::string path_;
};

namespace detail {

// Type tags of the values inside a section payload.
enum class CheckpointTag : unsigned char {
  kU32 = 1,
  kU64 = 2,
  kI64 = 3,
  kF32 = 4,
  kF64 = 5,
  kString = 6,
  kF32Array = 7,
  kF64Array = 8,
};

inline const char* tag_name(CheckpointTag tag) {
  switch (tag) {
    case CheckpointTag::kU32:
      return "u32";
    case CheckpointTag::kU64:
      return "u64";
    case CheckpointTag::kI64:
      return "i64";
    case CheckpointTag::kF32:
      return "f32";
    case CheckpointTag::kF64:
      return "f64";
    case CheckpointTag::kString:
      return "string";
    case CheckpointTag::kF32Array:
      return "f32 array";
    case CheckpointTag::kF64Array:
      return "f64 array";
  }
  return "unknown";
}

template <typename Scalar>
constexpr CheckpointTag array_tag() {
  static_assert(std::is_same_v<Scalar, float> || std::is_same_v<Scalar, double>,
                "checkpoint arrays hold float or double");
  return std::is_same_v<Scalar, float> ? CheckpointTag::kF32Array : CheckpointTag::kF64Array;
}

inline constexpr std::size_t kHeaderSize = 24;
inline constexpr std::size_t kTrailerSize = 4;

inline bool host_is_little_endian() {
  const std::uint32_t one = 1;
  unsigned char first = 0;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

inline void store_le(unsigned char* out, std::uint64_t value, std::size_t bytes) {
  for (std::size_t i = 0; i < bytes; ++i) out[i] = static_cast<unsigned char>(value >> (8 * i));
}

inline std::uint64_t load_le(const unsigned char* in, std::size_t bytes) {
  std::uint64_t value = 0;
  for (std::size_t i = 0; i < bytes; ++i) value |= std::uint64_t{in[i]} << (8 * i);
  return value;
}

inline std::string errno_text(int error) { return std::strerror(error); }

}  // namespace detail

// Builds a checkpoint in memory, then save() writes it atomically. Values are appended to the
// section opened last by begin_section(); section names are unique and non-empty, and there are at
// most kMaxCheckpointSections sections (begin_section throws std::invalid_argument otherwise). The
// writer stays usable after save(): more sections can be added and the file saved again.
class CheckpointWriter {
 public:
  CheckpointWriter() : buffer_(detail::kHeaderSize, 0) {}

  // Ends the current section (if any) and starts one called `name`.
  void begin_section(const std::string& name) {
    if (name.empty()) throw std::invalid_argument("CheckpointWriter: empty section name");
    if (name.size() > std::numeric_limits<std::uint32_t>::max())
      throw std::invalid_argument("CheckpointWriter: section name too long");
    if (names_.count(name) != 0)
      throw std::invalid_argument("CheckpointWriter: section '" + name + "' written twice");
    if (names_.size() == kMaxCheckpointSections)
      throw std::invalid_argument("CheckpointWriter: section '" + name + "' would be section " +
                                  std::to_string(names_.size() + 1) + ", more than the limit of " +
                                  std::to_string(kMaxCheckpointSections));
    close_section();
    names_.insert(name);
    put_le(name.size(), 4);
    put_bytes(name.data(), name.size());
    length_at_ = buffer_.size();
    put_le(0, 8);  // payload length, patched by close_section()
    open_ = true;
  }

  void write_u32(std::uint32_t v) { put_tagged(detail::CheckpointTag::kU32, v, 4); }
  void write_u64(std::uint64_t v) { put_tagged(detail::CheckpointTag::kU64, v, 8); }
  void write_i64(std::int64_t v) {
    put_tagged(detail::CheckpointTag::kI64, static_cast<std::uint64_t>(v), 8);
  }
  void write_f32(float v) {
    std::uint32_t bits;
    std::memcpy(&bits, &v, 4);
    put_tagged(detail::CheckpointTag::kF32, bits, 4);
  }
  void write_f64(double v) {
    std::uint64_t bits;
    std::memcpy(&bits, &v, 8);
    put_tagged(detail::CheckpointTag::kF64, bits, 8);
  }
  void write_string(const std::string& s) {
    put_tagged(detail::CheckpointTag::kString, s.size(), 8);
    put_bytes(s.data(), s.size());
  }

  // `count` float or double values, bit-exact.
  template <typename Scalar>
  void write_array(const Scalar* data, std::size_t count) {
    put_tagged(detail::array_tag<Scalar>(), count, 8);
    if (detail::host_is_little_endian()) {
      put_bytes(data, count * sizeof(Scalar));
      return;
    }
    for (std::size_t i = 0; i < count; ++i) {
      std::conditional_t<sizeof(Scalar) == 4, std::uint32_t, std::uint64_t> bits;
      std::memcpy(&bits, data + i, sizeof(Scalar));
      put_le(bits, sizeof(Scalar));
    }
  }
  // A vector, matrix or array, as its elements in storage order (column-major for matrices; the
  // reader must know the shape).
  template <typename Derived>
  void write_array(const Eigen::PlainObjectBase<Derived>& m) {
    static_assert(!Derived::IsRowMajor || Derived::RowsAtCompileTime == 1,
                  "write_array expects column-major storage");
    write_array(m.data(), static_cast<std::size_t>(m.size()));
  }

  // The complete checkpoint image: what save() writes to a file and write() to a stream.
  std::vector<unsigned char> bytes() {
    const Sealed sealed(*this);
    return buffer_;
  }
  std::string str() {
    const Sealed sealed(*this);
    return std::string(reinterpret_cast<const char*>(buffer_.data()), buffer_.size());
  }

  // Writes the image to `out` at its current position, e.g. into a file or message of the user's
  // own format: CheckpointReader::from_stream reads exactly these bytes back and stops after them.
  // Throws CheckpointError(kIo) naming `name` when the stream fails.
  void write(std::ostream& out, const std::string& name = "<stream>") {
    const Sealed sealed(*this);
    out.write(reinterpret_cast<const char*>(buffer_.data()),
              static_cast<std::streamsize>(buffer_.size()));
    if (!out) fail(name, "cannot write to the stream");
  }

  // Replaces `path` atomically by the image (write_file_atomically: a fresh temporary created
  // exclusively in the same directory, never through an existing link, synced and renamed over
  // `path`), so `path` always holds either the previous complete file or the new one. On failure
  // `path` is untouched, no temporary is left and CheckpointError(kIo) is thrown.
  void save(const std::string& path) {
    const Sealed sealed(*this);
    try {
      write_file_atomically(path, buffer_.data(), buffer_.size());
    } catch (const std::runtime_error& e) {
      fail(path, e.what());
    }
  }

 private:
  [[noreturn]] static void fail(const std::string& path, const std::string& detail) {
    throw CheckpointError(CheckpointError::Kind::kIo, path, detail);
  }

  // Completes the header and appends the trailer for as long as it lives, so the image can be
  // written without copying it; removes the trailer again so that more sections can follow.
  class Sealed {
   public:
    explicit Sealed(CheckpointWriter& w) : w_(w) {
      w_.finish();
      const std::uint32_t crc = crc32(w_.buffer_.data(), w_.buffer_.size());
      w_.put_le(crc, detail::kTrailerSize);
    }
    ~Sealed() { w_.buffer_.resize(w_.buffer_.size() - detail::kTrailerSize); }
    Sealed(const Sealed&) = delete;
    Sealed& operator=(const Sealed&) = delete;

   private:
    CheckpointWriter& w_;
  };

  void require_section() const {
    if (!open_) throw std::logic_error("CheckpointWriter: value written before begin_section()");
  }

  void put_tagged(detail::CheckpointTag tag, std::uint64_t value, std::size_t bytes) {
    require_section();
    buffer_.push_back(static_cast<unsigned char>(tag));
    put_le(value, bytes);
  }

  void put_le(std::uint64_t value, std::size_t bytes) {
    const std::size_t at = buffer_.size();
    buffer_.resize(at + bytes);
    detail::store_le(buffer_.data() + at, value, bytes);
  }

  void put_bytes(const void* data, std::size_t size) {
    const auto* p = static_cast<const unsigned char*>(data);
    buffer_.insert(buffer_.end(), p, p + size);
  }

  // Patches the open section's payload length; idempotent.
  void close_section() {
    if (!open_) return;
    detail::store_le(buffer_.data() + length_at_, buffer_.size() - length_at_ - 8, 8);
  }

  // Patches the open section's length and fills in the header.
  void finish() {
    close_section();
    unsigned char* h = buffer_.data();
    std::memcpy(h, kCheckpointMagic, 8);
    detail::store_le(h + 8, kCheckpointFormatVersion, 4);
    detail::store_le(h + 12, buffer_.size() + detail::kTrailerSize, 8);
    detail::store_le(h + 20, crc32(h, 20), 4);
  }

  std::vector<unsigned char> buffer_;  // header placeholder, then the sections; no trailer
  std::set<std::string> names_;        // for the duplicate check, O(log n) per section
  std::size_t length_at_ = 0;
  bool open_ = false;
};

// Sequential, bounds-checked reading of one section's values. Views the CheckpointReader's buffer:
// the reader must outlive it. A value of another type than asked for, or a read past the end of
// the section, throws CheckpointError(kLayout).
class SectionReader {
 public:
  SectionReader(const unsigned char* data, std::size_t size, std::string path, std::string name)
      : data_(data), size_(size), path_(std::move(path)), name_(std::move(name)) {}

  const std::string& name() const { return name_; }
  std::size_t remaining() const { return size_ - pos_; }
  bool at_end() const { return pos_ == size_; }

  std::uint32_t read_u32() {
    return static_cast<std::uint32_t>(tagged(detail::CheckpointTag::kU32, 4));
  }
  std::uint64_t read_u64() { return tagged(detail::CheckpointTag::kU64, 8); }
  std::int64_t read_i64() {
    return static_cast<std::int64_t>(tagged(detail::CheckpointTag::kI64, 8));
  }
  float read_f32() {
    const auto bits = static_cast<std::uint32_t>(tagged(detail::CheckpointTag::kF32, 4));
    float v;
    std::memcpy(&v, &bits, 4);
    return v;
  }
  double read_f64() {
    const std::uint64_t bits = tagged(detail::CheckpointTag::kF64, 8);
    double v;
    std::memcpy(&v, &bits, 8);
    return v;
  }
  std::string read_string() {
    const std::uint64_t n = tagged(detail::CheckpointTag::kString, 8);
    need(n, "string");
    std::string s(reinterpret_cast<const char*>(data_ + pos_), static_cast<std::size_t>(n));
    pos_ += static_cast<std::size_t>(n);
    return s;
  }

  // Reads an array of exactly `count` Scalars into `out`; another length is a kLayout error.
  template <typename Scalar>
  void read_array(Scalar* out, std::size_t count) {
    const std::uint64_t n = array_count<Scalar>();
    if (n != count)
      fail(std::string("a ") + detail::tag_name(detail::array_tag<Scalar>()) + " of " +
           std::to_string(n) + " elements where " + std::to_string(count) + " are expected");
    copy_elements(out, count);
  }

  // Reads an array of any length.
  template <typename Scalar>
  Vector<Scalar> read_vector() {
    const std::uint64_t n = array_count<Scalar>();
    Vector<Scalar> v(static_cast<Index>(n));
    copy_elements(v.data(), static_cast<std::size_t>(n));
    return v;
  }

  // A count in [0, max]; kLayout naming `what` otherwise.
  std::int64_t read_count(const char* what, std::int64_t max = kMaxCheckpointCount) {
    const std::int64_t v = read_i64();
    if (v < 0 || v > max)
      fail(std::string(what) + " is " + std::to_string(v) + ", outside [0, " + std::to_string(max) +
           "]");
    return v;
  }

  // A finite double; kLayout naming `what` otherwise.
  double read_finite_f64(const char* what) {
    const double v = read_f64();
    if (!std::isfinite(v)) fail(std::string(what) + " is not finite");
    return v;
  }

  // A random engine state written as rng_state() text. Refused (kLayout naming `what`) unless the
  // text is exactly what rng_state() writes for the engine it parses to (no trailing or missing
  // characters) and the engine is not the degenerate all-zero state, which draws only zeros.
  Rng read_rng(const char* what) {
    const std::string text = read_string();
    Rng rng;
    if (!parse_rng_state(text, rng)) fail(std::string("malformed ") + what + " state");
    return rng;
  }

  // True when `text` is rng_state() of a non-degenerate engine, which is then stored in `out`.
  static bool parse_rng_state(const std::string& text, Rng& out) {
    Rng parsed;
    try {
      set_rng_state(parsed, text);
    } catch (const std::invalid_argument&) {
      return false;
    }
    if (rng_state(parsed) != text) return false;
    // A state whose next n outputs are all zero is the zero state (tempering is a bijection and
    // n consecutive words determine the state); it would never draw anything else.
    Rng probe = parsed;
    bool all_zero = true;
    for (std::size_t i = 0; i < Rng::state_size && all_zero; ++i) all_zero = probe() == 0;
    if (all_zero) return false;
    out = parsed;
    return true;
  }

  // Throws kLayout unless every value of the section has been read.
  void expect_end() const {
    if (!at_end()) fail(std::to_string(remaining()) + " unread bytes at the end of the section");
  }

  [[noreturn]] void fail(const std::string& detail) const {
    throw CheckpointError(CheckpointError::Kind::kLayout, path_,
                          "section '" + name_ + "': " + detail);
  }

 private:
  void need(std::uint64_t bytes, const char* what) const {
    if (bytes > remaining())
      fail(std::string("the section ends inside a ") + what + " (" + std::to_string(bytes) +
           " bytes needed, " + std::to_string(remaining()) + " left)");
  }

  std::uint64_t tagged(detail::CheckpointTag expected, std::size_t bytes) {
    if (at_end())
      fail(std::string("a ") + detail::tag_name(expected) + " is expected after the last value");
    const auto found = static_cast<detail::CheckpointTag>(data_[pos_]);
    if (found != expected)
      fail(std::string("a ") + detail::tag_name(expected) + " is expected, found a " +
           detail::tag_name(found));
    need(1 + bytes, detail::tag_name(expected));
    const std::uint64_t v = detail::load_le(data_ + pos_ + 1, bytes);
    pos_ += 1 + bytes;
    return v;
  }

  template <typename Scalar>
  std::uint64_t array_count() {
    const std::uint64_t n = tagged(detail::array_tag<Scalar>(), 8);
    if (n > remaining() / sizeof(Scalar))
      fail(std::string("the section ends inside a ") +
           detail::tag_name(detail::array_tag<Scalar>()) + " of " + std::to_string(n) +
           " elements (" + std::to_string(remaining()) + " bytes left)");
    return n;
  }

  template <typename Scalar>
  void copy_elements(Scalar* out, std::size_t count) {
    const unsigned char* p = data_ + pos_;
    if (detail::host_is_little_endian()) {
      if (count > 0) std::memcpy(out, p, count * sizeof(Scalar));
    } else {
      for (std::size_t i = 0; i < count; ++i) {
        auto bits =
            static_cast<std::conditional_t<sizeof(Scalar) == 4, std::uint32_t, std::uint64_t>>(
                detail::load_le(p + i * sizeof(Scalar), sizeof(Scalar)));
        std::memcpy(out + i, &bits, sizeof(Scalar));
      }
    }
    pos_ += count * sizeof(Scalar);
  }

  const unsigned char* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
  std::string path_;
  std::string name_;
};

// Reads a whole checkpoint into memory and verifies it before anything is used. The header comes
// first: the magic, the header checksum, the version and the declared size (which must not exceed
// kMaxCheckpointBytes and must match the file's size), and only then is the body read and
// allocated; then the checksum and the section table are checked (at most kMaxCheckpointSections
// sections with distinct names, else kCorrupt). Only then are sections handed out, looked up by
// name in O(log n). Sources: a file path (the constructor), a stream or a memory buffer
// (from_stream, from_memory); errors name the path, or the `name` given for a stream or buffer.
//
// A path must name a regular file: a FIFO, a device or a directory is refused (kIo) without
// blocking (POSIX: opened with O_NONBLOCK and checked with fstat before any read).
class CheckpointReader {
 public:
  explicit CheckpointReader(std::string path) : path_(std::move(path)) { read_file(); }

  // Reads one checkpoint from `in`'s current position and leaves `in` just after it, so a
  // checkpoint can sit inside a larger stream (CheckpointWriter::write). A stream that ends before
  // the declared size is kTruncated, a failing stream kIo.
  static CheckpointReader from_stream(std::istream& in, std::string name = "<stream>") {
    CheckpointReader r(std::move(name), Unread{});
    r.read_stream(in, /*known_size=*/false, 0);
    return r;
  }

  // A whole buffer holding exactly one checkpoint (bytes after it are kCorrupt, as in a file).
  static CheckpointReader from_memory(const void* data, std::size_t size,
                                      std::string name = "<memory>") {
    CheckpointReader r(std::move(name), Unread{});
    const auto* b = static_cast<const unsigned char*>(data);
    const std::size_t declared = r.check_header(b, size, size);
    r.bytes_.assign(b, b + declared);
    r.verify_body();
    return r;
  }
  static CheckpointReader from_memory(const std::vector<unsigned char>& bytes,
                                      std::string name = "<memory>") {
    return from_memory(bytes.data(), bytes.size(), std::move(name));
  }
  static CheckpointReader from_memory(const std::string& bytes, std::string name = "<memory>") {
    return from_memory(bytes.data(), bytes.size(), std::move(name));
  }

  // The name errors use: the path, or the name given for a stream or buffer.
  const std::string& path() const { return path_; }
  std::uint32_t version() const { return version_; }

  // Section names in file order.
  std::vector<std::string> section_names() const {
    std::vector<std::string> names;
    for (const auto& s : sections_) names.push_back(s.name);
    return names;
  }

  bool has_section(const std::string& name) const { return lookup(name) != nullptr; }

  // A reader positioned at the start of section `name`; throws kLayout if there is none.
  SectionReader section(const std::string& name) const {
    const Section* s = lookup(name);
    if (s == nullptr) fail(CheckpointError::Kind::kLayout, "no section named '" + name + "'");
    return SectionReader(bytes_.data() + s->offset, s->size, path_, s->name);
  }

 private:
  struct Unread {};
  CheckpointReader(std::string name, Unread) : path_(std::move(name)) {}

  struct Section {
    std::string name;
    std::size_t offset;
    std::size_t size;
  };

  [[noreturn]] void fail(CheckpointError::Kind kind, const std::string& detail) const {
    throw CheckpointError(kind, path_, detail);
  }

  // Binary search in by_name_: O(log n) name comparisons.
  const Section* lookup(const std::string& name) const {
    const auto it = std::lower_bound(
        by_name_.begin(), by_name_.end(), name,
        [this](std::size_t i, const std::string& key) { return sections_[i].name < key; });
    if (it == by_name_.end() || sections_[*it].name != name) return nullptr;
    return &sections_[*it];
  }

  // Checks the first min(n, kHeaderSize) bytes and returns the declared size. `available` is the
  // size of the whole source when known (a file or buffer), else SIZE_MAX.
  std::size_t check_header(const unsigned char* b, std::size_t n, std::size_t available) {
    using Kind = CheckpointError::Kind;
    // A prefix of the magic is a truncated checkpoint; anything else is not a checkpoint.
    if (n > 0 && std::memcmp(b, kCheckpointMagic, std::min<std::size_t>(n, 8)) != 0)
      fail(Kind::kCorrupt, "bad magic number (not a simba checkpoint)");
    if (n < detail::kHeaderSize)
      fail(Kind::kTruncated, "the file has " + std::to_string(n) + " bytes, less than a header");
    const auto header_crc = static_cast<std::uint32_t>(detail::load_le(b + 20, 4));
    if (header_crc != crc32(b, 20)) fail(Kind::kCorrupt, "header checksum mismatch");
    version_ = static_cast<std::uint32_t>(detail::load_le(b + 8, 4));
    if (version_ != kCheckpointFormatVersion)
      fail(Kind::kVersion, "format version " + std::to_string(version_) + ", this code reads " +
                               std::to_string(kCheckpointFormatVersion));
    const std::uint64_t declared = detail::load_le(b + 12, 8);
    if (declared < detail::kHeaderSize + detail::kTrailerSize)
      fail(Kind::kCorrupt, "the header declares an impossible size " + std::to_string(declared));
    if (declared > kMaxCheckpointBytes)
      fail(Kind::kCorrupt, "the header declares " + std::to_string(declared) +
                               " bytes, more than the limit of " +
                               std::to_string(kMaxCheckpointBytes));
    if (available != std::numeric_limits<std::size_t>::max()) {
      if (available < declared)
        fail(Kind::kTruncated, "the file has " + std::to_string(available) +
                                   " bytes, its header says " + std::to_string(declared));
      if (available > declared)
        fail(Kind::kCorrupt,
             std::to_string(available - declared) + " bytes after the end of the checkpoint");
    }
    return static_cast<std::size_t>(declared);
  }

  // Reads a header, checks it, then reads the rest of the declared size in bounded chunks (so a
  // lying size in a short stream costs no more memory than the stream holds).
  void read_stream(std::istream& in, bool known_size, std::size_t size) {
    using Kind = CheckpointError::Kind;
    unsigned char header[detail::kHeaderSize];
    in.read(reinterpret_cast<char*>(header), detail::kHeaderSize);
    if (in.bad()) fail(Kind::kIo, "cannot read the stream");
    const auto got = static_cast<std::size_t>(in.gcount());
    const std::size_t declared =
        check_header(header, got, known_size ? size : std::numeric_limits<std::size_t>::max());
    allocate_and_read(declared, header, [&](unsigned char* out, std::size_t want) {
      in.read(reinterpret_cast<char*>(out), static_cast<std::streamsize>(want));
      if (in.bad()) fail(Kind::kIo, "cannot read the stream");
      return static_cast<std::size_t>(in.gcount());
    });
    verify_body();
  }

  // bytes_ = the header, then up to declared - header bytes from `read_some` (returns how many
  // it read, 0 at the end), growing in chunks of at most 64 MiB.
  template <typename ReadSome>
  void allocate_and_read(std::size_t declared, const unsigned char* header, ReadSome read_some) {
    using Kind = CheckpointError::Kind;
    constexpr std::size_t kChunk = std::size_t{64} << 20;
    try {
      bytes_.assign(header, header + detail::kHeaderSize);
      while (bytes_.size() < declared) {
        const std::size_t at = bytes_.size();
        const std::size_t want = std::min(kChunk, declared - at);
        bytes_.resize(at + want);
        const std::size_t got = read_some(bytes_.data() + at, want);
        bytes_.resize(at + got);
        if (got == 0) break;
      }
    } catch (const std::bad_alloc&) {
      bytes_.clear();
      bytes_.shrink_to_fit();
      fail(Kind::kIo, "cannot allocate " + std::to_string(declared) + " bytes");
    }
    if (bytes_.size() < declared)
      fail(Kind::kTruncated, "the file has " + std::to_string(bytes_.size()) +
                                 " bytes, its header says " + std::to_string(declared));
  }

  void read_file() {
    using Kind = CheckpointError::Kind;
#if SIMBA_POSIX_IO
    // O_NONBLOCK: opening a FIFO without a writer returns at once instead of waiting for one.
    const int fd = ::open(path_.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
    if (fd < 0) fail(Kind::kIo, "cannot open: " + detail::errno_text(errno));
    struct stat st {};
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
      ::close(fd);
      fail(Kind::kIo, "not a regular file");
    }
    struct Closer {
      int fd;
      ~Closer() { ::close(fd); }
    } closer{fd};
    const auto size = static_cast<std::size_t>(st.st_size);
    const auto read_some = [&](unsigned char* out, std::size_t want) -> std::size_t {
      std::size_t got = 0;
      while (got < want) {
        const ssize_t n = ::read(fd, out + got, want - got);
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) fail(Kind::kIo, "cannot read: " + detail::errno_text(errno));
        if (n == 0) break;  // the file shrank while being read; the checks see it
        got += static_cast<std::size_t>(n);
      }
      return got;
    };
    unsigned char header[detail::kHeaderSize];
    const std::size_t got = read_some(header, detail::kHeaderSize);
    const std::size_t declared = check_header(header, got, got < detail::kHeaderSize ? got : size);
    allocate_and_read(declared, header, read_some);
    verify_body();
#else
    namespace fs = std::filesystem;
    std::error_code ec;
    const fs::file_status st = fs::status(path_, ec);
    if (ec || !fs::exists(st)) fail(Kind::kIo, "cannot open: no such file");
    if (!fs::is_regular_file(st)) fail(Kind::kIo, "not a regular file");
    const std::uintmax_t size = fs::file_size(path_, ec);
    if (ec) fail(Kind::kIo, "cannot determine the size: " + ec.message());
    std::ifstream in(path_, std::ios::binary);
    if (!in) fail(Kind::kIo, "cannot open");
    read_stream(in, true, static_cast<std::size_t>(size));
#endif
  }

  // The body checksum and the section table of bytes_ (whose header check_header accepted), in
  // O(n log n) for n sections: the table is walked once (its structure first: a malformed entry or
  // an overrun is reported before the names are looked at), at most kMaxCheckpointSections entries
  // are kept, then the names are sorted to find duplicates and for lookup().
  void verify_body() {
    using Kind = CheckpointError::Kind;
    const std::size_t n = bytes_.size();
    const unsigned char* b = bytes_.data();
    const std::size_t body_end = n - detail::kTrailerSize;
    const auto stored = static_cast<std::uint32_t>(detail::load_le(b + body_end, 4));
    if (stored != crc32(b, body_end)) fail(Kind::kCorrupt, "checksum mismatch");

    std::size_t pos = detail::kHeaderSize;
    std::size_t count = 0;  // sections in the table, kept or not
    while (pos < body_end) {
      if (body_end - pos < 4) fail(Kind::kCorrupt, "malformed section table");
      const std::uint64_t name_size = detail::load_le(b + pos, 4);
      pos += 4;
      if (name_size == 0 || body_end - pos < name_size + 8)
        fail(Kind::kCorrupt, "malformed section table");
      const auto* name = reinterpret_cast<const char*>(b + pos);
      const auto name_length = static_cast<std::size_t>(name_size);
      pos += name_length;
      const std::uint64_t size = detail::load_le(b + pos, 8);
      pos += 8;
      if (size > body_end - pos)
        fail(Kind::kCorrupt, "section '" + std::string(name, name_length) + "' overruns the file");
      if (count < kMaxCheckpointSections)
        sections_.push_back({std::string(name, name_length), pos, static_cast<std::size_t>(size)});
      ++count;
      pos += static_cast<std::size_t>(size);
    }
    if (count > kMaxCheckpointSections)
      fail(Kind::kCorrupt, "the file has " + std::to_string(count) + " sections, more than the " +
                               "limit of " + std::to_string(kMaxCheckpointSections));
    index_sections();
  }

  // Sorts by_name_ by (name, file position) and refuses a name that appears twice, naming the
  // first section (in file order) whose name an earlier section has.
  void index_sections() {
    by_name_.resize(sections_.size());
    for (std::size_t i = 0; i < by_name_.size(); ++i) by_name_[i] = i;
    std::sort(by_name_.begin(), by_name_.end(), [this](std::size_t i, std::size_t j) {
      const int c = sections_[i].name.compare(sections_[j].name);
      return c < 0 || (c == 0 && i < j);
    });
    std::size_t repeat = sections_.size();
    for (std::size_t k = 1; k < by_name_.size(); ++k)
      if (sections_[by_name_[k]].name == sections_[by_name_[k - 1]].name)
        repeat = std::min(repeat, by_name_[k]);
    if (repeat < sections_.size())
      fail(CheckpointError::Kind::kCorrupt,
           "section '" + sections_[repeat].name + "' appears twice");
  }

  std::string path_;
  std::vector<unsigned char> bytes_;
  std::vector<Section> sections_;     // in file order
  std::vector<std::size_t> by_name_;  // indices into sections_, sorted by name
  std::uint32_t version_ = 0;
};

}  // namespace simba
