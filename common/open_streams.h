#ifndef RACKSCAN_COMMON_OPEN_STREAMS_H_
#define RACKSCAN_COMMON_OPEN_STREAMS_H_

// The server contexts of a service's open streaming calls, so that its shutdown can end the ones blocked in
// Read() waiting for their client: the synchronous gRPC server has no other way to wake them, and the server's
// own Shutdown() would wait out its whole grace period for them. Thread-safe.

#include <mutex>
#include <set>

#include <grpcpp/server_context.h>

namespace rackscan {

class OpenStreams {
 public:
  // Holds one call's place from construction to destruction (the call handler's scope). `accepted()` is false
  // when CancelAll() came first: the handler should end at once.
  class Registration {
   public:
    Registration(OpenStreams* streams, grpc::ServerContext* context);
    ~Registration();
    Registration(const Registration&) = delete;
    Registration& operator=(const Registration&) = delete;
    bool accepted() const { return accepted_; }

   private:
    OpenStreams* streams_;
    grpc::ServerContext* context_;
    bool accepted_;
  };

  // Cancels every open call (its client sees CANCELLED) and refuses the ones registered after it.
  void CancelAll();

 private:
  std::mutex mutex_;
  bool closed_ = false;                      // guarded by mutex_
  std::set<grpc::ServerContext*> contexts_;  // guarded by mutex_
};

}  // namespace rackscan

#endif  // RACKSCAN_COMMON_OPEN_STREAMS_H_
