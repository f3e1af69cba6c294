#include "kernels/stereo/image_batch.h"

#include <string>

namespace pomona {

Status CheckImageBuffers(const char* op, const ImageBatch& batch, std::initializer_list<const Buffer*> buffers) {
  const uint64_t bytes = batch.plane() * batch.count * 4;
  bool ok = bytes > 0;
  for (const Buffer* b : buffers) ok = ok && b->bytes() >= bytes;
  if (ok) return {};
  return Fail(std::string(op) + ": buffers smaller than " + std::to_string(batch.count) + " images of " +
              std::to_string(batch.w) + "x" + std::to_string(batch.h));
}

}  // namespace pomona
