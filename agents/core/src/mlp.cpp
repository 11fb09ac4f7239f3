#include "aacher/learning/mlp.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "kernels/kernels.hpp"

namespace aacher::learning {

namespace {
// max_width x ncols matrices for one call on this thread (see the header).
float *thread_buffer(size_t floats) {
  thread_local AlignedFloats buffer;
  if (buffer.size() < floats) buffer.resize(floats);
  return buffer.data();
}

// A LayerNorm layer's output, max(xhat * gain + beta, 0), rebuilt from its xhat (rows x ncols) exactly as the
// forward's epilogue computed it (one fma, then the max that keeps +0).
void relu_of_layernorm(const float *xhat, const float *gain, const float *beta, uint32_t rows, uint32_t ncols,
                       float *act) {
  for (size_t c = 0; c < ncols; ++c)
    for (size_t i = 0; i < rows; ++i) {
      const float v = std::fma(xhat[c * rows + i], gain[i], beta[i]);
      act[c * rows + i] = v > 0.0f ? v : 0.0f;
    }
}
}  // namespace

using kernels::Epi;
using kernels::Epilogue;
using kernels::Gemm;
using kernels::Init;

EnsembleMlp::EnsembleMlp(uint32_t members, MlpShape shape, const kernels::Table *table, Matmul matmul)
    : members_(members),
      shape_(std::move(shape)),
      gemm_(matmul == Matmul::bf16 ? kernels::select_bf16() : (table ? table : &kernels::select())->gemm) {
  if (members_ == 0 || shape_.in == 0 || shape_.out == 0)
    throw std::invalid_argument("EnsembleMlp: members, input and output sizes must be positive");
  // Trace block per capacity column, what a backward reads: per hidden layer its output (act), or with
  // LayerNorm xhat and rstd only (the output is rebuilt from xhat where needed); the output layer's act.
  size_t p = 0, t = 0;
  uint32_t in = shape_.in;
  max_width_ = std::max(shape_.in, shape_.out);
  for (size_t l = 0; l <= shape_.hidden.size(); ++l) {
    const bool hidden = l < shape_.hidden.size();
    const uint32_t out = hidden ? shape_.hidden[l] : shape_.out;
    if (out == 0) throw std::invalid_argument("EnsembleMlp: hidden widths must be positive");
    Layer layer{in, out, hidden, hidden && shape_.layernorm, 0, 0, 0, 0, 0, 0, 0};
    layer.w = p;
    p += size_t(out) * in;
    layer.b = p;
    p += out;
    if (layer.layernorm) {
      layer.gain = p;
      p += out;
      layer.bias = p;
      p += out;
      layer.xhat = t;
      t += out;
      layer.rstd = t;
      t += 1;
    } else {
      layer.act = t;
      t += out;
    }
    layers_.push_back(layer);
    max_width_ = std::max(max_width_, out);
    in = out;
  }
  member_size_ = p;
  per_col_ = t;
}

EnsembleMlp::Trace EnsembleMlp::make_trace(uint32_t capacity) const {
  Trace t;
  // A capacity that is a multiple of 16 puts every sub-block on a 64-byte boundary, whatever the request.
  t.capacity = (capacity + 15u) / 16u * 16u;
  t.data.assign(trace_member_floats(t.capacity) * members_, 0.0f);
  return t;
}

void EnsembleMlp::init(float *params, Rng &rng) const {
  for (uint32_t m = 0; m < members_; ++m) {
    float *p = params + m * member_size_;
    for (const Layer &layer : layers_) {
      const float limit = std::sqrt(6.0f / float(layer.in + layer.out));
      for (size_t k = 0; k < size_t(layer.in) * layer.out; ++k) p[layer.w + k] = rng.uniform(-limit, limit);
      std::fill(p + layer.b, p + layer.b + layer.out, 0.0f);
      if (layer.layernorm) {
        std::fill(p + layer.gain, p + layer.gain + layer.out, 1.0f);
        std::fill(p + layer.bias, p + layer.bias + layer.out, 0.0f);
      }
    }
  }
}

float *EnsembleMlp::output(uint32_t m, Trace &trace) const {
  return trace_base(m, trace) + layers_.back().act * trace.capacity;
}

const float *EnsembleMlp::output(uint32_t m, const Trace &trace) const {
  return trace.data.data() + m * trace_member_floats(trace.capacity) + layers_.back().act * trace.capacity;
}

namespace {
// One layer's product and epilogue on ncols columns: out (layer.out x ncols) = W in + b, then LayerNorm (keeping
// xhat and rstd where they are given) and ReLU on hidden layers.
template <class Layer>
void layer_forward(void (*gemm)(const Gemm &, const Epi &), const Layer &layer, const float *p, const float *in,
                   uint32_t ncols, float *out, float *xhat, float *rstd) {
  Gemm g;
  g.m = layer.out;
  g.n = ncols;
  g.k = layer.in;
  g.a = p + layer.w;
  g.lda = layer.out;
  g.b = in;
  g.ldb = layer.in;
  g.c = out;
  g.ldc = layer.out;
  g.init = Init::bias;
  g.bias = p + layer.b;
  Epi e;
  if (layer.layernorm) {
    e.kind = Epilogue::layernorm_relu;
    e.gain = p + layer.gain;
    e.beta = p + layer.bias;
    e.xhat = xhat;
    e.rstd = rstd;
  } else if (layer.hidden) {
    e.kind = Epilogue::relu;
  }
  gemm(g, e);
}
}  // namespace

void EnsembleMlp::forward(uint32_t m, const float *params, const float *x, uint32_t col0, uint32_t ncols,
                          Trace &trace) const {
  if (col0 + ncols > trace.capacity) throw std::invalid_argument("EnsembleMlp::forward: columns exceed the trace capacity");
  const float *p = params + m * member_size_;
  float *base = trace_base(m, trace);
  const size_t cap = trace.capacity;
  // LayerNorm layers' outputs only feed the next layer: alternately in two matrices of this thread.
  float *buffer = thread_buffer(2 * size_t(max_width_) * ncols);
  const float *in = x + size_t(col0) * shape_.in;
  for (size_t l = 0; l < layers_.size(); ++l) {
    const Layer &layer = layers_[l];
    float *act = base + layer.act * cap + size_t(col0) * layer.out;
    float *xhat = nullptr, *rstd = nullptr;
    if (layer.layernorm) {
      act = buffer + (l % 2) * size_t(max_width_) * ncols;
      xhat = base + layer.xhat * cap + size_t(col0) * layer.out;
      rstd = base + layer.rstd * cap + col0;
    }
    layer_forward(gemm_, layer, p, in, ncols, act, xhat, rstd);
    in = act;
  }
}

void EnsembleMlp::infer(uint32_t m, const float *params, const float *x, uint32_t col0, uint32_t ncols, float *out) const {
  const float *p = params + m * member_size_;
  float *buffer = thread_buffer(2 * size_t(max_width_) * ncols);
  float *acts[2] = {buffer, buffer + size_t(max_width_) * ncols};
  const float *in = x + size_t(col0) * shape_.in;
  for (size_t l = 0; l < layers_.size(); ++l) {
    float *dst = l + 1 == layers_.size() ? out + size_t(col0) * shape_.out : acts[l % 2];
    layer_forward(gemm_, layers_[l], p, in, ncols, dst, nullptr, nullptr);
    in = dst;
  }
}

void EnsembleMlp::backward(uint32_t m, const float *params, const float *x, Trace &trace, const Backward &b) const {
  if (b.col0 + b.ncols > trace.capacity) throw std::invalid_argument("EnsembleMlp::backward: columns out of range");
  const uint32_t gc = b.grad ? std::min(b.grad_cols, b.ncols) : 0;  // columns that contribute to grad
  const uint32_t dx_rows = std::min(b.dx_rows, shape_.in - std::min(b.dx_row0, shape_.in));
  const float *p = params + m * member_size_;
  float *g = b.grad;
  float *base = trace_base(m, trace);
  const size_t cap = trace.capacity, c0 = b.col0;
  // The gradients wrt each layer's output, alternately in two matrices of this thread, and a third for a
  // LayerNorm layer's output where a weight gradient needs it.
  const size_t block = size_t(max_width_) * b.ncols;
  float *const buffer = thread_buffer(3 * block);
  float *scratch[2] = {buffer, buffer + block}, *const rebuilt = buffer + 2 * block;
  int next = 0;
  const float *dz = b.dout;  // gradient wrt the current layer's pre-activation (out x ncols)
  if (g) {
    const Layer &top = layers_.back();
    for (uint32_t i = 0; i < top.out; ++i) {
      float s = 0.0f;
      for (uint32_t j = 0; j < gc; ++j) s += dz[i + size_t(j) * top.out];
      g[top.b + i] = s;
    }
  }
  for (size_t l = layers_.size(); l-- > 0;) {
    const Layer &layer = layers_[l];
    // The layer's input, for the weight gradient and the ReLU mask of a layer below without LayerNorm (with
    // it, the mask comes from xhat and only a weight gradient needs the output rebuilt).
    const float *in = nullptr;
    if (l == 0) {
      in = x + c0 * layer.in;
    } else if (const Layer &below = layers_[l - 1]; !below.layernorm) {
      in = base + below.act * cap + c0 * layer.in;
    } else if (g) {
      relu_of_layernorm(base + below.xhat * cap + c0 * below.out, p + below.gain, p + below.bias, below.out, b.ncols,
                        rebuilt);
      in = rebuilt;
    }
    if (g) {  // dW = dZ X^T over the gradient columns
      Gemm dw;
      dw.tb = true;
      dw.m = layer.out;
      dw.n = layer.in;
      dw.k = gc;
      dw.a = dz;
      dw.lda = layer.out;
      dw.b = in;
      dw.ldb = layer.in;
      dw.c = g + layer.w;
      dw.ldc = layer.out;
      gemm_(dw, Epi{});
    }
    Gemm dx;  // W^T dZ: the gradient wrt this layer's input
    dx.ta = true;
    dx.n = b.ncols;
    dx.k = layer.out;
    dx.lda = layer.out;
    dx.b = dz;
    dx.ldb = layer.out;
    if (l > 0) {
      // Through the layer below's ReLU and LayerNorm in the product's epilogue, which also adds that layer's
      // bias (and gain/bias) gradients over the gradient columns.
      const Layer &below = layers_[l - 1];
      float *dst = scratch[next];
      dx.m = layer.in;
      dx.a = p + layer.w;
      dx.c = dst;
      dx.ldc = layer.in;
      Epi e;
      if (below.layernorm) {
        e.kind = Epilogue::layernorm_relu_backward;
        e.gain = p + below.gain;
        e.beta = p + below.bias;
        e.xhat = base + below.xhat * cap + c0 * below.out;
        e.rstd = base + below.rstd * cap + c0;
      } else {
        e.kind = Epilogue::relu_backward;
        e.act = in;
      }
      if (g) {
        e.grad_cols = gc;
        e.d_bias = g + below.b;
        std::fill(e.d_bias, e.d_bias + below.out, 0.0f);
        if (below.layernorm) {
          e.d_gain = g + below.gain;
          e.d_beta = g + below.bias;
          std::fill(e.d_gain, e.d_gain + below.out, 0.0f);
          std::fill(e.d_beta, e.d_beta + below.out, 0.0f);
        }
      }
      gemm_(dx, e);
      dz = dst;
      next ^= 1;
    } else if (b.dx && dx_rows > 0) {
      dx.m = dx_rows;  // rows dx_row0.. of W^T are columns dx_row0.. of W
      dx.a = p + layer.w + size_t(b.dx_row0) * layer.out;
      dx.c = b.dx;
      dx.ldc = dx_rows;
      gemm_(dx, Epi{});
    }
  }
}

}  // namespace aacher::learning
