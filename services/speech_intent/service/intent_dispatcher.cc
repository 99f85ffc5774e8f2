#include "services/speech_intent/service/intent_dispatcher.h"

#include <chrono>
#include <utility>

#include <grpcpp/grpcpp.h>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/client_channel.h"
#include "common/status_conversion.h"

namespace rackscan::speech {
namespace {

// ListSessions pages read while looking for the open session, and their size (the API's largest): a warehouse
// with up to a million sessions is searched to its end (sessions come oldest first, the open one is mostly the
// newest). The cap only stops a server whose page tokens never end.
constexpr int kMaxSessionPages = 1000;
constexpr int kSessionPageSize = 1000;


// "navigation at HOST:PORT is unreachable: ..." / "... did not answer within 2 s" / "... refused Move: ...".
DispatchResult CallFailed(const std::string& service, const std::string& address, const std::string& method,
                          const grpc::Status& status, double deadline_s) {
  DispatchResult result;
  if (status.error_code() == grpc::UNAVAILABLE) {
    result.outcome = absl::StrCat(service, " at ", address, " is unreachable: ", status.error_message());
  } else if (status.error_code() == grpc::DEADLINE_EXCEEDED) {
    result.outcome = absl::StrFormat("%s at %s did not answer %s within %g s", service, address, method, deadline_s);
  } else {
    result.outcome = absl::StrCat(service, " at ", address, " refused ", method, ": ", GrpcCodeName(status.error_code()),
                                  ": ", status.error_message());
  }
  return result;
}

DispatchResult NotConfigured(const std::string& service, const std::string& field, const Intent& intent) {
  return {false, absl::StrCat(IntentTypeName(intent.type), " not dispatched: no ", service, " address configured (",
                              field, ")")};
}

std::string Slot(const Intent& intent, absl::string_view name) {
  auto it = intent.slots.find(std::string(name));
  return it == intent.slots.end() ? std::string() : it->second;
}

std::string ModeName(v1::NavigationMode mode) { return v1::NavigationMode_Name(mode); }

}  // namespace

namespace {
// gRPC's default reconnect backoff grows to 120 s: a service that was down for a while was then called
// "unreachable" for up to about 40 s after it came back (found in review, with a spoken STOP).
std::shared_ptr<grpc::Channel> DispatchChannel(const std::string& address) {
  return CreateClientChannel(address, ClientChannelOptions{.fast_reconnect = true});
}
}  // namespace

IntentDispatcher::IntentDispatcher(DispatcherOptions options) : options_(std::move(options)) {
  if (!options_.navigation_address.empty()) {
    navigation_ = v1::NavigationService::NewStub(DispatchChannel(options_.navigation_address));
  }
  if (!options_.inventory_mapping_address.empty()) {
    inventory_ = v1::InventoryMappingService::NewStub(DispatchChannel(options_.inventory_mapping_address));
  }
}

namespace {
void SetDeadline(grpc::ClientContext* context, double deadline_s) {
  context->set_deadline(std::chrono::system_clock::now() +
                        std::chrono::microseconds(static_cast<int64_t>(deadline_s * 1e6)));
}
}  // namespace

DispatchResult IntentDispatcher::Dispatch(const Intent& intent, const std::string& vehicle_id) const {
  switch (intent.type) {
    case IntentType::kNone:
      return {false, "nothing understood, nothing dispatched"};
    case IntentType::kStartCount:
      if (inventory_ == nullptr) return NotConfigured("inventory mapping", "inventory_mapping_address", intent);
      return StartCount(intent, vehicle_id);
    case IntentType::kStopCount:
      if (inventory_ == nullptr) return NotConfigured("inventory mapping", "inventory_mapping_address", intent);
      return StopCount();
    case IntentType::kStatus:
      if (inventory_ == nullptr) return NotConfigured("inventory mapping", "inventory_mapping_address", intent);
      return Status();
    case IntentType::kExplore:
      if (navigation_ == nullptr) return NotConfigured("navigation", "navigation_address", intent);
      return SetMode(v1::NAVIGATION_MODE_EXPLORE, vehicle_id);
    case IntentType::kMove:
      if (navigation_ == nullptr) return NotConfigured("navigation", "navigation_address", intent);
      return Move(intent, vehicle_id);
    case IntentType::kStop:
      if (navigation_ == nullptr) return NotConfigured("navigation", "navigation_address", intent);
      return Stop(vehicle_id);
    case IntentType::kCancel:
      if (navigation_ == nullptr) return NotConfigured("navigation", "navigation_address", intent);
      return SetMode(v1::NAVIGATION_MODE_IDLE, vehicle_id);
  }
  return {false, "unknown intent, nothing dispatched"};
}

DispatchResult IntentDispatcher::StartCount(const Intent& intent, const std::string& vehicle_id) const {
  grpc::ClientContext context;
  SetDeadline(&context, options_.deadline_s);
  v1::StartSessionRequest request;
  request.set_parent(options_.warehouse);
  request.set_zone(Slot(intent, kSlotZone));
  if (!vehicle_id.empty()) request.add_vehicle_ids(vehicle_id);
  v1::StartSessionResponse response;
  const grpc::Status status = inventory_->StartSession(&context, request, &response);
  if (!status.ok()) {
    return CallFailed("inventory mapping", options_.inventory_mapping_address, "StartSession", status,
                      options_.deadline_s);
  }
  std::string text = absl::StrCat("started count session ", response.session().name());
  if (!request.zone().empty()) absl::StrAppend(&text, " in zone ", request.zone());
  if (!vehicle_id.empty()) absl::StrAppend(&text, " for ", vehicle_id);
  return {true, text};
}

bool IntentDispatcher::FindOpenSession(v1::Session* session, DispatchResult* failure) const {
  bool found = false;
  std::string token;
  for (int page = 0; page < kMaxSessionPages; ++page) {
    grpc::ClientContext context;
    SetDeadline(&context, options_.deadline_s);
    v1::ListSessionsRequest request;
    request.set_parent(options_.warehouse);
    request.set_page_size(kSessionPageSize);
    request.set_page_token(token);
    v1::ListSessionsResponse response;
    const grpc::Status status = inventory_->ListSessions(&context, request, &response);
    if (!status.ok()) {
      *failure = CallFailed("inventory mapping", options_.inventory_mapping_address, "ListSessions", status,
                            options_.deadline_s);
      return false;
    }
    for (const v1::Session& s : response.sessions()) {
      if (s.state() != v1::SESSION_STATE_OPEN) continue;
      const auto key = [](const v1::Session& x) { return std::make_pair(x.start_time().seconds(), x.start_time().nanos()); };
      if (!found || key(s) > key(*session)) *session = s;
      found = true;
    }
    token = response.next_page_token();
    if (token.empty()) break;
  }
  if (!found) *failure = {false, absl::StrCat("no open count session in ", options_.warehouse)};
  return found;
}

DispatchResult IntentDispatcher::StopCount() const {
  v1::Session session;
  DispatchResult failure;
  if (!FindOpenSession(&session, &failure)) return failure;
  grpc::ClientContext context;
  SetDeadline(&context, options_.deadline_s);
  v1::EndSessionRequest request;
  request.set_name(session.name());
  v1::EndSessionResponse response;
  const grpc::Status status = inventory_->EndSession(&context, request, &response);
  if (!status.ok()) {
    return CallFailed("inventory mapping", options_.inventory_mapping_address, "EndSession", status,
                      options_.deadline_s);
  }
  return {true, absl::StrCat("ended count session ", response.session().name(), ": ",
                             response.session().counted_items(), " boxes counted")};
}

DispatchResult IntentDispatcher::Status() const {
  v1::Session session;
  DispatchResult failure;
  if (!FindOpenSession(&session, &failure)) return failure;
  grpc::ClientContext context;
  SetDeadline(&context, options_.deadline_s);
  v1::CountItemsRequest request;
  request.set_session(session.name());
  request.set_group_by(v1::GROUP_BY_NONE);
  v1::CountItemsResponse response;
  const grpc::Status status = inventory_->CountItems(&context, request, &response);
  if (!status.ok()) {
    return CallFailed("inventory mapping", options_.inventory_mapping_address, "CountItems", status,
                      options_.deadline_s);
  }
  return {true, absl::StrCat(response.total(), " boxes counted in session ", session.name())};
}

DispatchResult IntentDispatcher::SetMode(v1::NavigationMode mode, const std::string& vehicle_id) const {
  if (vehicle_id.empty()) return {false, absl::StrCat("no vehicle_id given: cannot switch to ", ModeName(mode))};
  grpc::ClientContext context;
  SetDeadline(&context, options_.deadline_s);
  v1::SetModeRequest request;
  request.set_vehicle_id(vehicle_id);
  request.set_mode(mode);
  v1::SetModeResponse response;
  const grpc::Status status = navigation_->SetMode(&context, request, &response);
  if (!status.ok()) {
    return CallFailed("navigation", options_.navigation_address, "SetMode", status, options_.deadline_s);
  }
  return {true, absl::StrCat(vehicle_id, " switched to ", ModeName(response.mode()))};
}

DispatchResult IntentDispatcher::Move(const Intent& intent, const std::string& vehicle_id) const {
  if (vehicle_id.empty()) return {false, "no vehicle_id given: cannot move"};
  v1::MoveRequest request;
  request.set_vehicle_id(vehicle_id);
  const std::string direction = Slot(intent, kSlotDirection);
  if (direction == "forward") {
    request.set_direction(v1::MOVE_DIRECTION_FORWARD);
  } else if (direction == "backward") {
    request.set_direction(v1::MOVE_DIRECTION_BACKWARD);
  } else if (direction == "left") {
    request.set_direction(v1::MOVE_DIRECTION_LEFT);
  } else if (direction == "right") {
    request.set_direction(v1::MOVE_DIRECTION_RIGHT);
  } else {
    return {false, absl::StrCat("MOVE not dispatched: unknown direction \"", direction, "\"")};
  }
  std::string extent;
  const std::string metres = Slot(intent, kSlotMetres);
  if (!metres.empty()) {
    double value = 0.0;
    if (!absl::SimpleAtod(metres, &value)) return {false, absl::StrCat("MOVE not dispatched: bad metres \"", metres, "\"")};
    request.set_metres(value);
    extent = absl::StrFormat("%g m", value);
  } else {
    const std::string amount = Slot(intent, kSlotAmount);
    if (amount == "little") {
      request.set_amount(v1::MOVE_AMOUNT_LITTLE);
    } else if (amount == "lot") {
      request.set_amount(v1::MOVE_AMOUNT_LOT);
    } else {
      request.set_amount(v1::MOVE_AMOUNT_NORMAL);
    }
    extent = amount.empty() ? "normal" : amount;
  }
  grpc::ClientContext context;
  SetDeadline(&context, options_.deadline_s);
  v1::MoveResponse response;
  const grpc::Status status = navigation_->Move(&context, request, &response);
  if (!status.ok()) return CallFailed("navigation", options_.navigation_address, "Move", status, options_.deadline_s);
  return {true, absl::StrCat(vehicle_id, " moving ", direction, " (", extent, "), ", response.planned_size(),
                             " actions planned")};
}

DispatchResult IntentDispatcher::Stop(const std::string& vehicle_id) const {
  grpc::ClientContext context;
  SetDeadline(&context, options_.deadline_s);
  // A stop waits, within its deadline, for a connection navigation is still making, rather than failing at
  // once: the other calls fail fast and say that the service is unreachable.
  context.set_wait_for_ready(true);
  v1::StopRequest request;
  request.set_vehicle_id(vehicle_id);
  request.set_source("speech");
  v1::StopResponse response;
  const grpc::Status status = navigation_->Stop(&context, request, &response);
  if (!status.ok()) return CallFailed("navigation", options_.navigation_address, "Stop", status, options_.deadline_s);
  std::string stopped;
  for (const std::string& id : response.stopped_vehicle_ids()) absl::StrAppend(&stopped, stopped.empty() ? "" : ", ", id);
  return {true, stopped.empty() ? std::string("stop sent; navigation reported no vehicle stopped")
                                : absl::StrCat("stopped ", stopped)};
}

}  // namespace rackscan::speech
