// An ensemble of identical MLPs (Linear -> [LayerNorm] -> ReLU hidden layers, a linear output layer) whose
// parameters lie member after member in one flat float array, so that optimisers, Polyak averaging, MPI
// all-reduce and checkpoints see one buffer. Forward and backward are written out per layer (no autodiff):
// activations are kept in a Trace sized once for a maximum batch, so no call allocates.
//
// Matrices are column-major with one sample per column: an input batch is `in x batch` floats, i.e. each
// sample's features are contiguous.
//
// Per member, per layer l (in_l -> out_l): W (out_l x in_l), b (out_l), and for hidden layers with
// LayerNorm: gain (out_l), bias (out_l).
#ifndef AACHER_LEARNING_MLP_HPP
#define AACHER_LEARNING_MLP_HPP

#include <cstddef>
#include <cstdint>
#include <vector>

#include "aacher/learning/aligned.hpp"
#include "aacher/learning/rng.hpp"

namespace aacher::learning {

struct MlpShape {
  uint32_t in = 0;
  uint32_t out = 0;
  std::vector<uint32_t> hidden;  // widths of the hidden layers
  bool layernorm = false;
};

class EnsembleMlp {
 public:
  // Activations of every member for one batch (up to `capacity` samples).
  struct Trace {
    uint32_t capacity = 0;
    AlignedFloats data;
  };

  EnsembleMlp(uint32_t members, MlpShape shape);

  uint32_t members() const { return members_; }
  const MlpShape &shape() const { return shape_; }
  size_t member_size() const { return member_size_; }  // parameters of one member
  size_t size() const { return member_size_ * members_; }

  // Xavier (Glorot) uniform weights, zero biases, LayerNorm gain 1 and bias 0, for every member.
  void init(float *params, Rng &rng) const;

  Trace make_trace(uint32_t capacity) const;

  // Member m on x (in x batch, batch <= capacity). Members may run concurrently on the same trace.
  void forward(uint32_t m, const float *params, const float *x, uint32_t batch, Trace &trace) const;
  // Member m's output of the last forward: out x batch.
  float *output(uint32_t m, Trace &trace) const;
  const float *output(uint32_t m, const Trace &trace) const;

  // Back-propagates dout (out x ncols, the loss gradient wrt member m's outputs for samples col0..col0+ncols
  // of the last forward on x). grad (member m's member_size() floats, or null) receives the parameter
  // gradient, overwritten; dx (in x ncols, or null) receives the gradient wrt the input.
  void backward(uint32_t m, const float *params, const float *x, Trace &trace, uint32_t col0, uint32_t ncols,
                const float *dout, float *grad, float *dx) const;

 private:
  struct Layer {
    uint32_t in, out;
    size_t w, b, gain, bias;  // offsets in a member's parameters (gain/bias only with LayerNorm)
    size_t act, xhat, rstd;   // offsets in a member's trace block, per capacity column (see make_trace)
  };
  size_t trace_member_floats(uint32_t capacity) const;
  float *trace_base(uint32_t m, Trace &t) const { return t.data.data() + m * trace_member_floats(t.capacity); }

  uint32_t members_;
  MlpShape shape_;
  std::vector<Layer> layers_;
  size_t member_size_ = 0;
  uint32_t max_width_ = 0;
  size_t scratch_ = 0, rows_ = 0, per_col_ = 0;  // trace block offsets, in floats per capacity column
};

}  // namespace aacher::learning

#endif
