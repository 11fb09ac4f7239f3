#include "aacher/learning/normaliser.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace aacher::learning {

Normaliser::Normaliser(uint32_t dim, double eps, double clip)
    : sum(dim, 0.0), sumsq(dim, 0.0), dim_(dim), eps_(eps), clip_(clip), pending_(2 * size_t(dim) + 1, 0.0) {
  refresh();
}

void Normaliser::add(const float *x, uint32_t n) {
  double *ps = pending_.data(), *pq = ps + dim_;
  for (uint32_t r = 0; r < n; ++r) {
    const float *row = x + size_t(r) * dim_;
    for (uint32_t i = 0; i < dim_; ++i) {
      const double v = row[i];
      ps[i] += v;
      pq[i] += v * v;
    }
  }
  pending_[2 * size_t(dim_)] += n;
}

void Normaliser::recompute(const aacher_collective *collective) {
  if (collective) {
    const aacher_status st = collective->allreduce_sum_f64(collective, pending_.data(), pending_.size());
    if (st != AACHER_OK) throw std::runtime_error("normaliser: all-reduce failed with status " + std::to_string(st));
  }
  for (uint32_t i = 0; i < dim_; ++i) {
    sum[i] += pending_[i];
    sumsq[i] += pending_[dim_ + i];
  }
  count += pending_[2 * size_t(dim_)];
  std::fill(pending_.begin(), pending_.end(), 0.0);
  refresh();
}

void Normaliser::refresh() {
  mean_.assign(dim_, 0.0f);
  std_.assign(dim_, 1.0f);
  if (count <= 0.0) {
    // No data yet: mean 0 and std 1 (baselines starts from zero sums, giving std = eps; 1 keeps early
    // actions sane and is replaced by the first statistics).
    return;
  }
  for (uint32_t i = 0; i < dim_; ++i) {
    const double mu = sum[i] / count;
    const double var = std::max(eps_ * eps_, sumsq[i] / count - mu * mu);
    mean_[i] = float(mu);
    std_[i] = float(std::sqrt(var));
  }
}

void Normaliser::normalise(const float *x, float *out) const {
  const float c = float(clip_);
  for (uint32_t i = 0; i < dim_; ++i) out[i] = std::clamp((x[i] - mean_[i]) / std_[i], -c, c);
}

}  // namespace aacher::learning
