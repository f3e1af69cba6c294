// census_sgm on the native backend: the rows of census_sgm_rows.h on the build's vectors
// (AVX2 on x86-64-v3), or on AVX-512BW where the CPU has it (census_sgm_avx512.cpp).
#include "kernels/stereo/census_sgm.h"

#include "runtime/cpu_features.h"

#define POMONA_SGM_NS sgm_baseline
#define POMONA_SGM_LANES 16
#include "kernels/stereo/census_sgm_rows.h"

namespace pomona {

namespace sgm_avx512 {
// Defined where the compiler can target AVX-512 (census_sgm_avx512.cpp); false otherwise.
bool Compiled();
void Compute(const uint8_t* left, const uint8_t* right, float* out_left, float* out_right, const SgmProblem& pr,
             const SgmParams& params);
}  // namespace sgm_avx512

bool SgmIsaAvailable(SgmIsa isa) {
  return isa == SgmIsa::kBaseline || (sgm_avx512::Compiled() && Avx512BwAvailable());
}

Status CensusSgm::Compute(const uint8_t* left, const uint8_t* right, float* out_left, float* out_right,
                          const SgmProblem& pr, const SgmParams& params, SgmIsa isa) {
  POMONA_TRY(Check(pr, params));
  if (!SgmIsaAvailable(isa)) return Fail(std::string("census_sgm: this CPU has no ") + ToString(isa) + " path");
  if (isa == SgmIsa::kAvx512)
    sgm_avx512::Compute(left, right, out_left, out_right, pr, params);
  else
    sgm_baseline::ComputeRows(left, right, out_left, out_right, pr, params);
  return {};
}

Status CensusSgm::Compute(const uint8_t* left, const uint8_t* right, float* out_left, float* out_right,
                          const SgmProblem& pr, const SgmParams& params) {
  // The build's vectors: on AMD Zen 4, which runs a 512-bit operation as two 256-bit halves, the
  // AVX-512BW rows are slower than the AVX2 ones (BM_census_sgm); the wider path stays a choice.
  return Compute(left, right, out_left, out_right, pr, params, SgmIsa::kBaseline);
}

}  // namespace pomona
