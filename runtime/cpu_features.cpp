#include "runtime/cpu_features.h"

#if defined(__x86_64__) && defined(__GNUC__)
#include <cpuid.h>
#include <sys/syscall.h>
#include <unistd.h>
#endif

namespace pomona {
namespace {

struct Probe {
  bool avx512bw = false, avx512_bf16 = false, amx_bf16 = false;
};

Probe ProbeCpu() {
  Probe p;
#if defined(__x86_64__) && defined(__GNUC__)
  unsigned a, b, c, d;
  if (!__get_cpuid(1, &a, &b, &c, &d) || !((c >> 27) & 1u)) return p;  // OSXSAVE
  // The OS saves the opmask, ZMM0-15 upper halves and ZMM16-31 (XCR0 bits 5-7) and SSE/AVX state.
  unsigned xcr0_lo, xcr0_hi;
  __asm__("xgetbv" : "=a"(xcr0_lo), "=d"(xcr0_hi) : "c"(0));
  if ((xcr0_lo & 0xe6u) != 0xe6u) return p;
  if (!__get_cpuid_count(7, 0, &a, &b, &c, &d)) return p;
  const bool avx512f = (b >> 16) & 1u, avx512bw = (b >> 30) & 1u;
  const bool amx_bf16 = (d >> 22) & 1u, amx_tile = (d >> 24) & 1u;
  if (!(avx512f && avx512bw)) return p;
  p.avx512bw = true;
  if (!__get_cpuid_count(7, 1, &a, &b, &c, &d) || !((a >> 5) & 1u)) return p;  // AVX512_BF16
  p.avx512_bf16 = true;
  constexpr long kReqXcompPerm = 0x1023, kXtileData = 18;  // asm/prctl.h
  p.amx_bf16 = amx_bf16 && amx_tile && syscall(SYS_arch_prctl, kReqXcompPerm, kXtileData) == 0;
#endif
  return p;
}

const Probe& Cpu() {
  static const Probe probe = ProbeCpu();
  return probe;
}

}  // namespace

bool Bf16IsaAvailable(Bf16Isa isa) {
  switch (isa) {
    case Bf16Isa::kNone: return true;
    case Bf16Isa::kAvx512: return Cpu().avx512_bf16;
    case Bf16Isa::kAmx: return Cpu().amx_bf16;
  }
  return false;
}

bool Avx512BwAvailable() { return Cpu().avx512bw; }

Bf16Isa BestBf16Isa() {
  return Cpu().amx_bf16 ? Bf16Isa::kAmx : Cpu().avx512_bf16 ? Bf16Isa::kAvx512 : Bf16Isa::kNone;
}

const char* ToString(Bf16Isa isa) {
  switch (isa) {
    case Bf16Isa::kNone: return "none";
    case Bf16Isa::kAvx512: return "avx512_bf16";
    case Bf16Isa::kAmx: return "amx_bf16";
  }
  return "?";
}

}  // namespace pomona
