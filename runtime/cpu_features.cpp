#include "runtime/cpu_features.h"

#if defined(__x86_64__) && defined(__GNUC__)
#include <cpuid.h>
#include <sys/syscall.h>
#include <unistd.h>
#endif

namespace pomona {
namespace {

bool ProbeAmxBf16() {
#if defined(__x86_64__) && defined(__GNUC__)
  unsigned a, b, c, d;
  if (!__get_cpuid_count(7, 0, &a, &b, &c, &d)) return false;
  const bool amx_bf16 = (d >> 22) & 1u, amx_tile = (d >> 24) & 1u, avx512f = (b >> 16) & 1u;
  if (!(amx_bf16 && amx_tile && avx512f)) return false;
  if (!__get_cpuid_count(7, 1, &a, &b, &c, &d) || !((a >> 5) & 1u)) return false;  // AVX512_BF16
  constexpr long kReqXcompPerm = 0x1023, kXtileData = 18;  // asm/prctl.h
  return syscall(SYS_arch_prctl, kReqXcompPerm, kXtileData) == 0;
#else
  return false;
#endif
}

}  // namespace

bool AmxBf16Available() {
  static const bool available = ProbeAmxBf16();
  return available;
}

}  // namespace pomona
