// Context: one device (a Vulkan device, or the native CPU backend) and what it can do
// (Capabilities), chosen by POMONA_DEVICE / ContextOptions; Context::ListDevices for what the
// machine has. Every op, the matcher and the tracker run on a Context.
#pragma once
#include "runtime/context.h"
