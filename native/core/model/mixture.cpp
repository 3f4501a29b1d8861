#include "model/mixture.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "kernels/kernels.h"

namespace dancelm {

namespace {

// log sigmoid(x), stable; the correction term vanishes below double precision beyond 40.
double log_sigmoid(double x) {
  const double a = std::fabs(x);
  const double tail = a > 40.0 ? 0.0 : std::log1p(std::exp(-a));
  return std::min(x, 0.0) - tail;
}

struct Component {
  double log_w, mu, log_s, inv_s, width;  // width: log(1 - e^(-1/s)), the middle bins' term
};

void components(const MixtureHead& head, const float* raw, double mu_lin, double log_scale,
                std::vector<Component>& out) {
  const int K = head.components;
  out.resize(K);
  double top = raw[0];
  for (int k = 1; k < K; ++k) top = std::max(top, static_cast<double>(raw[k]));
  double total = 0.0;
  for (int k = 0; k < K; ++k) total += std::exp(raw[k] - top);
  const double log_total = top + std::log(total);
  const double base = std::exp(log_scale);
  for (int k = 0; k < K; ++k) {
    Component& c = out[k];
    c.log_w = raw[k] - log_total;
    c.mu = mu_lin + base * raw[K + k];
    c.log_s = std::clamp(log_scale + raw[2 * K + k], kLogScaleMin, kLogScaleMax);
    c.inv_s = std::exp(-c.log_s);
    c.width = std::log(-std::expm1(-c.inv_s));
  }
}

// log P(b) of one component: log sigma(upper) + log sigma(-lower) + width, as in the
// reference (sigma(a) - sigma(c) = sigma(a) sigma(-c) (1 - e^(c - a)), a - c = 1/s).
double component_log_prob(const Component& c, int b, int bins) {
  double lp = 0.0;
  if (b < bins - 1) lp += log_sigmoid((b + 1.0 - c.mu) * c.inv_s);
  if (b > 0) lp += log_sigmoid(-((b - c.mu) * c.inv_s));
  if (b > 0 && b < bins - 1) lp += c.width;
  return lp;
}

double log_sum_exp(const double* v, int n) {
  double top = v[0];
  for (int i = 1; i < n; ++i) top = std::max(top, v[i]);
  if (!std::isfinite(top)) return top;
  double s = 0.0;
  for (int i = 0; i < n; ++i) s += std::exp(v[i] - top);
  return top + std::log(s);
}

}  // namespace

void bin_log_probs(const MixtureHead& head, const float* raw, const float* logits, double mu,
                   double log_scale, double* out) {
  const int B = head.bins, K = head.components;
  if (K > 0) {
    thread_local std::vector<Component> comps;
    thread_local std::vector<kernels::LogisticComponent> logistics;
    components(head, raw, mu, log_scale, comps);
    logistics.resize(K);
    for (int k = 0; k < K; ++k)
      logistics[k] = {comps[k].log_w, comps[k].mu, comps[k].inv_s, comps[k].width};
    kernels::logistic_mixture_log_probs(logistics.data(), K, B, out);
  } else {
    std::fill(out, out + B, 0.0);
  }
  if (logits) {
    for (int b = 0; b < B; ++b) out[b] += logits[b];
    const double norm = log_sum_exp(out, B);
    for (int b = 0; b < B; ++b) out[b] -= norm;
  }
}

double bin_log_prob(const MixtureHead& head, const float* raw, double mu, double log_scale,
                    int target) {
  thread_local std::vector<Component> comps;
  components(head, raw, mu, log_scale, comps);
  double terms[64] = {};
  for (int k = 0; k < head.components; ++k)
    terms[k] = comps[k].log_w + component_log_prob(comps[k], target, head.bins);
  return log_sum_exp(terms, head.components);
}

}  // namespace dancelm
