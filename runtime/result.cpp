#include "runtime/result.h"

namespace pomona {

const char* ToString(ErrorCode c) {
  switch (c) {
    case ErrorCode::kNoDevice: return "no device";
    case ErrorCode::kUnsupported: return "unsupported";
    case ErrorCode::kFailed: break;
  }
  return "failed";
}

}  // namespace pomona
