#include "aacher/learning/adam.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "aacher/learning/thread_pool.hpp"

namespace aacher::learning {

namespace {
// Splits [0, n) into chunks of a fixed size (independent of the thread count) and runs f(begin, end) on each.
template <class F>
void for_chunks(size_t n, ThreadPool *pool, F &&f) {
  constexpr size_t kChunk = 1 << 15;
  const size_t chunks = (n + kChunk - 1) / kChunk;
  auto task = [&](size_t c) { f(c * kChunk, std::min(n, (c + 1) * kChunk)); };
  if (pool)
    pool->run(chunks, task);
  else
    for (size_t c = 0; c < chunks; ++c) task(c);
}
}  // namespace

void Adam::update(float *params, const float *grad, ThreadPool *pool) {
  ++step;
  const double t = double(step);
  const float a = float(double(lr) * std::sqrt(1.0 - std::pow(double(beta2), t)) / (1.0 - std::pow(double(beta1), t)));
  const float b1 = beta1, b2 = beta2, e = eps;
  float *mp = m.data(), *vp = v.data();
  for_chunks(m.size(), pool, [&](size_t begin, size_t end) {
    // Eigen arrays: vectorised sqrt (a plain loop with std::sqrt is not, because of errno).
    using Arr = Eigen::Map<Eigen::ArrayXf>;
    const Eigen::Index n = Eigen::Index(end - begin);
    Arr mi(mp + begin, n), vi(vp + begin, n), p(params + begin, n);
    Eigen::Map<const Eigen::ArrayXf> g(grad + begin, n);
    mi = b1 * mi + (1.0f - b1) * g;
    vi = b2 * vi + (1.0f - b2) * g.square();
    p -= a * mi / (vi.sqrt() + e);
  });
}

void polyak_update(float *target, const float *main, size_t n, float polyak, ThreadPool *pool) {
  const float keep = polyak, take = 1.0f - polyak;
  for_chunks(n, pool, [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) target[i] = keep * target[i] + take * main[i];
  });
}

}  // namespace aacher::learning
