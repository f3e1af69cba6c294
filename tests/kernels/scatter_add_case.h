// One case of the register-tile GEMMs' contract, C[dst[i], :] += rows[i] . B (kernels/cpu/
// bf16_gemm.h, fp32_gemm.h): fresh random A, B and C, A's rows gathered out of order, the dst rows
// distinct and shuffled among more rows than m (rows no product lands on must stay as they were),
// and the expected C from the product summed in double, on A and B rounded to bf16 when asked.
#pragma once
#include <algorithm>
#include <numeric>
#include <random>
#include <vector>

#include "tests/harness.h"

namespace pomona::test {

struct ScatterAddCase {
  uint32_t m = 0, k = 0, n = 0;
  std::vector<float> x, w, c0, ref;  // A [m, k], B [k, n], C before, C expected
  std::vector<uint32_t> dst;
  std::vector<const float*> rows;

  static ScatterAddCase Make(uint32_t m, uint32_t k, uint32_t n, uint64_t seed, bool bf16_rounded) {
    ScatterAddCase c;
    c.m = m, c.k = k, c.n = n;
    const uint32_t out_rows = m + 11;
    c.x = Random(size_t{m} * k, seed);
    c.w = Random(size_t{k} * n, seed + 1);
    c.c0 = Random(size_t{out_rows} * n, seed + 2);
    c.dst.resize(out_rows);
    std::iota(c.dst.begin(), c.dst.end(), 0u);
    std::shuffle(c.dst.begin(), c.dst.end(), std::mt19937_64(seed + 3));
    c.dst.resize(m);
    c.rows.resize(m);
    for (uint32_t i = 0; i < m; ++i) c.rows[i] = c.x.data() + size_t{(i * 7) % m} * k;
    const std::vector<float> xr = bf16_rounded ? RoundToBf16(c.x) : c.x, wr = bf16_rounded ? RoundToBf16(c.w) : c.w;
    c.ref = c.c0;
    for (uint32_t i = 0; i < m; ++i)
      for (uint32_t j = 0; j < n; ++j) {
        double sum = 0;
        for (uint32_t t = 0; t < k; ++t) sum += double(xr[size_t{(i * 7) % m} * k + t]) * double(wr[size_t{t} * n + j]);
        c.ref[size_t{c.dst[i]} * n + j] += float(sum);
      }
    return c;
  }
};

}  // namespace pomona::test
