#ifndef RACKSCAN_COMMON_CLIENT_CHANNEL_H_
#define RACKSCAN_COMMON_CLIENT_CHANNEL_H_

// The one way rackscan's services and clients open a channel to another rackscan service.
//
// Every channel takes answers of any size: the serving side's `max_message_bytes` (ServerBootstrap) is the one
// limit on a message. With gRPC's client default of 4 MiB, a frame sensing had accepted never reached its
// subscribers, and a session's export or discrepancies failed in rackscan-wms once over 4 MiB (found in review,
// 2026-12-25).

#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

namespace rackscan {

struct ClientChannelOptions {
  // Pings every 10 s, even without calls, and fails the calls of a peer that does not answer within 5 s: for
  // long streams, whose blocked Read() or Write() would otherwise wait for a stalled peer forever. The servers
  // take pings as often as every 5 s (ServerBootstrap).
  bool keepalive = false;
  // Reconnects at least every second (gRPC's own backoff grows to 120 s): for calls that must reach a service
  // soon after it comes back, such as a spoken STOP.
  bool fast_reconnect = false;
};

std::shared_ptr<grpc::Channel> CreateClientChannel(const std::string& address,
                                                   const ClientChannelOptions& options = {});

}  // namespace rackscan

#endif  // RACKSCAN_COMMON_CLIENT_CHANNEL_H_
