// The native sparse convolutions' per-offset neighbour lists, read from a kernel map
// nbr [*, kv] (kernels/sparse/kernel_map.h): AVX-512 gathers and compresses 16 output rows at a
// time where the CPU has them (a fruitlet shell's neighbours are absent about half the time, in
// no pattern a branch predictor learns), else a branch-free scalar loop.
#pragma once
#include <cstdint>

namespace pomona::cpu {

// The present neighbours at offset k of output rows [o0, o1): their input rows into src and
// their rows counted from o0 into dst, in row order; returns how many. (o1 - o0) * kv < 2^31;
// src and dst hold o1 - o0 + 16 entries (whole registers are stored).
uint32_t PresentNeighbours(const uint32_t* nbr, uint32_t kv, uint32_t k, uint64_t o0, uint64_t o1, uint32_t* src,
                           uint32_t* dst);

// The same without AVX-512 (what CPUs without it run; tests compare the two).
uint32_t PresentNeighboursPortable(const uint32_t* nbr, uint32_t kv, uint32_t k, uint64_t o0, uint64_t o1,
                                   uint32_t* src, uint32_t* dst);

// One past the largest input row of nbr[0 .. count) (absent entries ignored); 0 if none.
uint32_t RowsReferenced(const uint32_t* nbr, uint64_t count);

}  // namespace pomona::cpu
