// UploadBatch: while one is open, a context's staged uploads and fills (Buffer::Upload and
// Fill, Tensor::FromHost) are recorded into one stream instead of each making a submission
// and a host wait, so that a model's weights load with one of each. On memory the host maps
// (the native backend; Vulkan devices that are not staged) nothing changes.
//
//   UploadBatch batch(ctx);
//   ... create buffers and upload weights ...
//   POMONA_TRY(batch.Finish());
//
// A download, or the release of a staged buffer, while the batch is open first runs what it
// recorded, so nothing reads stale data or copies into freed memory. A batch opened while
// another is open on the same context is part of the outer one.
#pragma once
#include <memory>

#include "runtime/context.h"
#include "runtime/stream.h"

namespace pomona {

class UploadBatch {
 public:
  explicit UploadBatch(std::shared_ptr<Context> ctx);
  ~UploadBatch();  // closes the batch, running what it recorded (call Finish for the status)
  UploadBatch(const UploadBatch&) = delete;
  UploadBatch& operator=(const UploadBatch&) = delete;
  // Runs what was recorded and closes the batch.
  Status Finish();

 private:
  std::shared_ptr<Context> ctx_;
  std::unique_ptr<Stream> stream_;  // null for a nested batch, or where nothing is staged
  Status opened_;
};

}  // namespace pomona
