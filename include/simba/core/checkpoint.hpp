// Binary checkpoint container: named sections of typed values in a little-endian file, protected
// by CRC-32 checksums and written atomically.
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

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "simba/core/crc32.hpp"
#include "simba/core/types.hpp"

namespace simba {

inline constexpr std::uint32_t kCheckpointFormatVersion = 1;
inline constexpr unsigned char kCheckpointMagic[8] = {0x89, 'S', 'I', 'M', 'B', 'A', '\r', '\n'};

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
// section opened last by begin_section(); section names are unique and non-empty. The writer stays
// usable after save(): more sections can be added and the file saved again.
class CheckpointWriter {
 public:
  CheckpointWriter() : buffer_(detail::kHeaderSize, 0) {}

  // Ends the current section (if any) and starts one called `name`.
  void begin_section(const std::string& name) {
    if (name.empty()) throw std::invalid_argument("CheckpointWriter: empty section name");
    if (name.size() > std::numeric_limits<std::uint32_t>::max())
      throw std::invalid_argument("CheckpointWriter: section name too long");
    for (const auto& existing : names_)
      if (existing == name)
        throw std::invalid_argument("CheckpointWriter: section '" + name + "' written twice");
    close_section();
    names_.push_back(name);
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

  // The complete file image as save() would write it.
  std::vector<unsigned char> bytes() {
    finish();
    std::vector<unsigned char> out = buffer_;
    const std::uint32_t crc = crc32(buffer_.data(), buffer_.size());
    out.resize(out.size() + 4);
    detail::store_le(out.data() + buffer_.size(), crc, 4);
    return out;
  }

  // Writes `path`.tmp, flushes and fsyncs it, then renames it over `path` (and fsyncs the
  // directory), so `path` always holds either the previous complete file or the new one. On failure
  // the temporary file is removed, `path` is untouched and CheckpointError(kIo) is thrown. Two
  // writers saving to the same path at the same time would share the temporary name: don't.
  void save(const std::string& path) {
    finish();
    unsigned char trailer[4];
    detail::store_le(trailer, crc32(buffer_.data(), buffer_.size()), 4);

    const std::string tmp = path + ".tmp";
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) fail(path, "cannot create '" + tmp + "': " + detail::errno_text(errno));
    const auto abandon = [&](const std::string& what) {
      const int error = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      fail(path, what + " '" + tmp + "': " + detail::errno_text(error));
    };
    if (!write_all(fd, buffer_.data(), buffer_.size()) || !write_all(fd, trailer, 4))
      abandon("cannot write");
    if (::fsync(fd) != 0) abandon("cannot fsync");
    if (::close(fd) != 0) {
      const int error = errno;
      ::unlink(tmp.c_str());
      fail(path, "cannot close '" + tmp + "': " + detail::errno_text(error));
    }
    if (::rename(tmp.c_str(), path.c_str()) != 0) {
      const int error = errno;
      ::unlink(tmp.c_str());
      fail(path, "cannot rename '" + tmp + "': " + detail::errno_text(error));
    }
    sync_directory_of(path);
  }

 private:
  [[noreturn]] static void fail(const std::string& path, const std::string& detail) {
    throw CheckpointError(CheckpointError::Kind::kIo, path, detail);
  }

  static bool write_all(int fd, const unsigned char* data, std::size_t size) {
    while (size > 0) {
      const ssize_t n = ::write(fd, data, size);
      if (n < 0 && errno == EINTR) continue;
      if (n == 0) errno = EIO;  // no progress and no error code: report it as an I/O error
      if (n <= 0) return false;
      data += n;
      size -= static_cast<std::size_t>(n);
    }
    return true;
  }

  // Makes the rename durable. Best effort: the file itself is already complete and synced.
  static void sync_directory_of(const std::string& path) {
    const auto slash = path.find_last_of('/');
    const std::string dir = slash == std::string::npos ? "."
                            : slash == 0               ? "/"
                                                       : path.substr(0, slash);
    const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0) return;
    ::fsync(fd);
    ::close(fd);
  }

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
  std::vector<std::string> names_;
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

// Reads a whole checkpoint file into memory and verifies it before anything is used: the magic,
// the header checksum, the version, the size (kTruncated when short), the file checksum and the
// section table. Only then are sections handed out.
class CheckpointReader {
 public:
  explicit CheckpointReader(std::string path) : path_(std::move(path)) {
    read_file();
    verify();
  }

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
  struct Section {
    std::string name;
    std::size_t offset;
    std::size_t size;
  };

  [[noreturn]] void fail(CheckpointError::Kind kind, const std::string& detail) const {
    throw CheckpointError(kind, path_, detail);
  }

  const Section* lookup(const std::string& name) const {
    for (const auto& s : sections_)
      if (s.name == name) return &s;
    return nullptr;
  }

  void read_file() {
    const int fd = ::open(path_.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) fail(CheckpointError::Kind::kIo, "cannot open: " + detail::errno_text(errno));
    struct stat st {};
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
      ::close(fd);
      fail(CheckpointError::Kind::kIo, "not a regular file");
    }
    bytes_.resize(static_cast<std::size_t>(st.st_size));
    std::size_t got = 0;
    while (got < bytes_.size()) {
      const ssize_t n = ::read(fd, bytes_.data() + got, bytes_.size() - got);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) {
        const int error = errno;
        ::close(fd);
        fail(CheckpointError::Kind::kIo, "cannot read: " + detail::errno_text(error));
      }
      if (n == 0) break;  // the file shrank while being read; the checks below see it
      got += static_cast<std::size_t>(n);
    }
    ::close(fd);
    bytes_.resize(got);
  }

  void verify() {
    using Kind = CheckpointError::Kind;
    const std::size_t n = bytes_.size();
    const unsigned char* b = bytes_.data();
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
    if (n < declared)
      fail(Kind::kTruncated, "the file has " + std::to_string(n) + " bytes, its header says " +
                                 std::to_string(declared));
    if (n > declared)
      fail(Kind::kCorrupt, std::to_string(n - declared) + " bytes after the end of the checkpoint");
    const std::size_t body_end = n - detail::kTrailerSize;
    const auto stored = static_cast<std::uint32_t>(detail::load_le(b + body_end, 4));
    if (stored != crc32(b, body_end)) fail(Kind::kCorrupt, "checksum mismatch");

    std::size_t pos = detail::kHeaderSize;
    while (pos < body_end) {
      if (body_end - pos < 4) fail(Kind::kCorrupt, "malformed section table");
      const std::uint64_t name_size = detail::load_le(b + pos, 4);
      pos += 4;
      if (name_size == 0 || body_end - pos < name_size + 8)
        fail(Kind::kCorrupt, "malformed section table");
      std::string name(reinterpret_cast<const char*>(b + pos), static_cast<std::size_t>(name_size));
      pos += static_cast<std::size_t>(name_size);
      const std::uint64_t size = detail::load_le(b + pos, 8);
      pos += 8;
      if (size > body_end - pos) fail(Kind::kCorrupt, "section '" + name + "' overruns the file");
      if (lookup(name) != nullptr) fail(Kind::kCorrupt, "section '" + name + "' appears twice");
      sections_.push_back({std::move(name), pos, static_cast<std::size_t>(size)});
      pos += static_cast<std::size_t>(size);
    }
  }

  std::string path_;
  std::vector<unsigned char> bytes_;
  std::vector<Section> sections_;
  std::uint32_t version_ = 0;
};

}  // namespace simba
