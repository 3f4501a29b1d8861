#include "model/safetensors.h"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>

#include "base/error.h"

namespace dancelm {

namespace {

[[noreturn]] void fail(const std::string& path, const std::string& problem) {
  throw Error(path + ": " + problem);
}

float half_to_float(uint16_t h) {
  const uint32_t sign = (h & 0x8000u) << 16;
  uint32_t exponent = (h >> 10) & 0x1f;
  uint32_t mantissa = h & 0x3ffu;
  uint32_t bits;
  if (exponent == 0) {
    if (mantissa == 0) {
      bits = sign;
    } else {  // subnormal: normalise
      exponent = 127 - 15 + 1;
      while ((mantissa & 0x400u) == 0) {
        mantissa <<= 1;
        --exponent;
      }
      mantissa &= 0x3ffu;
      bits = sign | (exponent << 23) | (mantissa << 13);
    }
  } else if (exponent == 0x1f) {
    bits = sign | 0x7f800000u | (mantissa << 13);
  } else {
    bits = sign | ((exponent + 127 - 15) << 23) | (mantissa << 13);
  }
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

}  // namespace

int64_t TensorEntry::elements() const {
  int64_t n = 1;
  for (auto d : shape) n *= d;
  return n;
}

const TensorEntry* SafetensorsFile::find(const std::string& name) const {
  for (const auto& t : tensors)
    if (t.name == name) return &t;
  return nullptr;
}

int dtype_size(const std::string& dtype) {
  static const std::map<std::string, int> sizes = {
      {"BOOL", 1}, {"U8", 1},  {"I8", 1},  {"F8_E5M2", 1}, {"F8_E4M3", 1},
      {"I16", 2},  {"U16", 2}, {"F16", 2}, {"BF16", 2},    {"I32", 4},
      {"U32", 4},  {"F32", 4}, {"F64", 8}, {"I64", 8},     {"U64", 8}};
  auto it = sizes.find(dtype);
  return it == sizes.end() ? 0 : it->second;
}

SafetensorsFile read_safetensors_header(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) fail(path, "cannot open file");
  SafetensorsFile file;
  file.path = path;
  file.file_size = static_cast<uint64_t>(in.tellg());
  if (file.file_size < 8)
    fail(path, "not a safetensors file: " + std::to_string(file.file_size) +
                   " bytes, shorter than the 8-byte header length");
  in.seekg(0);
  unsigned char length_bytes[8];
  in.read(reinterpret_cast<char*>(length_bytes), 8);
  uint64_t header_length = 0;
  for (int i = 7; i >= 0; --i) header_length = (header_length << 8) | length_bytes[i];
  if (header_length > kMaxSafetensorsHeaderBytes || header_length > file.file_size - 8)
    fail(path, "not a safetensors file: header length " + std::to_string(header_length) +
                   " exceeds the file size (" + std::to_string(file.file_size) + " bytes)");
  if (header_length < 2) fail(path, "not a safetensors file: empty header");
  std::string header(header_length, '\0');
  in.read(header.data(), static_cast<std::streamsize>(header_length));
  if (!in) fail(path, "cannot read the header");
  if (header[0] != '{') fail(path, "not a safetensors file: the header does not start with '{'");
  file.data_start = 8 + header_length;
  const uint64_t data_size = file.file_size - file.data_start;

  nlohmann::json j;
  try {
    j = nlohmann::json::parse(header);
  } catch (const nlohmann::json::exception& e) {
    fail(path, std::string("the header is not valid JSON: ") + e.what());
  }
  if (!j.is_object()) fail(path, "the header is not a JSON object");

  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& name = it.key();
    const auto& v = it.value();
    if (name == "__metadata__") {
      if (!v.is_object()) fail(path, "__metadata__ is not a JSON object");
      for (auto m = v.begin(); m != v.end(); ++m) {
        if (!m.value().is_string()) fail(path, "__metadata__ '" + m.key() + "' is not a string");
        file.metadata[m.key()] = m.value().get<std::string>();
      }
      continue;
    }
    const std::string where = "tensor '" + name + "'";
    if (!v.is_object()) fail(path, where + " is not a JSON object");
    if (!v.contains("dtype") || !v["dtype"].is_string()) fail(path, where + " lacks a dtype");
    if (!v.contains("shape") || !v["shape"].is_array()) fail(path, where + " lacks a shape");
    if (!v.contains("data_offsets") || !v["data_offsets"].is_array() ||
        v["data_offsets"].size() != 2)
      fail(path, where + " lacks data_offsets [begin, end]");
    TensorEntry t;
    t.name = name;
    t.dtype = v["dtype"].get<std::string>();
    const int element_size = dtype_size(t.dtype);
    if (element_size == 0) fail(path, where + " has unknown dtype '" + t.dtype + "'");
    uint64_t bytes = static_cast<uint64_t>(element_size);
    for (const auto& d : v["shape"]) {
      if (!d.is_number_integer() || d.get<int64_t>() < 0)
        fail(path, where + " has an invalid shape " + v["shape"].dump());
      const auto dim = d.get<uint64_t>();
      if (dim != 0 && bytes > std::numeric_limits<uint64_t>::max() / dim)
        fail(path, where + " has an impossibly large shape " + v["shape"].dump());
      bytes *= dim;
      t.shape.push_back(static_cast<int64_t>(dim));
    }
    for (const auto& o : v["data_offsets"])
      if (!o.is_number_integer() || o.get<int64_t>() < 0)
        fail(path, where + " has invalid data_offsets " + v["data_offsets"].dump());
    t.begin = v["data_offsets"][0].get<uint64_t>();
    t.end = v["data_offsets"][1].get<uint64_t>();
    if (t.end < t.begin) fail(path, where + " has data_offsets that end before they begin");
    if (t.end - t.begin != bytes)
      fail(path, where + " has " + std::to_string(t.end - t.begin) + " bytes of data but its " +
                     t.dtype + " shape " + v["shape"].dump() + " needs " + std::to_string(bytes));
    if (t.end > data_size)
      fail(path, where + " ends at byte " + std::to_string(t.end) + " of the data section, " +
                     "which holds only " + std::to_string(data_size) +
                     " bytes (file truncated or header lying about sizes)");
    file.tensors.push_back(std::move(t));
  }

  std::vector<const TensorEntry*> by_offset;
  for (const auto& t : file.tensors) by_offset.push_back(&t);
  std::sort(by_offset.begin(), by_offset.end(),
            [](const TensorEntry* a, const TensorEntry* b) { return a->begin < b->begin; });
  for (size_t i = 1; i < by_offset.size(); ++i)
    if (by_offset[i]->begin < by_offset[i - 1]->end)
      fail(path, "tensors '" + by_offset[i - 1]->name + "' and '" + by_offset[i]->name +
                     "' overlap in the data section");
  return file;
}

void check_claimed_elements(const SafetensorsFile& file, uint64_t elements, int min_element_bytes,
                            const std::string& claim) {
  const uint64_t data_size = file.file_size - file.data_start;
  const uint64_t per_element = static_cast<uint64_t>(min_element_bytes);
  if (elements <= data_size / per_element) return;
  fail(file.path, claim + ", at least " + std::to_string(per_element) +
                      " bytes each, but the data section holds only " + std::to_string(data_size) +
                      " bytes (file truncated or header lying about sizes)");
}

std::vector<float> read_tensor_as_float(const SafetensorsFile& file, const TensorEntry& t) {
  const std::string where = "tensor '" + t.name + "'";
  if (t.dtype != "F32" && t.dtype != "F16" && t.dtype != "BF16")
    fail(file.path, where + " has dtype " + t.dtype + ", expected F32 (or F16, BF16)");
  std::ifstream in(file.path, std::ios::binary);
  if (!in) fail(file.path, "cannot open file");
  in.seekg(static_cast<std::streamoff>(file.data_start + t.begin));
  const auto n = static_cast<size_t>(t.elements());
  std::vector<float> out(n);
  if (t.dtype == "F32") {
    in.read(reinterpret_cast<char*>(out.data()), static_cast<std::streamsize>(n * 4));
    if (!in) fail(file.path, "cannot read " + where + " (file truncated?)");
    static_assert(sizeof(float) == 4, "float must be IEEE-754 binary32");
    // safetensors data is little-endian, as are all platforms Blender ships for.
  } else {
    std::vector<uint16_t> raw(n);
    in.read(reinterpret_cast<char*>(raw.data()), static_cast<std::streamsize>(n * 2));
    if (!in) fail(file.path, "cannot read " + where + " (file truncated?)");
    for (size_t i = 0; i < n; ++i) {
      if (t.dtype == "F16") {
        out[i] = half_to_float(raw[i]);
      } else {
        const uint32_t bits = static_cast<uint32_t>(raw[i]) << 16;
        std::memcpy(&out[i], &bits, 4);
      }
    }
  }
  return out;
}

}  // namespace dancelm
