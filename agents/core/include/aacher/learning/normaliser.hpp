// Running mean/std of a vector quantity (observations or goals), as baselines' Normalizer: sums, sums of
// squares and the count are doubles so workers can all-reduce them exactly.
//   std = sqrt(max(eps^2, sumsq/count - mean^2)); normalise(x) = clip((x - mean) / std, -clip, clip).
// add() accumulates into pending sums; recompute() folds them in (after summing them over workers when a
// collective is given) and refreshes mean/std.
#ifndef AACHER_LEARNING_NORMALISER_HPP
#define AACHER_LEARNING_NORMALISER_HPP

#include <cstdint>
#include <vector>

#include "aacher/learning/aligned.hpp"

#include "aacher/agent.h"

namespace aacher::learning {

class Normaliser {
 public:
  Normaliser() = default;
  Normaliser(uint32_t dim, double eps, double clip);

  uint32_t dim() const { return dim_; }
  // Adds n rows of dim values (row-major).
  void add(const float *x, uint32_t n);
  // Folds the pending sums into the totals (summed over workers first when `collective` is not null).
  void recompute(const aacher_collective *collective);
  // out = clip((x - mean) / std, -clip, clip) for one row of dim values; out may have a stride.
  void normalise(const float *x, float *out) const;

  const AlignedFloats &mean() const { return mean_; }
  const AlignedFloats &std() const { return std_; }
  // Recomputes mean/std from the totals (after they were set, e.g. by a checkpoint load).
  void refresh();

  // Totals, for checkpoints and tests: sum (dim), sumsq (dim), count.
  std::vector<double> sum, sumsq;
  double count = 0.0;

 private:
  uint32_t dim_ = 0;
  double eps_ = 0.01, clip_ = 5.0;
  std::vector<double> pending_;  // sum (dim), sumsq (dim), count (1): one buffer for one all-reduce
  AlignedFloats mean_, std_;
};

}  // namespace aacher::learning

#endif
