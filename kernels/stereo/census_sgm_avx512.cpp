// census_sgm's rows on AVX-512BW: 32 disparities a vector (census_sgm_rows.h). Chosen at run
// time by CensusSgm::Compute where the CPU has AVX-512BW.
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

#include "kernels/stereo/census_sgm.h"

#if defined(__x86_64__) && defined(__GNUC__) && defined(__AVX2__)
#include <immintrin.h>
#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx512f,avx512bw"))), apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx512f,avx512bw")
#endif
#define POMONA_SGM_NS sgm_avx512
#define POMONA_SGM_LANES 32
#include "kernels/stereo/census_sgm_rows.h"

namespace pomona::sgm_avx512 {
void Compute(const uint8_t* left, const uint8_t* right, float* out_left, float* out_right, const SgmProblem& pr,
             const SgmParams& params) {
  ComputeRows(left, right, out_left, out_right, pr, params);
}
}  // namespace pomona::sgm_avx512
#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif

namespace pomona::sgm_avx512 {
bool Compiled() { return true; }  // outside the target: called before the CPU is known to have it
}  // namespace pomona::sgm_avx512

#else

namespace pomona::sgm_avx512 {
bool Compiled() { return false; }
void Compute(const uint8_t*, const uint8_t*, float*, float*, const SgmProblem&, const SgmParams&) {}
}  // namespace pomona::sgm_avx512

#endif
