// A minimal protocol-buffers wire-format encoder: enough to write an ONNX model (io/onnx.hpp)
// without libprotobuf or generated code (docs/weights.md#onnx says why).
//
// The format (protobuf.dev/programming-guides/encoding): a message is a sequence of fields, each a
// key varint (field_number << 3 | wire_type) followed by the value: wire type 0 a varint (int32,
// int64, enums; a negative int64 is its two's complement as 10 bytes), 1 eight little-endian bytes
// (double), 2 a varint length and that many bytes (strings, bytes, embedded messages, packed
// repeated scalars), 5 four little-endian bytes (float). Repeated fields are the field written
// again; the writer emits repeated scalars unpacked, proto2's default encoding, which every
// parser accepts. Nothing is written for an absent optional field: the caller simply does not call
// the writer for it.
//
// ProtoWriter appends fields to a byte string; an embedded message is built in a ProtoWriter of its
// own and added with message(). Protobuf parsers refuse messages of 2 GiB or more (their lengths
// are int32), so every length-delimited field and the whole message are limited to kMaxProtoBytes:
// exceeding it throws std::length_error and leaves the writer as it was.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>

namespace simba {

inline constexpr std::size_t kMaxProtoBytes = 0x7fffffff;  // 2^31 - 1

class ProtoWriter {
 public:
  enum WireType : std::uint32_t { kVarint = 0, kFixed64 = 1, kLengthDelimited = 2, kFixed32 = 5 };

  // Field numbers are 1 .. 2^29 - 1 (19000-19999 are reserved by protobuf, but nothing here uses
  // them); a number out of range is std::invalid_argument.
  void uint64(std::uint32_t field, std::uint64_t value) {
    std::string out;
    put_key(out, field, kVarint);
    put_varint(out, value);
    append(out);
  }
  // int32/int64/enum fields: the two's complement of a negative value (10 bytes), as protobuf does.
  void int64(std::uint32_t field, std::int64_t value) {
    uint64(field, static_cast<std::uint64_t>(value));
  }
  void float32(std::uint32_t field, float value) {
    std::uint32_t bits = 0;
    std::memcpy(&bits, &value, sizeof bits);
    std::string out;
    put_key(out, field, kFixed32);
    for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((bits >> (8 * i)) & 0xffu));
    append(out);
  }
  // string and bytes fields (protobuf does not check a `string` field's UTF-8 on write; parsers of
  // proto2 files such as onnx.proto do not either, but callers should pass UTF-8).
  void bytes(std::uint32_t field, const void* data, std::size_t size) {
    if (size > kMaxProtoBytes)
      throw std::length_error("protobuf: a field of " + std::to_string(size) +
                              " bytes is over the 2 GiB limit");
    std::string out;
    put_key(out, field, kLengthDelimited);
    put_varint(out, size);
    append(out, data, size);
  }
  void string(std::uint32_t field, const std::string& value) {
    bytes(field, value.data(), value.size());
  }
  void message(std::uint32_t field, const ProtoWriter& sub) {
    bytes(field, sub.bytes_.data(), sub.bytes_.size());
  }

  const std::string& bytes() const { return bytes_; }
  std::size_t size() const { return bytes_.size(); }

 private:
  static void put_varint(std::string& out, std::uint64_t v) {
    while (v >= 0x80u) {
      out.push_back(static_cast<char>((v & 0x7fu) | 0x80u));
      v >>= 7;
    }
    out.push_back(static_cast<char>(v));
  }
  static void put_key(std::string& out, std::uint32_t field, WireType type) {
    if (field == 0 || field >= (std::uint32_t{1} << 29))
      throw std::invalid_argument("protobuf: field number " + std::to_string(field) +
                                  " is not in [1, 2^29)");
    put_varint(out, (std::uint64_t{field} << 3) | type);
  }
  // Appends `head` and then `size` bytes at `data`, or nothing if the message would pass the limit.
  void append(const std::string& head, const void* data = nullptr, std::size_t size = 0) {
    if (bytes_.size() + head.size() + size > kMaxProtoBytes)
      throw std::length_error("protobuf: the message would be over the 2 GiB limit (" +
                              std::to_string(bytes_.size() + head.size() + size) + " bytes)");
    bytes_ += head;
    if (size > 0) bytes_.append(static_cast<const char*>(data), size);
  }

  std::string bytes_;
};

}  // namespace simba
