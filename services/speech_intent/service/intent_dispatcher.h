#ifndef RACKSCAN_SERVICES_SPEECH_INTENT_SERVICE_INTENT_DISPATCHER_H_
#define RACKSCAN_SERVICES_SPEECH_INTENT_SERVICE_INTENT_DISPATCHER_H_

// Turns a recognised intent into calls on navigation and inventory mapping (gRPC clients), each with a
// deadline, and says in a sentence what was done or why not. Never fails: every problem (no address
// configured, service unreachable, call refused, no open session) becomes the outcome text with
// dispatched = false.

#include <memory>
#include <string>

#include "rackscan/v1/inventory_mapping.grpc.pb.h"
#include "rackscan/v1/navigation.grpc.pb.h"
#include "services/speech_intent/intent.h"

namespace rackscan::speech {

struct DispatcherOptions {
  // host:port of navigation; empty: navigation intents are not dispatched (the outcome says so).
  std::string navigation_address;
  // host:port of inventory mapping; empty: count intents are not dispatched.
  std::string inventory_mapping_address;
  // Warehouse resource name sessions are started in and looked up in, e.g. "warehouses/main".
  std::string warehouse = "warehouses/main";
  // Deadline of each call, seconds (> 0).
  double deadline_s = 2.0;
};

struct DispatchResult {
  bool dispatched = false;  // True only when every call the intent needed succeeded.
  std::string outcome;      // What was done, or why not, in a sentence.
};

// Thread-safe (gRPC stubs are); channels connect lazily, so construction never blocks.
class IntentDispatcher {
 public:
  explicit IntentDispatcher(DispatcherOptions options);

  // START_COUNT -> StartSession(parent = warehouse, zone, vehicle_ids = [vehicle_id]);
  // STOP_COUNT -> EndSession of the newest open session of the warehouse;
  // STATUS -> CountItems of that session; EXPLORE -> SetMode(EXPLORE); MOVE -> Move(direction, amount or
  // metres); STOP -> Stop(vehicle_id, source "speech") (empty vehicle_id stops every vehicle);
  // CANCEL -> SetMode(IDLE). NONE dispatches nothing.
  DispatchResult Dispatch(const Intent& intent, const std::string& vehicle_id) const;

 private:
  DispatchResult StartCount(const Intent& intent, const std::string& vehicle_id) const;
  DispatchResult StopCount() const;
  DispatchResult Status() const;
  DispatchResult SetMode(v1::NavigationMode mode, const std::string& vehicle_id) const;
  DispatchResult Move(const Intent& intent, const std::string& vehicle_id) const;
  DispatchResult Stop(const std::string& vehicle_id) const;
  // Finds the newest open session of the warehouse (into *session); false with *failure explaining why not.
  bool FindOpenSession(v1::Session* session, DispatchResult* failure) const;

  DispatcherOptions options_;
  std::unique_ptr<v1::NavigationService::Stub> navigation_;
  std::unique_ptr<v1::InventoryMappingService::Stub> inventory_;
};

}  // namespace rackscan::speech

#endif  // RACKSCAN_SERVICES_SPEECH_INTENT_SERVICE_INTENT_DISPATCHER_H_
