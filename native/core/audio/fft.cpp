#include "audio/fft.h"

#include <cmath>
#include <utility>

#include "base/error.h"

namespace dancelm {

Fft::Fft(int size) : size_(size) {
  if (size < 2 || (size & (size - 1)) != 0)
    throw Error("FFT size " + std::to_string(size) + " is not a power of two (2 or more)");
  int bits = 0;
  while ((1 << bits) < size) ++bits;
  reversed_.resize(size);
  for (int i = 0; i < size; ++i) {
    int r = 0;
    for (int b = 0; b < bits; ++b) r |= ((i >> b) & 1) << (bits - 1 - b);
    reversed_[i] = r;
  }
  twiddle_.resize(size / 2);
  for (int k = 0; k < size / 2; ++k) {
    const double angle = -2.0 * M_PI * k / size;
    twiddle_[k] = {static_cast<float>(std::cos(angle)), static_cast<float>(std::sin(angle))};
  }
}

void Fft::forward(std::complex<float>* x) const {
  for (int i = 0; i < size_; ++i)
    if (i < reversed_[i]) std::swap(x[i], x[reversed_[i]]);
  for (int half = 1; half < size_; half *= 2) {
    const int stride = size_ / (2 * half);
    for (int start = 0; start < size_; start += 2 * half) {
      for (int k = 0; k < half; ++k) {
        // The product written out: std::complex's operator* checks for NaN and infinity
        // (Annex G) on every call, several times slower.
        const std::complex<float> w = twiddle_[k * stride], v = x[start + k + half];
        const std::complex<float> t(w.real() * v.real() - w.imag() * v.imag(),
                                    w.real() * v.imag() + w.imag() * v.real());
        x[start + k + half] = x[start + k] - t;
        x[start + k] += t;
      }
    }
  }
}

}  // namespace dancelm
