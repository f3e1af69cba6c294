// What the host CPU offers the native backend beyond the build's baseline ISA; probed once.
#pragma once

namespace pomona {

// The bf16 product paths of the native backend's GEMMs (kernels/cpu/bf16_gemm.h), fastest last.
enum class Bf16Isa {
  kNone,
  kAvx512,  // AVX512-BF16's VDPBF16PS on zmm registers (AMD Zen 4 and later, Intel Cooper Lake)
  kAmx,     // AMX-BF16 tiles (Intel Sapphire Rapids and later), with the tile state granted to
            // this process by the kernel (Linux >= 5.16)
};

// Whether this CPU (and OS) runs the path; kNone always does.
bool Bf16IsaAvailable(Bf16Isa isa);
// The fastest available path; kNone on CPUs without bf16 products and on other architectures.
Bf16Isa BestBf16Isa();
// "none", "avx512_bf16", "amx_bf16".
const char* ToString(Bf16Isa isa);

// AVX-512F and BW with the OS's zmm and opmask state (the 512-bit integer paths, e.g. census_sgm).
bool Avx512BwAvailable();

}  // namespace pomona
