#include "aacher/learning/adam.hpp"

#include <algorithm>
#include <cmath>

#include "aacher/thread_pool.hpp"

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

float Adam::begin_step() {
  ++step;
  const double t = double(step);
  return float(double(lr) * std::sqrt(1.0 - std::pow(double(beta2), t)) / (1.0 - std::pow(double(beta1), t)));
}

void Adam::apply(float *params, const float *grad, size_t begin, size_t end, float a) {
  // One pass, vectorised (sqrt and division are exactly rounded, so the bits are those of a scalar loop; this
  // file is built with -fno-math-errno so the compiler may use the vector sqrt).
  const float b1 = beta1, c1 = 1.0f - beta1, b2 = beta2, c2 = 1.0f - beta2, e = eps;
  float *__restrict mm = m.data(), *__restrict vv = v.data(), *__restrict p = params;
  const float *__restrict g = grad;
  for (size_t i = begin; i < end; ++i) {
    const float mi = b1 * mm[i] + c1 * g[i];
    const float vi = b2 * vv[i] + c2 * (g[i] * g[i]);
    mm[i] = mi;
    vv[i] = vi;
    p[i] -= a * mi / (std::sqrt(vi) + e);
  }
}

void Adam::update(float *params, const float *grad, ThreadPool *pool) {
  const float a = begin_step();
  for_chunks(m.size(), pool, [&](size_t begin, size_t end) { apply(params, grad, begin, end, a); });
}

void polyak_update(float *target, const float *main, size_t n, float polyak, ThreadPool *pool) {
  const float keep = polyak, take = 1.0f - polyak;
  for_chunks(n, pool, [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) target[i] = keep * target[i] + take * main[i];
  });
}

}  // namespace aacher::learning
