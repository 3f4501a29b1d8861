// The project's own reader of the safetensors container: an 8-byte little-endian header
// length N, N bytes of JSON (tensor name -> {dtype, shape, data_offsets}, plus an optional
// "__metadata__" string map), then the raw little-endian tensor data. Every structural
// problem is a dancelm::Error naming the file and what is wrong.
#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace dancelm {

// A header longer than this is not a model file but garbage (the safetensors package caps
// it at 100,000,000 bytes). Exported as dancelm_native.SAFETENSORS_MAX_HEADER_BYTES; the
// standard-library reader of model headers (dancelm_tools/model_header.py) keeps a copy.
constexpr uint64_t kMaxSafetensorsHeaderBytes = 100ull * 1024 * 1024;

struct TensorEntry {
  std::string name;
  std::string dtype;  // "F32", "F16", "BF16", "I64", ...
  std::vector<int64_t> shape;
  uint64_t begin = 0;  // byte offsets into the data section
  uint64_t end = 0;
  int64_t elements() const;
};

struct SafetensorsFile {
  std::string path;
  uint64_t file_size = 0;
  uint64_t data_start = 0;           // 8 + header length
  std::vector<TensorEntry> tensors;  // in header order
  std::map<std::string, std::string> metadata;

  // The entry of a tensor, or nullptr.
  const TensorEntry* find(const std::string& name) const;
};

// Bytes per element of a safetensors dtype, or 0 when the dtype is unknown.
int dtype_size(const std::string& dtype);

// Reads and validates the header: length within the file, JSON object, known dtypes,
// non-negative shapes whose byte size matches data_offsets, offsets inside the data section
// and not overlapping, metadata values all strings.
SafetensorsFile read_safetensors_header(const std::string& path);

// Refuses, naming the file and `claim` (e.g. "model_config claims N parameters"), a size
// that the metadata claims when the data section cannot hold it: `elements` values of at
// least `min_element_bytes` each. Readers
// call it before they allocate anything for a claimed size, so a header that lies costs
// nothing.
void check_claimed_elements(const SafetensorsFile& file, uint64_t elements, int min_element_bytes,
                            const std::string& claim);

// Reads one tensor's data as float32, converting F16 and BF16; other dtypes are an error
// naming the tensor.
std::vector<float> read_tensor_as_float(const SafetensorsFile& file, const TensorEntry& entry);

}  // namespace dancelm
