// The learner's matrix kernels, one table per instruction set, chosen once at run time from the CPU's features
// (or forced with AACHER_ISA=portable|avx2|avx512). Matrices are column-major; the MLP keeps one sample per
// column, so a layer's forward is C = W X and its backward dW = dZ X^T, dX = W^T dZ.
//
// A product may be followed by an epilogue applied to each finished column of C while it is still in cache:
// the ReLU, the LayerNorm (statistics, normalised values kept for the backward, gain and bias) and, in the
// backward, the ReLU mask and the LayerNorm backward with its parameter-gradient row sums. So a hidden layer's
// forward is one call, and so is "input gradient of layer l+1, then through layer l's activation".
#ifndef AACHER_LEARNING_KERNELS_HPP
#define AACHER_LEARNING_KERNELS_HPP

#include <cstdint>
#include <string>

namespace aacher::learning::kernels {

enum class Isa : uint8_t { portable, avx2, avx512 };

// How C starts: C = op(A) op(B); C += op(A) op(B); C = bias (one value per row) + op(A) op(B).
enum class Init : uint8_t { zero, accumulate, bias };

enum class Epilogue : uint8_t {
  none,
  relu,                     // C = max(C, 0)
  layernorm_relu,           // per column: xhat = (c - mean) * rstd, kept if e.xhat; C = max(xhat * gain + beta, 0)
  relu_backward,            // C (gradient wrt a ReLU output) = C where act > 0, else 0
  layernorm_relu_backward,  // the ReLU mask (where xhat * gain + beta > 0), then the LayerNorm backward: C becomes
                            // the pre-LayerNorm gradient
};

// C (m x n, leading dimension ldc) = init + op(A) op(B), op(A) m x k, op(B) k x n. A is m x k column-major
// with leading dimension lda, or (ta) k x m; likewise B.
struct Gemm {
  bool ta = false, tb = false;
  long m = 0, n = 0, k = 0;
  const float *a = nullptr;
  long lda = 0;
  const float *b = nullptr;
  long ldb = 0;
  float *c = nullptr;
  long ldc = 0;
  Init init = Init::zero;
  const float *bias = nullptr;  // m values (Init::bias)
};

// What an epilogue reads and writes. Matrices are m x n with C's leading dimension; vectors have m values
// (one per row) or n values (one per column).
struct Epi {
  Epilogue kind = Epilogue::none;
  const float *gain = nullptr;  // m: LayerNorm gain
  const float *beta = nullptr;  // m: LayerNorm bias
  float *xhat = nullptr;        // m x n: normalised values, written by the forward (unless null), read by the backward
  float *rstd = nullptr;        // n: 1 / sqrt(var + eps) per column, likewise (with xhat)
  const float *act = nullptr;   // m x n: the layer's forward output, for the ReLU mask (relu_backward)
  // Backward: the first grad_cols columns add their gradients to these row sums (each may be null):
  // d_bias += the final C, d_gain += (masked gradient) * xhat, d_beta += the masked gradient.
  long grad_cols = 0;
  float *d_bias = nullptr, *d_gain = nullptr, *d_beta = nullptr;
};

constexpr float kLayerNormEps = 1e-5f;

using GemmFn = void (*)(const Gemm &g, const Epi &e);

struct Table {
  Isa isa;
  const char *name;
  GemmFn gemm;
  // The same with op(A) and op(B) rounded to bf16 and products accumulated in fp32 (vdpbf16ps), products with
  // few rows (output layers) left in fp32; null where the CPU lacks avx512_bf16. The AVX2 table's is an
  // emulation of that arithmetic on FMAs (same rounding and accumulation order), for numerical studies only.
  GemmFn gemm_bf16;
  // The measured peak of this core (GFLOP/s, over about `seconds`): independent FMAs in registers, and
  // vdpbf16ps where gemm_bf16 is real (else null). The yardstick for the products' efficiency.
  double (*fma_peak)(double seconds);
  double (*bf16_peak)(double seconds);
};

// The table for an instruction set, or null where this build or CPU lacks it.
const Table *table(Isa isa);
// The best table for this CPU, or the one AACHER_ISA names (an error naming the value and what this CPU has,
// thrown as std::runtime_error, if it names one this CPU or build cannot run).
const Table &select();
// The bf16 product: the AVX-512 table's where the CPU has avx512_bf16; with AACHER_BF16_EMULATE=1 the AVX2
// emulation; otherwise a std::runtime_error saying what this CPU has.
GemmFn select_bf16();
// What this CPU offers, e.g. "avx512 (avx512_bf16), avx2, portable".
std::string available();
bool cpu_has_avx512_bf16();

}  // namespace aacher::learning::kernels

#endif
