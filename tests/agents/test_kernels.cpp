// The learner's kernels against a naive reference: every transpose case, init mode and epilogue, on the
// learner's shapes and on odd ones, for every kernel table this CPU can run, and for the 16-lane tile code of
// the AVX-512 kernels run through two AVX2 registers (Emu16), so that code is checked on any AVX2 machine.
// This file is compiled with -mavx2 -mfma; the tests that use those instructions skip on a CPU without them.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <cstdlib>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "kernels/simd.hpp"
#include "kernels/gemm_bf16.hpp"
#include "kernels/kernels.hpp"

namespace k = aacher::learning::kernels;

namespace {

bool cpu_avx2() { return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"); }

struct Case {
  bool ta, tb;
  long m, n, k;
  k::Init init;
  k::Epilogue epi;
  long grad_cols;
};

std::string name(const Case &c) {
  return "ta=" + std::to_string(c.ta) + " tb=" + std::to_string(c.tb) + " m=" + std::to_string(c.m) +
         " n=" + std::to_string(c.n) + " k=" + std::to_string(c.k) + " init=" + std::to_string(int(c.init)) +
         " epilogue=" + std::to_string(int(c.epi)) + " grad_cols=" + std::to_string(c.grad_cols);
}

// Everything one case reads and writes, with a double-precision reference of the same computation.
struct Problem {
  Case c;
  long lda, ldb, ldc;
  std::vector<float> a, b, c0, bias, gain, beta, act, xhat_in, rstd_in;

  explicit Problem(const Case &cs, uint32_t seed) : c(cs) {
    std::mt19937 rng(seed);
    std::normal_distribution<float> nd;
    auto fill = [&](std::vector<float> &v, size_t n, float scale) {
      v.resize(n);
      for (float &x : v) x = scale * nd(rng);
    };
    lda = (c.ta ? c.k : c.m) + 3;  // leading dimensions larger than the rows, to catch stride mistakes
    ldb = (c.tb ? c.n : c.k) + 2;
    ldc = c.m + 5;
    fill(a, size_t(lda) * (c.ta ? c.m : c.k), 1.0f);
    fill(b, size_t(ldb) * (c.tb ? c.k : c.n), 1.0f);
    fill(c0, size_t(ldc) * c.n, 1.0f);
    fill(bias, c.m, 1.0f);
    fill(gain, c.m, 1.0f);
    fill(beta, c.m, 1.0f);
    fill(act, size_t(ldc) * c.n, 1.0f);  // about half positive: the ReLU mask
    fill(xhat_in, size_t(ldc) * c.n, 1.0f);
    fill(rstd_in, c.n, 0.5f);
    for (float &r : rstd_in) r = std::fabs(r) + 0.1f;
  }

  double product(long i, long j) const {
    double s = 0.0;
    for (long p = 0; p < c.k; ++p) {
      const double x = c.ta ? a[p + lda * i] : a[i + lda * p];
      const double y = c.tb ? b[j + ldb * p] : b[p + ldb * j];
      s += x * y;
    }
    return s;
  }

  // The reference: C, xhat, rstd (forward LayerNorm) and the row sums (backward).
  struct Out {
    std::vector<double> c, xhat, rstd, d_bias, d_gain, d_beta;
  };
  Out reference() const {
    Out o;
    o.c.assign(size_t(ldc) * c.n, 0.0);
    o.xhat.assign(size_t(ldc) * c.n, 0.0);
    o.rstd.assign(c.n, 0.0);
    o.d_bias.assign(c.m, 0.0);
    o.d_gain.assign(c.m, 0.0);
    o.d_beta.assign(c.m, 0.0);
    for (long j = 0; j < c.n; ++j) {
      std::vector<double> col(c.m);
      for (long i = 0; i < c.m; ++i) {
        const double start = c.init == k::Init::accumulate ? c0[i + ldc * j] : c.init == k::Init::bias ? bias[i] : 0.0;
        col[i] = start + product(i, j);
      }
      const bool grad = j < c.grad_cols;
      switch (c.epi) {
        case k::Epilogue::none:
          break;
        case k::Epilogue::relu:
          for (double &v : col) v = std::max(v, 0.0);
          break;
        case k::Epilogue::layernorm_relu: {
          double mean = 0.0, var = 0.0;
          for (double v : col) mean += v;
          mean /= double(c.m);
          for (double v : col) var += (v - mean) * (v - mean);
          const double r = 1.0 / std::sqrt(var / double(c.m) + k::kLayerNormEps);
          o.rstd[j] = r;
          for (long i = 0; i < c.m; ++i) {
            o.xhat[i + ldc * j] = (col[i] - mean) * r;
            col[i] = std::max(o.xhat[i + ldc * j] * gain[i] + beta[i], 0.0);
          }
          break;
        }
        case k::Epilogue::relu_backward:
          for (long i = 0; i < c.m; ++i) {
            if (!(act[i + ldc * j] > 0.0f)) col[i] = 0.0;
            if (grad) o.d_bias[i] += col[i];
          }
          break;
        case k::Epilogue::layernorm_relu_backward: {
          double m1 = 0.0, m2 = 0.0;
          std::vector<double> dg(c.m);
          for (long i = 0; i < c.m; ++i) {
            // The ReLU's output, max(xhat gain + beta, 0), is rebuilt from xhat for its mask.
            const double x = xhat_in[i + ldc * j], d = std::fma(xhat_in[i + ldc * j], gain[i], beta[i]) > 0.0f ? col[i] : 0.0;
            if (grad) o.d_gain[i] += d * x, o.d_beta[i] += d;
            dg[i] = d * gain[i];
            m1 += dg[i];
            m2 += dg[i] * x;
          }
          m1 /= double(c.m);
          m2 /= double(c.m);
          for (long i = 0; i < c.m; ++i) {
            col[i] = (dg[i] - m1 - xhat_in[i + ldc * j] * m2) * rstd_in[j];
            if (grad) o.d_bias[i] += col[i];
          }
          break;
        }
      }
      for (long i = 0; i < c.m; ++i) o.c[i + ldc * j] = col[i];
    }
    return o;
  }

  // Runs `gemm` and compares every output with the reference.
  void check(const std::function<void(const k::Gemm &, const k::Epi &)> &gemm, const std::string &what) const {
    std::vector<float> cc = c0, xhat(size_t(ldc) * c.n, 0.0f), rstd(c.n, 0.0f), db(c.m, 0.0f), dgn(c.m, 0.0f),
                       dbt(c.m, 0.0f);
    std::vector<float> xin = xhat_in, rin = rstd_in;
    k::Gemm g;
    g.ta = c.ta;
    g.tb = c.tb;
    g.m = c.m;
    g.n = c.n;
    g.k = c.k;
    g.a = a.data();
    g.lda = lda;
    g.b = b.data();
    g.ldb = ldb;
    g.c = cc.data();
    g.ldc = ldc;
    g.init = c.init;
    g.bias = bias.data();
    k::Epi e;
    e.kind = c.epi;
    e.gain = gain.data();
    e.beta = beta.data();
    const bool backward = c.epi == k::Epilogue::relu_backward || c.epi == k::Epilogue::layernorm_relu_backward;
    e.xhat = backward ? xin.data() : xhat.data();
    e.rstd = backward ? rin.data() : rstd.data();
    e.act = act.data();
    e.grad_cols = c.grad_cols;
    e.d_bias = db.data();
    e.d_gain = dgn.data();
    e.d_beta = dbt.data();
    gemm(g, e);
    const Out ref = reference();
    const double tol = 1e-4 * std::sqrt(double(c.k) + 1.0);
    auto near = [&](double want, float got) { return std::fabs(want - got) <= tol * (1.0 + std::fabs(want)); };
    int bad = 0;
    for (long j = 0; j < c.n && bad < 5; ++j)
      for (long i = 0; i < ldc && bad < 5; ++i) {
        const size_t at = size_t(i + ldc * j);
        const double want = i < c.m ? ref.c[at] : c0[at];  // rows past m are never written
        if (!near(want, cc[at])) ADD_FAILURE() << what << " " << name(c) << ": C(" << i << "," << j << ") " << cc[at] << " vs " << want, ++bad;
      }
    if (c.epi == k::Epilogue::layernorm_relu)
      for (long j = 0; j < c.n; ++j) {
        EXPECT_TRUE(near(ref.rstd[j], rstd[j])) << what << " " << name(c) << ": rstd " << j;
        for (long i = 0; i < c.m; ++i)
          EXPECT_TRUE(near(ref.xhat[i + ldc * j], xhat[i + ldc * j])) << what << " " << name(c) << ": xhat " << i;
      }
    if (backward)
      for (long i = 0; i < c.m; ++i) {
        EXPECT_TRUE(near(ref.d_bias[i], db[i])) << what << " " << name(c) << ": d_bias " << i;
        if (c.epi == k::Epilogue::layernorm_relu_backward) {
          EXPECT_TRUE(near(ref.d_gain[i], dgn[i])) << what << " " << name(c) << ": d_gain " << i;
          EXPECT_TRUE(near(ref.d_beta[i], dbt[i])) << what << " " << name(c) << ": d_beta " << i;
        }
      }
  }
};

// The MLP's shapes (Push sizes: inputs 28 and 32, 256 hidden, outputs 4 and 1, batch 256 and 512) and odd ones
// around the tile sizes, in every transpose case, with every init mode; the epilogues on the shapes they get.
std::vector<Case> cases() {
  std::vector<Case> out;
  const long shapes[][3] = {{256, 256, 256}, {256, 512, 28}, {256, 28, 256}, {4, 256, 256}, {1, 512, 256},
                            {256, 256, 4},   {256, 256, 1},  {32, 7, 600},  {37, 29, 41},  {17, 13, 9},
                            {5, 3, 2},       {16, 6, 16},    {33, 19, 1},   {9, 40, 520},  {1, 1, 1},
                            {300, 11, 3},    {256, 2, 256},  {300, 1, 28},  {130, 2, 600}};
  for (const auto &s : shapes)
    for (int t = 0; t < 4; ++t)
      for (k::Init init : {k::Init::zero, k::Init::accumulate, k::Init::bias})
        out.push_back({bool(t & 1), bool(t & 2), s[0], s[1], s[2], init, k::Epilogue::none, 0});
  const long epi_shapes[][3] = {{256, 256, 256}, {256, 40, 28}, {37, 29, 41}, {9, 14, 5}, {300, 13, 600}, {300, 2, 40}};
  for (const auto &s : epi_shapes)
    for (k::Epilogue epi : {k::Epilogue::relu, k::Epilogue::layernorm_relu, k::Epilogue::relu_backward,
                            k::Epilogue::layernorm_relu_backward})
      for (long gc : {s[1], s[1] / 2})
        out.push_back({epi == k::Epilogue::relu_backward || epi == k::Epilogue::layernorm_relu_backward, false, s[0],
                       s[1], s[2], epi == k::Epilogue::layernorm_relu || epi == k::Epilogue::relu ? k::Init::bias : k::Init::zero,
                       epi, gc});
  return out;
}

void check_all(const std::function<void(const k::Gemm &, const k::Epi &)> &gemm, const std::string &what) {
  uint32_t seed = 1;
  for (const Case &c : cases()) Problem(c, seed++).check(gemm, what);
}

// bf16 rounding as the kernels do it: to nearest even, denormal inputs as zero.
float bf16(float x) {
  uint32_t u;
  std::memcpy(&u, &x, 4);
  if ((u & 0x7F800000u) == 0) u &= 0x80000000u;
  u = (u + 0x7FFFu + ((u >> 16) & 1u)) & 0xFFFF0000u;
  float y;
  std::memcpy(&y, &u, 4);
  return y;
}

// The bf16 product element by element, in vdpbf16ps's order: per pair of k, the odd product then the even one
// added with one rounding each. The kernels (emulated and real) do exactly this per lane.
void check_bf16(k::GemmFn gemm, const std::string &what, bool exact) {
  uint32_t seed = 100;
  for (const Case &c : cases()) {
    if (c.epi != k::Epilogue::none) continue;
    Problem p(c, seed++);
    if (c.m <= 8 || c.k <= 0) {  // few rows: computed in fp32
      p.check(gemm, what + " (fp32 rows)");
      continue;
    }
    std::vector<float> cc = p.c0;
    k::Gemm g;
    g.ta = c.ta, g.tb = c.tb, g.m = c.m, g.n = c.n, g.k = c.k, g.a = p.a.data(), g.lda = p.lda;
    g.b = p.b.data(), g.ldb = p.ldb, g.c = cc.data(), g.ldc = p.ldc, g.init = c.init, g.bias = p.bias.data();
    gemm(g, k::Epi{});
    int bad = 0;
    for (long j = 0; j < c.n && bad < 5; ++j)
      for (long i = 0; i < c.m && bad < 5; ++i) {
        float s = c.init == k::Init::accumulate ? p.c0[i + p.ldc * j] : c.init == k::Init::bias ? p.bias[i] : 0.0f;
        // Pairs (0, 1), (2, 3), ...: the k blocks of long products are even, so no pair straddles two.
        auto av = [&](long q) { return q < c.k ? bf16(c.ta ? p.a[q + p.lda * i] : p.a[i + p.lda * q]) : 0.0f; };
        auto bv = [&](long q) { return q < c.k ? bf16(c.tb ? p.b[j + p.ldb * q] : p.b[q + p.ldb * j]) : 0.0f; };
        for (long q = 0; q < c.k; q += 2) {
          s = std::fmaf(av(q + 1), bv(q + 1), s);
          s = std::fmaf(av(q), bv(q), s);
        }
        const float got = cc[i + p.ldc * j];
        const bool ok = exact ? got == s : std::fabs(got - s) <= 1e-5f * (1.0f + std::fabs(s));
        if (!ok) ADD_FAILURE() << what << " " << name(c) << ": C(" << i << "," << j << ") " << got << " vs " << s, ++bad;
      }
  }
}

}  // namespace

TEST(Kernels, Bf16EmulationIsExactlyThePairedArithmetic) {
  if (!cpu_avx2()) GTEST_SKIP() << "this CPU has no AVX2";
  check_bf16(k::table(k::Isa::avx2)->gemm_bf16, "avx2 bf16 emulation", true);
  check_bf16(&KernBf16<Emu16>::gemm, "emu16 bf16 emulation", true);
}

TEST(Kernels, Bf16OnThisCpuMatchesThePairedArithmetic) {
  const k::Table *t = k::table(k::Isa::avx512);
  if (!t || !t->gemm_bf16) GTEST_SKIP() << "this CPU has no avx512_bf16 (it has " << k::available() << ")";
  check_bf16(t->gemm_bf16, "avx512_bf16", false);
}

TEST(Kernels, EveryTableOfThisCpuMatchesTheReference) {
  int tables = 0;
  for (k::Isa isa : {k::Isa::portable, k::Isa::avx2, k::Isa::avx512}) {
    const k::Table *t = k::table(isa);
    if (!t) continue;
    ++tables;
    check_all(t->gemm, t->name);
  }
  EXPECT_GE(tables, 1);  // the portable table is always there
}

TEST(Kernels, SixteenLaneTilesMatchTheReference) {
  if (!cpu_avx2()) GTEST_SKIP() << "this CPU has no AVX2";
  check_all(&Kern<Emu16>::gemm, "emu16");
}

TEST(Kernels, ColumnsDoNotDependOnTheRangeTheyAreComputedIn) {
  // The MLP splits a batch's columns over tasks: each column must come out bit-identical.
  for (k::Isa isa : {k::Isa::portable, k::Isa::avx2, k::Isa::avx512}) {
    const k::Table *t = k::table(isa);
    if (!t || isa == k::Isa::portable) continue;  // (Eigen's products are blocked by their size)
    Problem p({false, false, 256, 300, 256, k::Init::bias, k::Epilogue::layernorm_relu, 0}, 9);
    auto run = [&](long col0, long ncols, std::vector<float> &c, std::vector<float> &xhat, std::vector<float> &rstd) {
      k::Gemm g;
      g.m = p.c.m, g.n = ncols, g.k = p.c.k, g.a = p.a.data(), g.lda = p.lda;
      g.b = p.b.data() + col0 * p.ldb, g.ldb = p.ldb, g.c = c.data() + col0 * p.ldc, g.ldc = p.ldc;
      g.init = k::Init::bias, g.bias = p.bias.data();
      k::Epi e;
      e.kind = k::Epilogue::layernorm_relu, e.gain = p.gain.data(), e.beta = p.beta.data();
      e.xhat = xhat.data() + col0 * p.ldc, e.rstd = rstd.data() + col0;
      t->gemm(g, e);
    };
    std::vector<float> c1(p.c0.size()), c2(p.c0.size()), x1(p.c0.size()), x2(p.c0.size()), r1(300), r2(300);
    run(0, 300, c1, x1, r1);
    run(0, 128, c2, x2, r2);
    run(128, 128, c2, x2, r2);
    run(256, 41, c2, x2, r2);
    run(297, 1, c2, x2, r2);  // one and two columns take taller tiles
    run(298, 2, c2, x2, r2);
    EXPECT_EQ(c1, c2) << t->name;
    EXPECT_EQ(x1, x2) << t->name;
    EXPECT_EQ(r1, r2) << t->name;
  }
}

TEST(Kernels, SelectHonoursAacherIsa) {
  const char *old = std::getenv("AACHER_ISA");
  const std::string keep = old ? old : "";
  setenv("AACHER_ISA", "portable", 1);
  EXPECT_EQ(k::select().isa, k::Isa::portable);
  setenv("AACHER_ISA", "sse9", 1);
  try {
    k::select();
    ADD_FAILURE() << "an unknown AACHER_ISA was accepted";
  } catch (const std::runtime_error &e) {
    EXPECT_NE(std::string(e.what()).find("AACHER_ISA=sse9"), std::string::npos) << e.what();
  }
  if (!k::table(k::Isa::avx512)) {
    setenv("AACHER_ISA", "avx512", 1);
    try {
      k::select();
      ADD_FAILURE() << "AACHER_ISA=avx512 was accepted on a CPU without it";
    } catch (const std::runtime_error &e) {
      EXPECT_NE(std::string(e.what()).find("cannot run it"), std::string::npos) << e.what();
    }
  }
  if (old) {
    setenv("AACHER_ISA", keep.c_str(), 1);
  } else {
    unsetenv("AACHER_ISA");
    if (k::table(k::Isa::avx2)) {
      EXPECT_NE(k::select().isa, k::Isa::portable);
    }
  }
}
