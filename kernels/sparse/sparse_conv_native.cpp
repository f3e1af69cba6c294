// SparseConv on the native CPU backend: per block of output rows and per kernel offset, the
// present neighbours' input rows times W_k added to their output rows (gather -> GEMM ->
// scatter-add, as MinkowskiEngine and spconv). The register tiles (bf16 where Context::bf16():
// AMX, else AVX512-BF16; fp32 on AVX-512) read the neighbours' rows in place (bf16: the layer's
// input rows rounded once) and add into the outputs; without them the rows are gathered into a
// dense matrix for OpenBLAS (or Eigen).
#include <Eigen/Core>

#include "kernels/cpu/bf16_gemm.h"
#include "kernels/cpu/fp32_gemm.h"
#include "kernels/cpu/present_neighbours.h"
#include "kernels/cpu/sgemm.h"

#include "kernels/sparse/sparse_conv.h"
#include "runtime/thread_pool.h"

namespace pomona {

// The packing is 32 deep in the input channels (one AMX tile): below 32 most of each block would
// be zero padding, and fp32 is as fast there (BM_sparse_conv/native layers 0-1 against native_fp32).
void SparseConv::PackTiles(const std::vector<float>& W) {
  w_bf16_.reset();
  w_fp32_.reset();
  if (ctx_->bf16() && cin_ >= 32) {
    auto packed = std::make_shared<std::vector<Bf16Weights>>();
    for (uint32_t k = 0; k < kv_; ++k) packed->push_back(Bf16Weights::Pack(W.data() + uint64_t{k} * cin_ * cout_, cin_, cout_));
    w_bf16_ = std::move(packed);
  } else if (Fp32TilesWanted()) {
    auto packed = std::make_shared<std::vector<Fp32Weights>>();
    for (uint32_t k = 0; k < kv_; ++k) packed->push_back(Fp32Weights::Pack(W.data() + uint64_t{k} * cin_ * cout_, cin_, cout_));
    w_fp32_ = std::move(packed);
  }
}

void SparseConv::RecordNative(Stream& s, const Buffer& x, const Buffer& nbr, const Buffer& counts, uint32_t out_slot,
                              uint64_t max_out, Buffer& out) const {
  const float* X = HostPtr<const float>(x);
  const uint32_t* Nb = HostPtr<const uint32_t>(nbr);
  const uint32_t* C = HostPtr<const uint32_t>(counts);
  const float* W = HostPtr<const float>(*w_);
  const float* B = HostPtr<const float>(*b_);
  float* O = HostPtr<float>(out);
  const uint32_t cin = cin_, cout = cout_, kv = kv_;
  const bool relu = relu_;
  const std::shared_ptr<const std::vector<Bf16Weights>> w16 = w_bf16_;
  const std::shared_ptr<const std::vector<Fp32Weights>> w32 = w_fp32_;
  const Bf16Isa isa = BestBf16Isa();
  ThreadPool& pool = ctx_->pool();
  s.Host([=, &pool] {
    using Mat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    const uint64_t n = std::min<uint64_t>(C[out_slot], max_out);
    const Eigen::Map<const Eigen::RowVectorXf> bias(B, cout);
    // bf16: the input rows rounded once (an input row is a neighbour at up to kv offsets), on
    // every thread, into this stream thread's buffer.
    thread_local std::vector<uint16_t> x16;
    const uint32_t kp = Bf16RowLength(cin);
    if (w16) {
      const uint32_t rows_in = cpu::RowsReferenced(Nb, n * kv);
      if (x16.size() < uint64_t{rows_in} * kp) x16.resize(uint64_t{rows_in} * kp);
      uint16_t* xb = x16.data();
      pool.ParallelFor(rows_in, 256, [&](uint64_t r0, uint64_t r1) { ToBf16Rows(X + r0 * cin, r1 - r0, cin, xb + r0 * kp); });
    }
    const uint16_t* xb = x16.data();
    // The pool hands out ranges of at least 128 rows (a few per thread); each goes 128 output
    // rows at a time through every offset, so that the block's sums stay in L1/L2 across the
    // offsets (a whole range's, megabytes at a wide layer, came back from memory each offset).
    constexpr uint64_t kBlock = 128;
    auto block = [&](uint64_t o0, uint64_t o1) {
      const auto rows = static_cast<Eigen::Index>(o1 - o0);
      Eigen::Map<Mat> Y(O + o0 * cout, rows, cout);
      for (Eigen::Index r = 0; r < rows; ++r) Y.row(r) = bias;
      const bool tiles = w16 || w32;
      Mat G(tiles ? 0 : rows, cin), P(tiles ? 0 : rows, cout);
      thread_local std::vector<uint32_t> src, dst;
      thread_local std::vector<const float*> rows32;
      thread_local std::vector<const uint16_t*> rows16;
      src.resize(size_t(rows) + 16);
      dst.resize(size_t(rows) + 16);
      rows32.resize(size_t(rows));
      rows16.resize(size_t(rows));
      for (uint32_t k = 0; k < kv; ++k) {
        const uint32_t m = cpu::PresentNeighbours(Nb, kv, k, o0, o1, src.data(), dst.data());
        if (m == 0) continue;
        if (w16) {
          for (uint32_t i = 0; i < m; ++i) rows16[i] = xb + uint64_t{src[i]} * kp;
          GemmBf16RowsScatterAdd(isa, rows16.data(), dst.data(), m, (*w16)[k], O + o0 * cout, cout);
        } else if (w32) {
          for (uint32_t i = 0; i < m; ++i) rows32[i] = X + uint64_t{src[i]} * cin;
          GemmFp32ScatterAdd(rows32.data(), dst.data(), m, (*w32)[k], O + o0 * cout, cout);
        } else {
          for (uint32_t r = 0; r < m; ++r) G.row(r) = Eigen::Map<const Eigen::RowVectorXf>(X + uint64_t{src[r]} * cin, cin);
          Sgemm(false, m, cout, cin, G.data(), cin, W + uint64_t{k} * cin * cout, cout, 0.f, P.data(), cout);
          for (uint32_t r = 0; r < m; ++r) Y.row(dst[r]) += P.row(r);
        }
      }
      if (relu) Y = Y.cwiseMax(0.f);
    };
    pool.ParallelFor(n, kBlock, [&](uint64_t t0, uint64_t t1) {
      for (uint64_t o0 = t0; o0 < t1; o0 += kBlock) block(o0, std::min(t1, o0 + kBlock));
    });
  }, label_.c_str());
}

}  // namespace pomona
