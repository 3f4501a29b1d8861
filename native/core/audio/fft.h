// A small radix-2 FFT for the onset envelope (onset_envelope.h): complex, in place, sizes
// that are powers of two. Twiddles and the bit-reversal order are computed once per size.
#pragma once
#include <complex>
#include <vector>

namespace dancelm {

class Fft {
 public:
  explicit Fft(int size);  // size: a power of two, 2 or more (dancelm::Error otherwise)
  int size() const { return size_; }
  // The forward transform of `x` (size() values), in place: X[k] = sum_n x[n] e^(-2 pi i kn/N).
  void forward(std::complex<float>* x) const;

 private:
  int size_;
  std::vector<int> reversed_;                 // bit-reversed index of each position
  std::vector<std::complex<float>> twiddle_;  // e^(-2 pi i k / N), k < N/2
};

}  // namespace dancelm
