#include "common/open_streams.h"

namespace rackscan {

OpenStreams::Registration::Registration(OpenStreams* streams, grpc::ServerContext* context)
    : streams_(streams), context_(context) {
  std::lock_guard<std::mutex> lock(streams_->mutex_);
  accepted_ = !streams_->closed_;
  if (accepted_) streams_->contexts_.insert(context_);
}

OpenStreams::Registration::~Registration() {
  std::lock_guard<std::mutex> lock(streams_->mutex_);
  streams_->contexts_.erase(context_);
}

void OpenStreams::CancelAll() {
  std::lock_guard<std::mutex> lock(mutex_);
  closed_ = true;
  for (grpc::ServerContext* context : contexts_) context->TryCancel();
}

}  // namespace rackscan
