// safetensors files (https://github.com/huggingface/safetensors): read and write named tensors on
// streams, memory and files; file saves are atomic (atomic_file.hpp). docs/weights.md.
//
// Format: u64 little-endian N, then N bytes of a JSON object (UTF-8), then the data. The object
// maps each tensor name to {"dtype": "F32", "shape": [2, 3], "data_offsets": [begin, end]} (byte
// offsets into the data) and may hold "__metadata__": {string: string}. The writer pads the JSON
// with spaces so that the data starts at a multiple of 8 bytes, as the reference writer does.
//
// The reader trusts nothing in its input. It refuses (WeightsError, naming the source and what is
// wrong, before allocating for it):
//   - a header length under 2 or over kMaxSafetensorsHeaderBytes (100,000,000, the reference's
//     limit), or longer than the source (kTruncated when the source's size is known or it ends);
//   - JSON outside the subset the format uses: the top-level value must be an object beginning at
//     the first byte; strings must be valid UTF-8 (escapes included, surrogates paired); tensor
//     fields are exactly dtype (a known name), shape (at most kMaxSafetensorsRank non-negative
//     integers) and data_offsets (two), integers are plain digits up to 2^53; duplicate names or
//     fields; anything after the object but spaces and JSON whitespace;
//   - a shape whose byte count passes 2^62, or differs from end - begin for its dtype ("wrong dtype
//     size"); offsets that end before they begin, overlap, leave a gap, do not start at 0;
//   - data that ends before the last tensor (kTruncated), or (memory and files, whose size is
//     known) bytes after it.
// Memory grows only as bytes arrive (read_bounded), so a lying header in a short stream costs about
// what the stream holds; memory and files are checked against their size before anything is read.
//
// The JSON parser is a small strict one for exactly this grammar rather than nlohmann/json: the
// library's headers depend on Eigen alone, duplicate keys must be refused (nlohmann keeps the last
// one silently), and every bound above is checked while parsing (docs/weights.md#json).
#pragma once

#include <algorithm>
#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <istream>
#include <limits>
#include <new>
#include <ostream>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "simba/core/atomic_file.hpp"  // defines SIMBA_POSIX_IO and includes the POSIX headers
#include "simba/io/tensor.hpp"

namespace simba {

inline constexpr std::uint64_t kMaxSafetensorsHeaderBytes = 100'000'000;
inline constexpr std::size_t kMaxSafetensorsRank = 64;

// Key/value strings of "__metadata__", in file order.
using SafetensorsMetadata = std::vector<std::pair<std::string, std::string>>;

struct Safetensors {
  std::vector<NamedTensor> tensors;  // in the order of their data in the file
  SafetensorsMetadata metadata;
};

namespace detail {

// True if s is valid UTF-8 (no overlong forms, no surrogates, nothing past U+10FFFF).
inline bool valid_utf8(const std::string& s) {
  std::size_t i = 0;
  const std::size_t n = s.size();
  while (i < n) {
    const auto c = static_cast<unsigned char>(s[i]);
    std::size_t len;
    std::uint32_t cp;
    if (c < 0x80) {
      ++i;
      continue;
    } else if (c >= 0xC2 && c <= 0xDF) {
      len = 2;
      cp = c & 0x1F;
    } else if (c >= 0xE0 && c <= 0xEF) {
      len = 3;
      cp = c & 0x0F;
    } else if (c >= 0xF0 && c <= 0xF4) {
      len = 4;
      cp = c & 0x07;
    } else {
      return false;
    }
    if (n - i < len) return false;
    for (std::size_t k = 1; k < len; ++k) {
      const auto d = static_cast<unsigned char>(s[i + k]);
      if ((d & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (d & 0x3F);
    }
    if ((len == 3 && cp < 0x800) || (len == 4 && (cp < 0x10000 || cp > 0x10FFFF)) ||
        (cp >= 0xD800 && cp <= 0xDFFF))
      return false;
    i += len;
  }
  return true;
}

inline void append_utf8(std::string& out, std::uint32_t cp) {
  if (cp < 0x80) {
    out += static_cast<char>(cp);
  } else if (cp < 0x800) {
    out += static_cast<char>(0xC0 | (cp >> 6));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else if (cp < 0x10000) {
    out += static_cast<char>(0xE0 | (cp >> 12));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else {
    out += static_cast<char>(0xF0 | (cp >> 18));
    out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  }
}

// One tensor's entry in the header.
struct SafetensorsEntry {
  std::string name;
  DType dtype = DType::kF32;
  std::vector<std::int64_t> shape;
  std::uint64_t begin = 0;
  std::uint64_t end = 0;
};

// The strict parser of the header's JSON (see the top of this header). Fixed nesting (object of
// objects of arrays), so no recursion and no depth to bound.
class SafetensorsHeaderParser {
 public:
  SafetensorsHeaderParser(const std::string& text, const std::string& source)
      : text_(text), source_(source) {}

  void parse(std::vector<SafetensorsEntry>& entries, SafetensorsMetadata& metadata) {
    if (text_.empty() || text_[0] != '{') fail("the header does not begin with '{'");
    ++pos_;
    std::set<std::string> names;
    bool have_metadata = false;
    skip_ws();
    if (peek() == '}') {
      ++pos_;
    } else {
      for (;;) {
        skip_ws();
        const std::string key = string("a tensor name");
        skip_ws();
        expect(':');
        skip_ws();
        if (key == "__metadata__") {
          if (have_metadata) fail("\"__metadata__\" appears twice");
          have_metadata = true;
          parse_metadata(metadata);
        } else {
          if (key.empty()) fail("a tensor has an empty name");
          if (!names.insert(key).second) fail("tensor '" + key + "' appears twice");
          entries.push_back(parse_entry(key));
        }
        skip_ws();
        if (peek() == ',') {
          ++pos_;
          continue;
        }
        expect('}');
        break;
      }
    }
    skip_ws();
    if (pos_ != text_.size()) fail("unexpected bytes after the header's object");
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw WeightsError(WeightsErrorKind::kFormat, source_,
                       "header: " + what + " (at byte " + std::to_string(pos_) + " of " +
                           std::to_string(text_.size()) + ")");
  }
  int peek() const { return pos_ < text_.size() ? static_cast<unsigned char>(text_[pos_]) : -1; }
  void skip_ws() {
    while (pos_ < text_.size() && (text_[pos_] == ' ' || text_[pos_] == '\t' ||
                                   text_[pos_] == '\n' || text_[pos_] == '\r'))
      ++pos_;
  }
  void expect(char c) {
    if (peek() != static_cast<unsigned char>(c))
      fail(std::string("expected '") + c + "'" + (peek() < 0 ? ", found the end" : ""));
    ++pos_;
  }

  unsigned hex4() {
    if (text_.size() - pos_ < 4) fail("a \\u escape with fewer than 4 hex digits");
    unsigned v = 0;
    for (int k = 0; k < 4; ++k) {
      const char c = text_[pos_++];
      v <<= 4;
      if (c >= '0' && c <= '9')
        v |= static_cast<unsigned>(c - '0');
      else if (c >= 'a' && c <= 'f')
        v |= static_cast<unsigned>(c - 'a' + 10);
      else if (c >= 'A' && c <= 'F')
        v |= static_cast<unsigned>(c - 'A' + 10);
      else
        fail("a \\u escape with a non-hex digit");
    }
    return v;
  }

  std::string string(const char* what) {
    if (peek() != '"') fail(std::string("expected ") + what + " (a string)");
    ++pos_;
    std::string out;
    for (;;) {
      if (pos_ >= text_.size()) fail("a string without its closing quote");
      const auto c = static_cast<unsigned char>(text_[pos_++]);
      if (c == '"') break;
      if (c < 0x20) fail("a control character inside a string");
      if (c != '\\') {
        out += static_cast<char>(c);
        continue;
      }
      if (pos_ >= text_.size()) fail("a string without its closing quote");
      const char e = text_[pos_++];
      switch (e) {
        case '"':
        case '\\':
        case '/':
          out += e;
          break;
        case 'b':
          out += '\b';
          break;
        case 'f':
          out += '\f';
          break;
        case 'n':
          out += '\n';
          break;
        case 'r':
          out += '\r';
          break;
        case 't':
          out += '\t';
          break;
        case 'u': {
          std::uint32_t cp = hex4();
          if (cp >= 0xDC00 && cp <= 0xDFFF) fail("an unpaired low surrogate escape");
          if (cp >= 0xD800 && cp <= 0xDBFF) {
            if (text_.compare(pos_, 2, "\\u") != 0) fail("an unpaired high surrogate escape");
            pos_ += 2;
            const std::uint32_t low = hex4();
            if (low < 0xDC00 || low > 0xDFFF) fail("an unpaired high surrogate escape");
            cp = 0x10000 + ((cp - 0xD800) << 10) + (low - 0xDC00);
          }
          append_utf8(out, cp);
          break;
        }
        default:
          fail(std::string("an unknown escape '\\") + e + "'");
      }
    }
    if (!valid_utf8(out)) fail("a string that is not valid UTF-8");
    return out;
  }

  // A non-negative integer: digits, no sign, fraction or exponent, no leading zero, at most 2^53.
  std::uint64_t integer(const char* what) {
    constexpr std::uint64_t kMax = std::uint64_t{1} << 53;
    if (peek() == '-') fail(std::string(what) + " is negative");
    if (peek() < '0' || peek() > '9') fail(std::string("expected ") + what + " (an integer)");
    if (peek() == '0' && pos_ + 1 < text_.size() && text_[pos_ + 1] >= '0' &&
        text_[pos_ + 1] <= '9')
      fail(std::string(what) + " has a leading zero");
    std::uint64_t v = 0;
    while (peek() >= '0' && peek() <= '9') {
      v = v * 10 + static_cast<std::uint64_t>(text_[pos_++] - '0');
      if (v > kMax) fail(std::string(what) + " is larger than 2^53");
    }
    if (peek() == '.' || peek() == 'e' || peek() == 'E')
      fail(std::string(what) + " is not an integer");
    return v;
  }

  std::vector<std::uint64_t> integers(const char* what, std::size_t max_count) {
    std::vector<std::uint64_t> out;
    expect('[');
    skip_ws();
    if (peek() == ']') {
      ++pos_;
      return out;
    }
    for (;;) {
      skip_ws();
      if (out.size() == max_count)
        fail(std::string(what) + " has more than " + std::to_string(max_count) + " entries");
      out.push_back(integer(what));
      skip_ws();
      if (peek() == ',') {
        ++pos_;
        continue;
      }
      expect(']');
      return out;
    }
  }

  void parse_metadata(SafetensorsMetadata& metadata) {
    if (peek() != '{') fail("\"__metadata__\" is not an object of strings");
    ++pos_;
    std::set<std::string> keys;
    skip_ws();
    if (peek() == '}') {
      ++pos_;
      return;
    }
    for (;;) {
      skip_ws();
      std::string key = string("a metadata key");
      if (!keys.insert(key).second) fail("metadata key '" + key + "' appears twice");
      skip_ws();
      expect(':');
      skip_ws();
      std::string value = string("a metadata value");
      metadata.emplace_back(std::move(key), std::move(value));
      skip_ws();
      if (peek() == ',') {
        ++pos_;
        continue;
      }
      expect('}');
      return;
    }
  }

  SafetensorsEntry parse_entry(const std::string& name) {
    SafetensorsEntry e;
    e.name = name;
    const std::string of = " of tensor '" + name + "'";
    if (peek() != '{') fail("tensor '" + name + "' is not an object");
    ++pos_;
    bool have_dtype = false, have_shape = false, have_offsets = false;
    skip_ws();
    if (peek() != '}') {
      for (;;) {
        skip_ws();
        const std::string field = string("a field name");
        skip_ws();
        expect(':');
        skip_ws();
        bool* seen = nullptr;
        if (field == "dtype") {
          seen = &have_dtype;
          const std::string dtype = string("a dtype");
          if (!dtype_from_name(dtype, e.dtype)) fail("unknown dtype '" + dtype + "'" + of);
        } else if (field == "shape") {
          seen = &have_shape;
          for (std::uint64_t d : integers("an extent", kMaxSafetensorsRank))
            e.shape.push_back(static_cast<std::int64_t>(d));
        } else if (field == "data_offsets") {
          seen = &have_offsets;
          const std::vector<std::uint64_t> o = integers("a data offset", 2);
          if (o.size() != 2) fail("data_offsets" + of + " does not hold two offsets");
          e.begin = o[0];
          e.end = o[1];
        } else {
          fail("unknown field '" + field + "'" + of);
        }
        if (*seen) fail("field '" + field + "'" + of + " appears twice");
        *seen = true;
        skip_ws();
        if (peek() == ',') {
          ++pos_;
          continue;
        }
        expect('}');
        break;
      }
    } else {
      ++pos_;
    }
    if (!have_dtype || !have_shape || !have_offsets)
      fail(std::string("tensor '") + name + "' lacks " +
           (!have_dtype   ? "dtype"
            : !have_shape ? "shape"
                          : "data_offsets"));
    return e;
  }

  const std::string& text_;
  const std::string& source_;
  std::size_t pos_ = 0;
};

// Orders the entries by their data and checks that they tile [0, total) exactly, each with the
// byte count of its dtype and shape; returns total.
inline std::uint64_t check_layout(std::vector<SafetensorsEntry>& entries,
                                  const std::string& source) {
  const auto fail = [&](const std::string& what) -> void {
    throw WeightsError(WeightsErrorKind::kFormat, source, what);
  };
  for (const SafetensorsEntry& e : entries) {
    const std::string label = "tensor '" + e.name + "'";
    if (e.end < e.begin)
      fail(label + ": data_offsets [" + std::to_string(e.begin) + ", " + std::to_string(e.end) +
           "] end before they begin");
    std::uint64_t bytes = 0;
    if (!checked_byte_count(e.shape, dtype_size(e.dtype), bytes))
      fail(label + ": shape " + shape_string(e.shape) + " of " + dtype_name(e.dtype) +
           " takes more than 2^62 bytes");
    if (bytes != e.end - e.begin)
      fail(label + ": " + dtype_name(e.dtype) + " x " + shape_string(e.shape) + " takes " +
           std::to_string(bytes) + " bytes, its data_offsets [" + std::to_string(e.begin) + ", " +
           std::to_string(e.end) + "] hold " + std::to_string(e.end - e.begin));
  }
  std::stable_sort(entries.begin(), entries.end(),
                   [](const SafetensorsEntry& a, const SafetensorsEntry& b) {
                     return a.begin != b.begin ? a.begin < b.begin : a.end < b.end;
                   });
  std::uint64_t at = 0;
  const SafetensorsEntry* previous = nullptr;
  for (const SafetensorsEntry& e : entries) {
    if (e.begin > at)
      fail("a gap of " + std::to_string(e.begin - at) + " bytes before tensor '" + e.name + "'" +
           (previous ? " (after '" + previous->name + "')" : std::string(" (at the start)")));
    if (e.begin < at)
      fail("tensor '" + e.name + "' begins at byte " + std::to_string(e.begin) +
           ", inside tensor '" + previous->name + "' (which ends at " + std::to_string(at) + ")");
    at = e.end;
    previous = &e;
  }
  return at;
}

// Reads `size` bytes through read_some(out, want) -> bytes read (0 at the end) into `out`, growing
// it as bytes arrive by chunks that start at 64 KiB and double up to 64 MiB, so that a size the
// source does not hold costs at most about twice what it does hold. Returns false if the source
// ended first.
template <typename ReadSome>
bool read_bounded(std::vector<unsigned char>& out, std::uint64_t size, ReadSome& read_some,
                  const std::string& source) {
  constexpr std::uint64_t kFirstChunk = std::uint64_t{64} << 10;
  constexpr std::uint64_t kMaxChunk = std::uint64_t{64} << 20;
  out.clear();
  try {
    while (out.size() < size) {
      const std::size_t at = out.size();
      const std::uint64_t chunk =
          std::min<std::uint64_t>(std::max<std::uint64_t>(kFirstChunk, at), kMaxChunk);
      const auto want = static_cast<std::size_t>(std::min<std::uint64_t>(chunk, size - at));
      out.resize(at + want);
      const std::size_t got = read_some(out.data() + at, want);
      out.resize(at + got);
      if (got == 0) return false;
    }
  } catch (const std::bad_alloc&) {
    out = std::vector<unsigned char>();
    throw WeightsError(WeightsErrorKind::kIo, source,
                       "cannot allocate " + std::to_string(size) + " bytes");
  }
  return true;
}

// The reader over any source: `available` is its size in bytes when known (memory, a file), else
// UINT64_MAX (a stream, read up to the end of the last tensor and no further).
template <typename ReadSome>
Safetensors read_safetensors_from(ReadSome read_some, std::uint64_t available,
                                  const std::string& source) {
  using Kind = WeightsErrorKind;
  constexpr std::uint64_t kUnknown = std::numeric_limits<std::uint64_t>::max();
  std::vector<unsigned char> buffer;
  if (!read_bounded(buffer, 8, read_some, source))
    throw WeightsError(
        Kind::kTruncated, source,
        std::to_string(buffer.size()) + " bytes, less than the 8-byte header length");
  const std::uint64_t n = load_le_bytes(buffer.data(), 8);
  if (n < 2)
    throw WeightsError(Kind::kFormat, source,
                       "header length " + std::to_string(n) + " is less than 2");
  if (n > kMaxSafetensorsHeaderBytes)
    throw WeightsError(Kind::kFormat, source,
                       "header length " + std::to_string(n) + " is over the limit of " +
                           std::to_string(kMaxSafetensorsHeaderBytes) + " bytes");
  if (available != kUnknown && n > available - 8)
    throw WeightsError(Kind::kTruncated, source,
                       "header length " + std::to_string(n) + ", but only " +
                           std::to_string(available - 8) + " bytes follow it");
  if (!read_bounded(buffer, n, read_some, source))
    throw WeightsError(Kind::kTruncated, source,
                       "the header has " + std::to_string(buffer.size()) + " of its " +
                           std::to_string(n) + " bytes");
  const std::string text(buffer.begin(), buffer.end());
  buffer = std::vector<unsigned char>();

  Safetensors out;
  std::vector<SafetensorsEntry> entries;
  SafetensorsHeaderParser(text, source).parse(entries, out.metadata);
  const std::uint64_t total = check_layout(entries, source);
  if (available != kUnknown) {
    const std::uint64_t have = available - 8 - n;
    if (have < total)
      throw WeightsError(Kind::kTruncated, source,
                         "the tensors take " + std::to_string(total) +
                             " bytes of data, the source has " + std::to_string(have));
    if (have > total)
      throw WeightsError(Kind::kFormat, source,
                         std::to_string(have - total) + " bytes after the last tensor's data");
  }
  out.tensors.reserve(entries.size());
  std::uint64_t read_so_far = 0;
  for (SafetensorsEntry& e : entries) {
    NamedTensor t{std::move(e.name), std::move(e.shape), e.dtype, {}};
    if (!read_bounded(t.data, e.end - e.begin, read_some, source))
      throw WeightsError(Kind::kTruncated, source,
                         "the data ends after " + std::to_string(read_so_far + t.data.size()) +
                             " of " + std::to_string(total) + " bytes, inside tensor '" + t.name +
                             "'");
    read_so_far += t.data.size();
    out.tensors.push_back(std::move(t));
  }
  return out;
}

// The header's JSON for `tensors` and `metadata` (data offsets in the given order), padded with
// spaces so that 8 + its length is a multiple of 8. Throws WeightsError kFormat (source
// "<tensors>") for what the reader would refuse: an empty, repeated or non-UTF-8 name, the name
// "__metadata__", data whose size is not dtype x shape, a rank over kMaxSafetensorsRank, a
// repeated or non-UTF-8 metadata key or value.
inline std::string safetensors_header(const std::vector<NamedTensor>& tensors,
                                      const SafetensorsMetadata& metadata) {
  static const std::string kSource = "<tensors>";
  const auto fail = [](const std::string& what) -> void {
    throw WeightsError(WeightsErrorKind::kFormat, kSource, what);
  };
  const auto quoted = [](const std::string& s) {
    std::string out = "\"";
    for (const char ch : s) {
      const auto c = static_cast<unsigned char>(ch);
      if (c == '"' || c == '\\') {
        out += '\\';
        out += ch;
      } else if (c < 0x20) {
        static const char* const kHex = "0123456789abcdef";
        out += "\\u00";
        out += kHex[c >> 4];
        out += kHex[c & 15];
      } else {
        out += ch;
      }
    }
    return out + "\"";
  };
  std::string json = "{";
  if (!metadata.empty()) {
    std::set<std::string> keys;
    json += "\"__metadata__\":{";
    for (const auto& [key, value] : metadata) {
      if (!valid_utf8(key) || !valid_utf8(value)) fail("metadata '" + key + "' is not valid UTF-8");
      if (!keys.insert(key).second) fail("metadata key '" + key + "' is given twice");
      if (json.back() != '{') json += ',';
      json += quoted(key) + ":" + quoted(value);
    }
    json += "}";
  }
  std::set<std::string> names;
  std::uint64_t at = 0;
  for (const NamedTensor& t : tensors) {
    if (t.name.empty()) fail("a tensor has an empty name");
    if (t.name == "__metadata__") fail("a tensor is called \"__metadata__\"");
    if (!valid_utf8(t.name)) fail("tensor name '" + t.name + "' is not valid UTF-8");
    if (!names.insert(t.name).second) fail("tensor '" + t.name + "' is given twice");
    if (t.shape.size() > kMaxSafetensorsRank)
      fail("tensor '" + t.name + "' has more than " + std::to_string(kMaxSafetensorsRank) +
           " dimensions");
    std::uint64_t bytes = 0;
    if (!checked_byte_count(t.shape, dtype_size(t.dtype), bytes) || bytes != t.data.size())
      fail("tensor '" + t.name + "' has " + std::to_string(t.data.size()) +
           " bytes of data, not what " + dtype_name(t.dtype) + " x " + shape_string(t.shape) +
           " takes");
    if (json.size() > 1) json += ',';
    json += quoted(t.name) + ":{\"dtype\":\"" + dtype_name(t.dtype) + "\",\"shape\":[";
    for (std::size_t i = 0; i < t.shape.size(); ++i)
      json += (i > 0 ? "," : "") + std::to_string(t.shape[i]);
    json += "],\"data_offsets\":[" + std::to_string(at) + "," + std::to_string(at + bytes) + "]}";
    at += bytes;
  }
  json += "}";
  json.append((8 - json.size() % 8) % 8, ' ');
  if (json.size() > kMaxSafetensorsHeaderBytes)
    fail("the header would take " + std::to_string(json.size()) + " bytes, over the limit of " +
         std::to_string(kMaxSafetensorsHeaderBytes));
  return json;
}

}  // namespace detail

// Writes `tensors` (and `metadata`) as one safetensors file at `out`'s current position, tensor by
// tensor (no copy of the whole file). WeightsError kFormat for tensors the reader would refuse
// (detail::safetensors_header; nothing is written then), kIo if the stream fails.
inline void write_safetensors(std::ostream& out, const std::vector<NamedTensor>& tensors,
                              const SafetensorsMetadata& metadata = {}) {
  const std::string header = detail::safetensors_header(tensors, metadata);
  unsigned char length[8];
  detail::store_le_bytes(length, header.size(), 8);
  out.write(reinterpret_cast<const char*>(length), 8);
  out.write(header.data(), static_cast<std::streamsize>(header.size()));
  for (const NamedTensor& t : tensors)
    out.write(reinterpret_cast<const char*>(t.data.data()),
              static_cast<std::streamsize>(t.data.size()));
  if (!out) throw WeightsError(WeightsErrorKind::kIo, "<stream>", "cannot write the stream");
}

// The same file as bytes in memory.
inline std::vector<unsigned char> safetensors_bytes(const std::vector<NamedTensor>& tensors,
                                                    const SafetensorsMetadata& metadata = {}) {
  const std::string header = detail::safetensors_header(tensors, metadata);
  std::vector<unsigned char> bytes(8);
  detail::store_le_bytes(bytes.data(), header.size(), 8);
  bytes.insert(bytes.end(), header.begin(), header.end());
  for (const NamedTensor& t : tensors) bytes.insert(bytes.end(), t.data.begin(), t.data.end());
  return bytes;
}

// The same file saved atomically to `path` (write_file_atomically: readers see the old file or the
// new one, never a mix). WeightsError kIo naming the path and the system's reason.
inline void save_safetensors(const std::string& path, const std::vector<NamedTensor>& tensors,
                             const SafetensorsMetadata& metadata = {}) {
  const std::vector<unsigned char> bytes = safetensors_bytes(tensors, metadata);
  try {
    write_file_atomically(path, bytes.data(), bytes.size());
  } catch (const std::runtime_error& e) {
    throw WeightsError(WeightsErrorKind::kIo, path, e.what());
  }
}

// Reads one safetensors file from `in`'s current position and leaves `in` just after its last
// tensor, so a file can sit inside a larger stream. Errors name `name`.
inline Safetensors read_safetensors(std::istream& in, const std::string& name = "<stream>") {
  const auto read_some = [&](unsigned char* out, std::size_t want) -> std::size_t {
    in.read(reinterpret_cast<char*>(out), static_cast<std::streamsize>(want));
    if (in.bad()) throw WeightsError(WeightsErrorKind::kIo, name, "cannot read the stream");
    return static_cast<std::size_t>(in.gcount());
  };
  return detail::read_safetensors_from(read_some, std::numeric_limits<std::uint64_t>::max(), name);
}

// A buffer holding exactly one safetensors file (bytes after its last tensor are refused).
inline Safetensors read_safetensors(const void* data, std::size_t size,
                                    const std::string& name = "<memory>") {
  const auto* bytes = static_cast<const unsigned char*>(data);
  std::size_t pos = 0;
  const auto read_some = [&](unsigned char* out, std::size_t want) -> std::size_t {
    const std::size_t n = std::min(want, size - pos);
    if (n > 0) std::memcpy(out, bytes + pos, n);
    pos += n;
    return n;
  };
  return detail::read_safetensors_from(read_some, size, name);
}
inline Safetensors read_safetensors(const std::vector<unsigned char>& bytes,
                                    const std::string& name = "<memory>") {
  return read_safetensors(bytes.data(), bytes.size(), name);
}

// A file holding exactly one safetensors file. `path` must name a regular file: a FIFO, a device or
// a directory is refused (kIo) without blocking (POSIX: opened with O_NONBLOCK, checked with
// fstat).
inline Safetensors load_safetensors(const std::string& path) {
  using Kind = WeightsErrorKind;
#if SIMBA_POSIX_IO
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
  if (fd < 0)
    throw WeightsError(Kind::kIo, path, std::string("cannot open: ") + std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode))
    throw WeightsError(Kind::kIo, path, "not a regular file");
  const auto read_some = [&](unsigned char* out, std::size_t want) -> std::size_t {
    std::size_t got = 0;
    while (got < want) {
      const ssize_t n = ::read(fd, out + got, want - got);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0)
        throw WeightsError(Kind::kIo, path, std::string("cannot read: ") + std::strerror(errno));
      if (n == 0) break;  // the file shrank while being read: reported as truncated
      got += static_cast<std::size_t>(n);
    }
    return got;
  };
  return detail::read_safetensors_from(read_some, static_cast<std::uint64_t>(st.st_size), path);
#else
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw WeightsError(Kind::kIo, path, "not a regular file (or cannot be opened)");
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) throw WeightsError(Kind::kIo, path, "cannot read its size: " + ec.message());
  std::ifstream in(path, std::ios::binary);
  if (!in) throw WeightsError(Kind::kIo, path, "cannot open");
  const auto read_some = [&](unsigned char* out, std::size_t want) -> std::size_t {
    in.read(reinterpret_cast<char*>(out), static_cast<std::streamsize>(want));
    if (in.bad()) throw WeightsError(Kind::kIo, path, "cannot read");
    return static_cast<std::size_t>(in.gcount());
  };
  return detail::read_safetensors_from(read_some, static_cast<std::uint64_t>(size), path);
#endif
}

}  // namespace simba
