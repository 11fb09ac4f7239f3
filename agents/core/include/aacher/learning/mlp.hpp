// An ensemble of identical MLPs (Linear -> [LayerNorm] -> ReLU hidden layers, a linear output layer) whose
// parameters lie member after member in one flat float array, so optimisers, Polyak averaging, MPI all-reduce
// and checkpoints see one buffer. Forward and backward are written out per layer on the kernels of
// src/kernels (no autodiff); activations are kept in a Trace sized once for a maximum batch, so no call
// allocates.
//
// Matrices are column-major with one sample per column: an input batch is `in x batch` floats, each sample's
// features contiguous. Per member, per layer (in -> out): W (out x in), b (out), and for hidden layers with
// LayerNorm a gain (out) and a bias (out).
//
// Every call works on a range of columns, and ranges of one trace may run concurrently (for the same member
// too): a column's forward does not depend on the range it is computed in, bit for bit (except on ranges of at
// most 8 columns, whose output layer takes plain loops, and with the portable table, whose products Eigen
// blocks by their size; the learner's ranges are fixed, so its results never depend on the threads). What a
// call needs only while it runs (the backward's gradients wrt each layer's output, infer()'s activations)
// lives in per-thread buffers, grown to the largest call and kept.
#ifndef AACHER_LEARNING_MLP_HPP
#define AACHER_LEARNING_MLP_HPP

#include <cstddef>
#include <cstdint>
#include <vector>

#include "aacher/learning/aligned.hpp"
#include "aacher/rng.hpp"

namespace aacher::learning {

namespace kernels {
struct Table;
struct Gemm;
struct Epi;
}  // namespace kernels

// How the products are computed: fp32, or bf16 operands with fp32 accumulation (parameters, gradients and
// LayerNorm stay fp32).
enum class Matmul : uint8_t { fp32, bf16 };

struct MlpShape {
  uint32_t in = 0;
  uint32_t out = 0;
  std::vector<uint32_t> hidden;  // widths of the hidden layers
  bool layernorm = false;
};

// One backward call: columns col0..col0+ncols of the last forward on x, with dout (out x ncols) the loss
// gradient wrt their outputs.
struct Backward {
  uint32_t col0 = 0, ncols = 0;
  const float *dout = nullptr;
  float *grad = nullptr;               // member_size() floats, overwritten; null: no parameter gradient
  uint32_t grad_cols = UINT32_MAX;     // only the first grad_cols columns contribute to grad
  float *dx = nullptr;                 // dx_rows x ncols: gradient wrt input rows dx_row0.. (null: none)
  uint32_t dx_row0 = 0, dx_rows = UINT32_MAX;  // default: every input row
};

class EnsembleMlp {
 public:
  // Activations of every member for up to `capacity` samples.
  struct Trace {
    uint32_t capacity = 0;
    AlignedFloats data;
  };

  // table: the kernels to use (null: the best for this CPU, or AACHER_ISA's). Matmul::bf16 throws
  // std::runtime_error where the CPU cannot do it (kernels::select_bf16).
  EnsembleMlp(uint32_t members, MlpShape shape, const kernels::Table *table = nullptr, Matmul matmul = Matmul::fp32);

  uint32_t members() const { return members_; }
  const MlpShape &shape() const { return shape_; }
  size_t member_size() const { return member_size_; }  // parameters of one member
  size_t size() const { return member_size_ * members_; }

  // Xavier (Glorot) uniform weights, zero biases, LayerNorm gain 1 and bias 0, for every member.
  void init(float *params, Rng &rng) const;

  Trace make_trace(uint32_t capacity) const;

  // Member m on columns col0..col0+ncols of x (in x capacity).
  void forward(uint32_t m, const float *params, const float *x, uint32_t col0, uint32_t ncols, Trace &trace) const;
  void forward(uint32_t m, const float *params, const float *x, uint32_t batch, Trace &trace) const {
    forward(m, params, x, 0, batch, trace);
  }
  // Member m's outputs alone for columns col0..col0+ncols of x, into out (column c at out + c * shape().out),
  // keeping no activations: the same bits as forward() on those columns, then output().
  void infer(uint32_t m, const float *params, const float *x, uint32_t col0, uint32_t ncols, float *out) const;

  // Member m's outputs of the last forward: out x capacity (column c at c * out).
  float *output(uint32_t m, Trace &trace) const;
  const float *output(uint32_t m, const Trace &trace) const;

  void backward(uint32_t m, const float *params, const float *x, Trace &trace, const Backward &b) const;

 private:
  struct Layer {
    uint32_t in, out;
    bool hidden, layernorm;
    size_t w, b, gain, bias;  // offsets in a member's parameters (gain/bias only with LayerNorm)
    size_t act, xhat, rstd;   // offsets in a member's trace block, in floats per capacity column
  };
  size_t trace_member_floats(uint32_t capacity) const { return per_col_ * capacity; }
  float *trace_base(uint32_t m, Trace &t) const { return t.data.data() + m * trace_member_floats(t.capacity); }

  uint32_t members_;
  MlpShape shape_;
  void (*gemm_)(const kernels::Gemm &, const kernels::Epi &);
  std::vector<Layer> layers_;
  size_t member_size_ = 0;
  uint32_t max_width_ = 0;
  size_t per_col_ = 0;  // trace block, in floats per capacity column
};

}  // namespace aacher::learning

#endif
