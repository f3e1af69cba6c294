#include "runtime/upload_batch.h"

namespace pomona {

UploadBatch::UploadBatch(std::shared_ptr<Context> ctx) : ctx_(std::move(ctx)) {
  if (!ctx_->staged() || ctx_->upload_batch_) return;
  auto s = Stream::Create(ctx_);
  if (!s.ok()) {
    opened_ = Fail(s.error());
    return;
  }
  stream_ = std::move(s).value();
  ctx_->upload_batch_ = stream_.get();
}

UploadBatch::~UploadBatch() { (void)Finish(); }

Status UploadBatch::Finish() {
  if (!stream_) return opened_;
  ctx_->upload_batch_ = nullptr;
  const Status ran = stream_->Run();
  stream_.reset();
  return ran;
}

Status Context::FlushUploads() {
  Stream* batch = upload_batch_;
  if (!batch) return {};
  upload_batch_ = nullptr;  // what the run releases must not flush again
  Status st = batch->Run();
  if (st.ok()) st = batch->Reset();
  upload_batch_ = batch;
  return st;
}

}  // namespace pomona
