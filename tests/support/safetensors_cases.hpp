// Hostile safetensors inputs, each with the refusal it must meet: shared by the unit tests
// (tests/io/safetensors_test.cpp), which check every refusal's kind and message, and the fuzzer's
// seed generator (tests/fuzz/make_safetensors_seeds.cpp), which starts from them.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "simba/io/tensor.hpp"

namespace simba::testing {

// 8-byte little-endian `length`, then `header`, then `data`.
inline std::vector<unsigned char> raw_safetensors(std::uint64_t length, const std::string& header,
                                                  const std::vector<unsigned char>& data = {}) {
  std::vector<unsigned char> out;
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<unsigned char>(length >> (8 * i)));
  out.insert(out.end(), header.begin(), header.end());
  out.insert(out.end(), data.begin(), data.end());
  return out;
}

// The same with the header's true length.
inline std::vector<unsigned char> raw_safetensors(const std::string& header,
                                                  const std::vector<unsigned char>& data = {}) {
  return raw_safetensors(header.size(), header, data);
}

struct HostileSafetensors {
  const char* name;
  std::vector<unsigned char> bytes;
  WeightsErrorKind kind;            // from memory and files (the size is known)
  const char* message;              // a part of what() that says what is wrong
  bool refused_from_stream = true;  // a stream stops after the last tensor: trailing bytes pass
};

inline std::vector<HostileSafetensors> hostile_safetensors() {
  using K = WeightsErrorKind;
  const std::vector<unsigned char> d4(4, 0), d8(8, 0), d12(12, 0);
  const auto entry = [](const std::string& name, const std::string& body) {
    return "\"" + name + "\":{" + body + "}";
  };
  const std::string a4 = entry("a", "\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0,4]");
  std::vector<HostileSafetensors> cases = {
      {"short_length", {1, 0, 0}, K::kTruncated, "less than the 8-byte header length"},
      {"huge_header_length", raw_safetensors(std::uint64_t{1} << 62, "{}"), K::kFormat,
       "is over the limit of 100000000 bytes"},
      {"header_length_past_end", raw_safetensors(1000, "{}"), K::kTruncated,
       "header length 1000, but only 2 bytes follow it"},
      {"header_length_one", raw_safetensors(1, "{"), K::kFormat, "header length 1 is less than 2"},
      {"json_not_an_object", raw_safetensors("[1]"), K::kFormat, "does not begin with '{'"},
      {"json_cut_short", raw_safetensors("{" + a4.substr(0, 30)), K::kFormat, "expected"},
      {"json_missing_colon", raw_safetensors("{\"a\" {}}"), K::kFormat, "expected ':'"},
      {"json_trailing_garbage", raw_safetensors("{} x"), K::kFormat,
       "unexpected bytes after the header's object"},
      {"json_unterminated_string", raw_safetensors("{\"abc"), K::kFormat,
       "without its closing quote"},
      {"json_bad_utf8", raw_safetensors("{\"\xff\":{}}"), K::kFormat, "not valid UTF-8"},
      {"json_lone_surrogate", raw_safetensors("{\"\\ud800\":{}}"), K::kFormat,
       "unpaired high surrogate"},
      {"json_control_character", raw_safetensors("{\"a\nb\":{}}"), K::kFormat, "control character"},
      {"json_not_an_integer",
       raw_safetensors(
           "{" + entry("a", "\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0,4.0]") + "}", d4),
       K::kFormat, "is not an integer"},
      {"json_negative_extent",
       raw_safetensors(
           "{" + entry("a", "\"dtype\":\"F32\",\"shape\":[-1],\"data_offsets\":[0,4]") + "}", d4),
       K::kFormat, "an extent is negative"},
      {"json_leading_zero",
       raw_safetensors(
           "{" + entry("a", "\"dtype\":\"F32\",\"shape\":[01],\"data_offsets\":[0,4]") + "}", d4),
       K::kFormat, "has a leading zero"},
      {"json_integer_past_2_53",
       raw_safetensors(
           "{" +
               entry("a", "\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0,9007199254740993]") +
               "}",
           d4),
       K::kFormat, "is larger than 2^53"},
      {"json_metadata_not_strings", raw_safetensors("{\"__metadata__\":{\"k\":1}}"), K::kFormat,
       "expected a metadata value (a string)"},
      {"unknown_dtype",
       raw_safetensors(
           "{" + entry("a", "\"dtype\":\"F8\",\"shape\":[1],\"data_offsets\":[0,1]") + "}", {0}),
       K::kFormat, "unknown dtype 'F8' of tensor 'a'"},
      {"unknown_field",
       raw_safetensors(
           "{" +
               entry("a",
                     "\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0,4],\"strides\":[1]") +
               "}",
           d4),
       K::kFormat, "unknown field 'strides' of tensor 'a'"},
      {"missing_field", raw_safetensors("{" + entry("a", "\"dtype\":\"F32\",\"shape\":[1]") + "}"),
       K::kFormat, "tensor 'a' lacks data_offsets"},
      {"duplicate_field",
       raw_safetensors(
           "{" +
               entry("a",
                     "\"dtype\":\"F32\",\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0,4]") +
               "}",
           d4),
       K::kFormat, "field 'dtype' of tensor 'a' appears twice"},
      {"duplicate_names", raw_safetensors("{" + a4 + "," + a4 + "}", d4), K::kFormat,
       "tensor 'a' appears twice"},
      {"wrong_dtype_size",
       raw_safetensors(
           "{" + entry("a", "\"dtype\":\"F32\",\"shape\":[3],\"data_offsets\":[0,8]") + "}", d8),
       K::kFormat, "F32 x [3] takes 12 bytes, its data_offsets [0, 8] hold 8"},
      {"shape_overflow",
       raw_safetensors("{" +
                           entry("a",
                                 "\"dtype\":\"F32\",\"shape\":[4294967296,4294967296,4294967296],"
                                 "\"data_offsets\":[0,4]") +
                           "}",
                       d4),
       K::kFormat, "takes more than 2^62 bytes"},
      {"offsets_reversed",
       raw_safetensors(
           "{" + entry("a", "\"dtype\":\"F32\",\"shape\":[0],\"data_offsets\":[8,0]") + "}", d8),
       K::kFormat, "data_offsets [8, 0] end before they begin"},
      {"offsets_past_the_data",
       raw_safetensors(
           "{" + entry("a", "\"dtype\":\"F32\",\"shape\":[2],\"data_offsets\":[0,8]") + "}", d4),
       K::kTruncated, "the tensors take 8 bytes of data, the source has 4"},
      {"offsets_overlapping",
       raw_safetensors(
           "{" + entry("a", "\"dtype\":\"F32\",\"shape\":[2],\"data_offsets\":[0,8]") + "," +
               entry("b", "\"dtype\":\"F32\",\"shape\":[2],\"data_offsets\":[4,12]") + "}",
           d12),
       K::kFormat, "tensor 'b' begins at byte 4, inside tensor 'a' (which ends at 8)"},
      {"offsets_with_a_gap",
       raw_safetensors(
           "{" + entry("a", "\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0,4]") + "," +
               entry("b", "\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[8,12]") + "}",
           d12),
       K::kFormat, "a gap of 4 bytes before tensor 'b' (after 'a')"},
      {"offsets_not_from_zero",
       raw_safetensors(
           "{" + entry("a", "\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[4,8]") + "}", d8),
       K::kFormat, "a gap of 4 bytes before tensor 'a' (at the start)"},
      {"bytes_after_the_data", raw_safetensors("{" + a4 + "}", d8), K::kFormat,
       "4 bytes after the last tensor's data", /*refused_from_stream=*/false},
  };
  return cases;
}

}  // namespace simba::testing
