// What the host CPU offers the native backend beyond the build's baseline ISA; probed once.
#pragma once

namespace pomona {

// AMX-BF16 tiles and AVX512-BF16 (Intel Sapphire Rapids and later), with the tile state granted
// to this process by the kernel (Linux >= 5.16). False on other CPUs and architectures.
bool AmxBf16Available();

}  // namespace pomona
