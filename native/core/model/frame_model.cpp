#include "model/frame_model.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "base/error.h"

namespace dancelm {

namespace {

// The value a bin stands for in the network's inputs, in [-1, 1]
// (scripts/dancelm_tools/frame_model.py FrameLM.values).
inline float bin_value(int bin, int bins) {
  return (static_cast<float>(bin) + 0.5f) * (2.0f / static_cast<float>(bins)) - 1.0f;
}

void add_row(float* x, const float* a, int n) {
  for (int i = 0; i < n; ++i) x[i] += a[i];
}

}  // namespace

FrameModel::FrameModel(const FrameConfig& config, TensorMap tensors, const std::string& what,
                       kernels::Precision weights, int contact_channels)
    : config_(config), contact_channels_(contact_channels), weights_(weights) {
  config_.validate(what);
  if (contact_channels != 0 && contact_channels != kContactHeadChannels)
    throw Error(what + ": a frame model has 0 or 2 contact channels, got " +
                std::to_string(contact_channels));
  if (config_.contact_head && contact_channels != kContactHeadChannels)
    throw Error(what + ": model_config 'contact_head' needs the tokenizer's contact channels");
  const FrameConfig& c = config_;
  const size_t C = c.channels, D = c.n_embd, d = c.dec_embd, B = c.bins;
  auto take = [&](const std::string& name, size_t size) {
    return take_tensor(tensors, name, size, what);
  };
  auto packed = [&](const std::string& name, size_t out, size_t in) {
    const std::vector<float> w = take(name, out * in);
    return kernels::PackedMatrix(w.data(), static_cast<int>(out), static_cast<int>(in), weights);
  };
  wte_ = take("temporal.wte.weight", c.vocab_size * D);
  bin_emb_ = take("temporal.bin_emb.weight", B * c.bin_embd);
  frame_in_ = packed("temporal.frame_in.weight", D, C * c.bin_embd);
  frame_in_b_ = take("temporal.frame_in.bias", D);
  value_in_ = packed("temporal.value_in.weight", D, C);
  wpe_ = take("temporal.wpe.weight", static_cast<size_t>(c.temporal_positions()) * D);
  temporal_ = BlockStack(temporal_config(), tensors, "temporal.h.", "temporal.ln_f", what, weights);
  ctx_in_ = packed("decoder.ctx_in.weight", d, D);
  ctx_in_b_ = take("decoder.ctx_in.bias", d);
  query_ = take("decoder.query.weight", C * d);
  dec_wpe_ = take("decoder.wpe.weight", C * d);
  loc_in_ = take("decoder.loc_in.weight", C * d);
  prev_bin_ = take("decoder.prev_bin.weight", B * d);
  prev_chan_ = take("decoder.prev_chan.weight", C * d);
  prev_value_ = take("decoder.prev_value.weight", C * d);
  dec_start_ = take("dec_start", d);
  decoder_ = BlockStack(decoder_config(), tensors, "decoder.h.", "decoder.ln_f", what, weights);
  if (c.mixtures) {
    head_mix_ = packed("head_mix.weight", 3 * c.mixtures, d);
    head_mix_b_ = take("head_mix.bias", 3 * c.mixtures);
  }
  if (c.softmax) {
    head_logits_ = packed("head_logits.weight", B, d);
    head_logits_b_ = take("head_logits.bias", B);
  }
  if (c.linear_frames) {
    loc_hist_ = take("loc_hist", C * c.linear_frames * C);
    loc_intra_ = take("loc_intra", C * C);
  }
  loc_bias_ = take("loc_bias", C);
  log_scale_ = take("log_scale", C);
  mixture_ = {c.mixtures, c.bins};
  if (c.frame_conditions)
    cond_in_ = take("temporal.cond_in.weight", static_cast<size_t>(c.condition_tokens()) * D);
  if (c.beat_inputs) beat_in_ = take("temporal.beat_in.weight", D * kBeatFeatures);
  if (c.contact_head) {
    head_contact_ = take("head_contact.weight", kContactHeadChannels * d);
    head_contact_b_ = take("head_contact.bias", kContactHeadChannels);
  }
  if (!tensors.empty()) throw Error(what + ": unexpected tensor '" + tensors.begin()->first + "'");
}

StackConfig FrameModel::temporal_config() const {
  return {config_.n_layer, config_.n_head, config_.n_embd, config_.temporal_positions()};
}

StackConfig FrameModel::decoder_config() const {
  return {config_.dec_layer, config_.dec_head, config_.dec_embd, config_.channels};
}

int64_t FrameModel::step_weight_bytes() const {
  return temporal_.matrix_bytes() + frame_in_.bytes() + value_in_.bytes() +
         decoder_.matrix_bytes() + ctx_in_.bytes() + head_mix_.bytes() + head_logits_.bytes();
}

void FrameModel::condition_embedding(const int* prefixes, int batch, float* out) const {
  const int D = config_.n_embd, P = config_.prefix;
  std::fill(out, out + static_cast<size_t>(batch) * D, 0.0f);
  if (!config_.frame_conditions) return;
  for (int s = 0; s < batch; ++s)
    for (int g = 1; g < P; ++g) {
      const int row = prefixes[static_cast<size_t>(s) * P + g] - config_.bins - 2;
      if (row < 0 || row >= config_.condition_tokens())
        throw Error("frame model: prefix token " + std::to_string(g) + " is not a condition");
      add_row(out + static_cast<size_t>(s) * D, cond_in_.data() + static_cast<size_t>(row) * D, D);
    }
}

void FrameModel::temporal_tokens(KVCache& cache, const int* tokens, int n, float* ctx_out,
                                 bool last_only, const TemporalExtras& extras) const {
  for (int i = 0; i < cache.batch() * n; ++i)
    if (tokens[i] < 0 || tokens[i] >= config_.vocab_size)
      throw Error("frame model: token id " + std::to_string(tokens[i]) +
                  " outside the vocabulary of " + std::to_string(config_.vocab_size));
  temporal(cache, tokens, nullptr, n, ctx_out, last_only, extras);
}

void FrameModel::temporal_frames(KVCache& cache, const int* bins, int n, float* ctx_out,
                                 bool last_only, const TemporalExtras& extras) const {
  for (int i = 0; i < cache.batch() * n * config_.channels; ++i)
    if (bins[i] < 0 || bins[i] >= config_.bins)
      throw Error("frame model: bin " + std::to_string(bins[i]) + " outside 0.." +
                  std::to_string(config_.bins - 1));
  temporal(cache, nullptr, bins, n, ctx_out, last_only, extras);
}

void FrameModel::temporal(KVCache& cache, const int* tokens, const int* bins, int n, float* ctx_out,
                          bool last_only, const TemporalExtras& extras) const {
  const int Bt = cache.batch(), D = config_.n_embd, C = config_.channels, E = config_.bin_embd;
  if (cache.length() + n > config_.temporal_positions())
    throw Error("frame model: " + std::to_string(cache.length() + n) +
                " positions exceed the temporal window of " +
                std::to_string(config_.temporal_positions()));
  const int nt = resolve_threads(cache, threads_);
  const int chunk = BlockStack::max_positions(Bt);
  std::vector<float> emb, values;
  for (int first = 0; first < n; first += chunk) {
    const int cnt = std::min(chunk, n - first), rows = Bt * cnt;
    const int start = cache.length();
    float* x = temporal_.input_rows(cache, cnt);
    if (tokens) {
      for (int s = 0; s < Bt; ++s)
        for (int i = 0; i < cnt; ++i) {
          const int tok = tokens[static_cast<size_t>(s) * n + first + i];
          std::copy(wte_.begin() + static_cast<size_t>(tok) * D,
                    wte_.begin() + static_cast<size_t>(tok + 1) * D,
                    x + static_cast<size_t>(s * cnt + i) * D);
        }
    } else {
      // frame_in(bin embeddings of every channel) + value_in(values), as the reference.
      emb.resize(static_cast<size_t>(rows) * C * E);
      values.resize(static_cast<size_t>(rows) * C);
      for (int s = 0; s < Bt; ++s)
        for (int i = 0; i < cnt; ++i) {
          const int* fb = bins + (static_cast<size_t>(s) * n + first + i) * C;
          const size_t r = static_cast<size_t>(s * cnt + i);
          for (int ch = 0; ch < C; ++ch) {
            std::copy(bin_emb_.begin() + static_cast<size_t>(fb[ch]) * E,
                      bin_emb_.begin() + static_cast<size_t>(fb[ch] + 1) * E,
                      emb.begin() + (r * C + ch) * E);
            values[r * C + ch] = bin_value(fb[ch], config_.bins);
          }
        }
      kernels::linear(emb.data(), rows, frame_in_, frame_in_b_.data(), x, false, nt);
      kernels::linear(values.data(), rows, value_in_, nullptr, x, true, nt);
    }
    for (int s = 0; s < Bt; ++s)
      for (int i = 0; i < cnt; ++i) {
        float* xr = x + static_cast<size_t>(s * cnt + i) * D;
        if (bins && config_.frame_conditions && extras.cond)  // the conditions on every frame
          add_row(xr, extras.cond + static_cast<size_t>(s) * D, D);
        if (config_.beat_inputs && extras.beats) {  // the beat of the frame it predicts
          const float* f = extras.beats + (static_cast<size_t>(s) * n + first + i) * kBeatFeatures;
          for (int k = 0; k < D; ++k) {
            const float* w = beat_in_.data() + static_cast<size_t>(k) * kBeatFeatures;
            xr[k] += ((w[0] * f[0] + w[1] * f[1]) + w[2] * f[2]) + w[3] * f[3];
          }
        }
        add_row(xr, wpe_.data() + static_cast<size_t>(start + i) * D, D);
      }
    temporal_.run(cache, cnt, nt);
    x = temporal_.input_rows(cache, cnt);
    if (!ctx_out) continue;
    for (int s = 0; s < Bt; ++s) {
      if (last_only) {
        if (first + cnt == n)
          temporal_.final_norm(x + static_cast<size_t>(s * cnt + cnt - 1) * D, 1,
                               ctx_out + static_cast<size_t>(s) * D);
        continue;
      }
      temporal_.final_norm(x + static_cast<size_t>(s * cnt) * D, cnt,
                           ctx_out + (static_cast<size_t>(s) * n + first) * D);
    }
  }
}

// ----------------------------------------------------------------------------- DecodeRows

DecodeRows::DecodeRows(const FrameModel& model, int rows, std::vector<int> order)
    : model_(model),
      rows_(rows),
      C_(model.config().channels),
      order_(std::move(order)),
      dec_(model.decoder_config(), rows) {
  if (static_cast<int>(order_.size()) != C_)
    throw Error("frame model: a channel order needs " + std::to_string(C_) + " channels, got " +
                std::to_string(order_.size()));
  position_of_.assign(C_, -1);
  for (int i = 0; i < C_; ++i) {
    const int ch = order_[i];
    if (ch < 0 || ch >= C_ || position_of_[ch] >= 0)
      throw Error("frame model: the channel order is not a permutation of 0.." +
                  std::to_string(C_ - 1));
    position_of_[ch] = i;
  }
  bins_.assign(static_cast<size_t>(rows) * C_, -1);
}

void DecodeRows::begin(const float* ctx, const int* history, const std::vector<bool>* has_history) {
  const FrameConfig& c = model_.config_;
  const int d = c.dec_embd, A = c.linear_frames;
  ctx_proj_.resize(static_cast<size_t>(rows_) * d);
  const int nt = resolve_threads(dec_, model_.threads_);
  kernels::linear(ctx, rows_, model_.ctx_in_, model_.ctx_in_b_.data(), ctx_proj_.data(), false, nt);
  hist_loc_.assign(static_cast<size_t>(rows_) * C_, 0.0);
#pragma omp parallel for num_threads(rows_ >= kMinRowsPerThreadSplit ? nt : 1) schedule(static)
  for (int r = 0; r < rows_; ++r) {
    thread_local std::vector<double> u;
    u.resize(static_cast<size_t>(A) * C_);
    double* h = hist_loc_.data() + static_cast<size_t>(r) * C_;
    const bool has = history && A > 0 && (!has_history || (*has_history)[r]);
    if (has) {
      const int* hb = history + static_cast<size_t>(r) * A * C_;
      for (int j = 0; j < A * C_; ++j) u[j] = bin_value(hb[j], c.bins);
    }
    for (int ch = 0; ch < C_; ++ch) {
      double z = 0.0;
      if (has) {
        const float* w = model_.loc_hist_.data() + static_cast<size_t>(ch) * A * C_;
        for (int j = 0; j < A * C_; ++j) z += static_cast<double>(w[j]) * u[j];
      }
      h[ch] = model_.loc_bias_[ch] + z;
    }
  }
  std::fill(bins_.begin(), bins_.end(), -1);
  dec_.clear();
}

void DecodeRows::set_bin(int r, int channel, int bin) {
  if (bin < 0 || bin >= model_.config_.bins)
    throw Error("frame model: bin " + std::to_string(bin) + " outside 0.." +
                std::to_string(model_.config_.bins - 1));
  if (position_of_[channel] + 1 < dec_.length())
    throw Error("frame model: channel " + std::to_string(channel) +
                " changed after the decoder has read it");
  bins_[static_cast<size_t>(r) * C_ + channel] = bin;
}

void DecodeRows::channel_location(int r, int channel, double* mu_out) const {
  const FrameConfig& c = model_.config_;
  const double* h = hist_loc_.data() + static_cast<size_t>(r) * C_;
  double z = h[channel];
  if (c.linear_frames) {
    // The innovations of the channels earlier in this order: z + sum W[c, c'] (u - h).
    const float* w = model_.loc_intra_.data() + static_cast<size_t>(channel) * C_;
    double innov = 0.0;
    for (int j = 0; j < position_of_[channel]; ++j) {
      const int other = order_[j];
      const double u = bin_value(bins_[static_cast<size_t>(r) * C_ + other], c.bins);
      innov += static_cast<double>(w[other]) * (u - h[other]);
    }
    z += innov;
  }
  *mu_out = (z + 1.0) * (c.bins / 2.0);
}

void DecodeRows::feed(int position, double* log_probs) {
  const FrameConfig& c = model_.config_;
  const int d = c.dec_embd, B = c.bins, K = c.mixtures;
  if (position < dec_.length() || position >= C_)
    throw Error("frame model: cannot feed the decoder to position " + std::to_string(position));
  const int nt = resolve_threads(dec_, model_.threads_);
  const int row_threads = rows_ >= kMinRowsPerThreadSplit ? nt : 1;
  const int chunk = BlockStack::max_positions(rows_);
  std::vector<double> mu(static_cast<size_t>(rows_));
  while (dec_.length() <= position) {
    const int p0 = dec_.length();
    const int cnt = std::min(chunk, position + 1 - p0);
    for (int r = 0; r < rows_; ++r)
      for (int p = p0; p < p0 + cnt; ++p)
        for (int j = 0; j < p; ++j)
          if (bins_[static_cast<size_t>(r) * C_ + order_[j]] < 0)
            throw Error("frame model: channel " + std::to_string(order_[j]) +
                        " must be known before the decoder reads position " + std::to_string(p));
    float* x = model_.decoder_.input_rows(dec_, cnt);
    // Rows are independent: each thread writes its own rows, so any split gives the same.
#pragma omp parallel for num_threads(row_threads) schedule(static)
    for (int r = 0; r < rows_; ++r)
      for (int i = 0; i < cnt; ++i) {
        const int p = p0 + i, ch = order_[p];
        double m;
        channel_location(r, ch, &m);
        if (p == position) mu[r] = m;
        const float loc = static_cast<float>(m * (2.0 / B) - 1.0);
        float* xr = x + static_cast<size_t>(r * cnt + i) * d;
        const float* cp = ctx_proj_.data() + static_cast<size_t>(r) * d;
        const float* q = model_.query_.data() + static_cast<size_t>(ch) * d;
        const float* wp = model_.dec_wpe_.data() + static_cast<size_t>(p) * d;
        const float* li = model_.loc_in_.data() + static_cast<size_t>(ch) * d;
        for (int k = 0; k < d; ++k) xr[k] = ((cp[k] + q[k]) + wp[k]) + loc * li[k];
        if (p == 0) {
          add_row(xr, model_.dec_start_.data(), d);
        } else {
          const int prev = order_[p - 1];
          const int pb = bins_[static_cast<size_t>(r) * C_ + prev];
          const float pu = bin_value(pb, B);
          const float* eb = model_.prev_bin_.data() + static_cast<size_t>(pb) * d;
          const float* ec = model_.prev_chan_.data() + static_cast<size_t>(prev) * d;
          const float* ev = model_.prev_value_.data() + static_cast<size_t>(prev) * d;
          for (int k = 0; k < d; ++k) xr[k] += (eb[k] + ec[k]) + pu * ev[k];
        }
      }
    model_.decoder_.run(dec_, cnt, nt);
    if (dec_.length() <= position || !log_probs) continue;
    // The distribution at `position`, the last position of this chunk.
    x = model_.decoder_.input_rows(dec_, cnt);
    std::vector<float> y(static_cast<size_t>(rows_) * d);
    for (int r = 0; r < rows_; ++r)
      model_.decoder_.final_norm(x + static_cast<size_t>(r * cnt + cnt - 1) * d, 1,
                                 y.data() + static_cast<size_t>(r) * d);
    std::vector<float> raw, logits;
    if (K) {
      raw.resize(static_cast<size_t>(rows_) * 3 * K);
      kernels::linear(y.data(), rows_, model_.head_mix_, model_.head_mix_b_.data(), raw.data(),
                      false, nt);
    }
    if (c.softmax) {
      logits.resize(static_cast<size_t>(rows_) * B);
      kernels::linear(y.data(), rows_, model_.head_logits_, model_.head_logits_b_.data(),
                      logits.data(), false, nt);
    }
    const int ch = order_[position];
#pragma omp parallel for num_threads(row_threads) schedule(static)
    for (int r = 0; r < rows_; ++r) {
      double* out = log_probs + static_cast<size_t>(r) * B;
      bin_log_probs(model_.mixture_, K ? raw.data() + static_cast<size_t>(r) * 3 * K : nullptr,
                    c.softmax ? logits.data() + static_cast<size_t>(r) * B : nullptr, mu[r],
                    model_.log_scale_[ch], out);
      if (ch < model_.contact_channels_)
        contact_distribution(ch, y.data() + static_cast<size_t>(r) * d, out);
    }
  }
}

void DecodeRows::contact_distribution(int channel, const float* y, double* log_probs) const {
  const FrameConfig& c = model_.config_;
  const int B = c.bins;
  double off, on;
  if (c.contact_head) {  // log sigmoid(-l), log sigmoid(l), computed stably
    const float* w = model_.head_contact_.data() + static_cast<size_t>(channel) * c.dec_embd;
    double l = model_.head_contact_b_[channel];
    for (int k = 0; k < c.dec_embd; ++k) l += static_cast<double>(w[k]) * y[k];
    const double soft = std::log1p(std::exp(-std::abs(l)));
    on = std::min(l, 0.0) - soft;
    off = std::min(-l, 0.0) - soft;
  } else {
    const double a = log_probs[0], b = log_probs[B - 1], top = std::max(a, b);
    const double total = top + std::log(std::exp(a - top) + std::exp(b - top));
    off = a - total;
    on = b - total;
  }
  std::fill(log_probs, log_probs + B, -std::numeric_limits<double>::infinity());
  log_probs[0] = off;
  log_probs[B - 1] = on;
}

void DecodeRows::score_all(double* log_p) {
  const FrameConfig& c = model_.config_;
  const int d = c.dec_embd, B = c.bins, K = c.mixtures;
  for (int i = 0; i < rows_ * C_; ++i)
    if (bins_[i] < 0) throw Error("frame model: scoring needs every bin of the frame");
  const int nt = resolve_threads(dec_, model_.threads_);
  const int chunk = BlockStack::max_positions(rows_);
  std::vector<float> y, raw, logits;
  std::vector<double> all(B);
  while (dec_.length() < C_) {
    const int p0 = dec_.length();
    const int cnt = std::min(chunk, C_ - p0);
    // Feed this chunk's positions, then read every one of their outputs.
    std::vector<double> mu(static_cast<size_t>(rows_) * cnt);
    for (int i = 0; i < cnt; ++i)
      for (int r = 0; r < rows_; ++r)
        channel_location(r, order_[p0 + i], &mu[static_cast<size_t>(r) * cnt + i]);
    feed(p0 + cnt - 1, nullptr);
    const int rows = rows_ * cnt;
    float* x = model_.decoder_.input_rows(dec_, cnt);
    y.resize(static_cast<size_t>(rows) * d);
    model_.decoder_.final_norm(x, rows, y.data());
    if (K) {
      raw.resize(static_cast<size_t>(rows) * 3 * K);
      kernels::linear(y.data(), rows, model_.head_mix_, model_.head_mix_b_.data(), raw.data(),
                      false, nt);
    }
    if (c.softmax) {
      logits.resize(static_cast<size_t>(rows) * B);
      kernels::linear(y.data(), rows, model_.head_logits_, model_.head_logits_b_.data(),
                      logits.data(), false, nt);
    }
    for (int r = 0; r < rows_; ++r)
      for (int i = 0; i < cnt; ++i) {
        const size_t row = static_cast<size_t>(r) * cnt + i;
        const int ch = order_[p0 + i];
        const int target = bins_[static_cast<size_t>(r) * C_ + ch];
        double lp;
        if (ch < model_.contact_channels_) {  // bins 0 and B-1 only
          bin_log_probs(model_.mixture_, K ? raw.data() + row * 3 * K : nullptr,
                        c.softmax ? logits.data() + row * B : nullptr, mu[row],
                        model_.log_scale_[ch], all.data());
          contact_distribution(ch, y.data() + row * d, all.data());
          lp = all[target];
        } else if (c.softmax) {
          bin_log_probs(model_.mixture_, K ? raw.data() + row * 3 * K : nullptr,
                        logits.data() + row * B, mu[row], model_.log_scale_[ch], all.data());
          lp = all[target];
        } else {
          lp = bin_log_prob(model_.mixture_, raw.data() + row * 3 * K, mu[row],
                            model_.log_scale_[ch], target);
        }
        log_p[static_cast<size_t>(r) * C_ + ch] = lp;
      }
  }
}

}  // namespace dancelm
