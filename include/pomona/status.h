// Status, Result<T> (a value or an Error) and ErrorCode: how every Pomona call reports a failure,
// as a one-line message naming the file and the problem and a typed code (Status::code()):
// ErrorCode::kFailed (bad input, a failed run), kNoDevice (no usable Vulkan device),
// kUnsupported (the device lacks a capability).
#pragma once
#include "runtime/result.h"
