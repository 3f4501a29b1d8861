// libFuzzer harness: the safetensors container and the model-file reader (metadata JSON,
// tokenizer spec, model config of either architecture, conditioning and its labels,
// tensors), then the model built from it.
//
// Input: the bytes of a model file. The reader takes a path, so each input is written to
// an in-memory file (memfd) and read through /proc/self/fd. Seeds: tiny flat models carrying
// the bundled model's metadata, the bundled model's header, frame-level models (frame-tiny
// in float32 and float16, and narrowed) (tests/fuzz/make_seeds.py);
// dictionary tests/fuzz/fuzz_model_file.dict.
//
// A custom mutator keeps most mutants well-formed containers: it mutates the JSON header
// and rewrites the 8-byte header length to match, so the fuzzer spends its time in the
// metadata and tokenizer-spec checks instead of failing the length check; one mutation in
// four is on the raw bytes, which fuzzes the container itself.
//
// Both architectures: seeds of format version 2 carry `architecture` "frame" and its config
// (FrameConfig::from_json, the tensors it implies, FrameModel) and conditioning_labels, so
// the dispatch in read_model_file and the frame-level header are fuzzed here too.
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "fuzz_support.h"
#include "model/model.h"

using namespace dancelm;

extern "C" size_t LLVMFuzzerMutate(uint8_t* data, size_t size, size_t max_size);

namespace {

uint64_t read_le64(const uint8_t* p) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

void write_le64(uint8_t* p, uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}

// The in-memory file the reader opens, rewritten for each input.
class MemoryFile {
 public:
  MemoryFile() : fd_(memfd_create("fuzz-model", 0)), path_("/proc/self/fd/" + std::to_string(fd_)) {
    if (fd_ < 0) fuzz::finding("memfd_create failed");
  }
  const std::string& write(const uint8_t* data, size_t size) {
    if (ftruncate(fd_, 0) != 0) fuzz::finding("ftruncate failed");
    size_t done = 0;
    while (done < size) {
      const ssize_t n = pwrite(fd_, data + done, size - done, static_cast<off_t>(done));
      if (n <= 0) fuzz::finding("pwrite failed");
      done += static_cast<size_t>(n);
    }
    return path_;
  }

 private:
  int fd_;
  std::string path_;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static MemoryFile file;
  const std::string& path = file.write(data, size);
  try {
    const auto model = Model::load(path);
    model->info_json();
    model->window_frames();
  } catch (const Error& e) {
    fuzz::expect_message_starts_with(e, path);
  }
  return 0;
}

extern "C" size_t LLVMFuzzerCustomMutator(uint8_t* data, size_t size, size_t max_size,
                                          unsigned int seed) {
  std::minstd_rand random(seed);
  if (size < 8 || random() % 4 == 0) return LLVMFuzzerMutate(data, size, max_size);
  const uint64_t header_length = read_le64(data);
  if (header_length > size - 8) return LLVMFuzzerMutate(data, size, max_size);
  const std::vector<uint8_t> tensor_data(data + 8 + header_length, data + size);
  if (8 + tensor_data.size() >= max_size) return LLVMFuzzerMutate(data, size, max_size);
  // The header may grow by up to 16 KB a mutation: max_size is 1 MiB (frame-tiny seeds must
  // not be cut), and a buffer of that size zeroed for every mutation was most of the time.
  const size_t room = std::min<size_t>(max_size - 8 - tensor_data.size(), header_length + 16384);
  std::vector<uint8_t> header(std::max<size_t>(room, header_length));
  std::memcpy(header.data(), data + 8, header_length);
  const size_t new_length = LLVMFuzzerMutate(header.data(), header_length, room);
  write_le64(data, new_length);
  std::memcpy(data + 8, header.data(), new_length);
  if (!tensor_data.empty())
    std::memcpy(data + 8 + new_length, tensor_data.data(), tensor_data.size());
  return 8 + new_length + tensor_data.size();
}
