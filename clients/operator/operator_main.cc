// rackscan-operator: the operator's command line for one AGV: voice or typed commands through the speech
// service, modes and moves through navigation, sessions through inventory mapping.
//
//   rackscan-operator [--speech HOST:PORT] [--navigation HOST:PORT] [--inventory HOST:PORT] [--vehicle agv-1]
//                     [--deadline_s S] [--json] SUBCOMMAND [FLAGS]
//     say --wav FILE | --text "a little bit to the left"
//     mode idle|manual|explore|stopped
//     move forward|backward|left|right [--amount little|normal|lot | --metres M]
//     stop
//     status [--watch] [--interval_s S]
//     start-session --warehouse W [--zone Z]
//     end-session --session NAME
//
// Every RPC carries a deadline (--deadline_s, default 10 s). Exit codes as rackscan-wms: 0 ok, 2 usage,
// 3 unreachable or deadline, 4 not found, 5 invalid argument or failed precondition, 1 other.

#include <atomic>
#include <cmath>
#include <csignal>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>

#include <grpcpp/grpcpp.h>
#include <nlohmann/json.hpp>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "clients/cli_common/cli_common.h"
#include "common/client_channel.h"
#include "rackscan/v1/inventory_mapping.grpc.pb.h"
#include "rackscan/v1/navigation.grpc.pb.h"
#include "rackscan/v1/speech_intent.grpc.pb.h"

namespace rackscan::operator_cli {
namespace {

using ::nlohmann::json;
using cli::ParsedArgs;

constexpr double kDefaultDeadlineS = 10.0;
constexpr double kDefaultStatusIntervalS = 1.0;
// Navigation accepts 0 < metres <= 20 (navigation.proto).
constexpr double kMaxMoveM = 20.0;
// The ports of services/*/config/default.pbtxt; speech has no default config yet, 50055 is the next free one.
constexpr char kDefaultInventory[] = "127.0.0.1:50053";
constexpr char kDefaultNavigation[] = "127.0.0.1:50054";
constexpr char kDefaultSpeech[] = "127.0.0.1:50055";
constexpr char kDefaultVehicle[] = "agv-1";
constexpr std::chrono::milliseconds kInterruptPoll(100);

constexpr char kUsage[] =
    "usage: rackscan-operator [--speech HOST:PORT] [--navigation HOST:PORT] [--inventory HOST:PORT]\n"
    "                         [--vehicle agv-1] [--deadline_s S] [--json] SUBCOMMAND [FLAGS]\n"
    "  say --wav FILE | --text \"a little bit to the left\"   recognise and dispatch a command\n"
    "  mode idle|manual|explore|stopped                     set the vehicle's navigation mode\n"
    "  move forward|backward|left|right [--amount little|normal|lot | --metres M]\n"
    "  stop                                                 stop the vehicle now\n"
    "  status [--watch] [--interval_s S]                    mode, pose, last command (repeat with --watch)\n"
    "  start-session --warehouse W [--zone Z]               start counting with this vehicle\n"
    "  end-session --session NAME                           end a counting session\n"
    "Defaults: --inventory 127.0.0.1:50053 --navigation 127.0.0.1:50054 --speech 127.0.0.1:50055 --vehicle agv-1.\n"
    "Exit codes: 0 ok, 2 usage, 3 unreachable/deadline, 4 not found, 5 invalid argument/failed precondition, "
    "1 other.\n";

std::atomic<bool> g_interrupted{false};
void OnInterrupt(int) { g_interrupted = true; }

int Usage(const std::string& message) {
  std::cerr << "rackscan-operator: " << message << "\n" << kUsage;
  return cli::kExitUsage;
}

std::string ModeName(v1::NavigationMode mode) {
  switch (mode) {
    case v1::NAVIGATION_MODE_IDLE: return "idle";
    case v1::NAVIGATION_MODE_MANUAL: return "manual";
    case v1::NAVIGATION_MODE_EXPLORE: return "explore";
    case v1::NAVIGATION_MODE_STOPPED: return "stopped";
    default: return "unspecified";
  }
}

std::string IntentName(v1::IntentKind kind) {
  std::string name = v1::IntentKind_Name(kind);
  constexpr char kPrefix[] = "INTENT_KIND_";
  if (name.rfind(kPrefix, 0) == 0) name = name.substr(sizeof(kPrefix) - 1);
  for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return name;
}

class OperatorClient {
 public:
  OperatorClient(const ParsedArgs& global, double deadline_s, bool json)
      : speech_{"speech intent", global.Get("speech", kDefaultSpeech), "rackscan-speech-intent"},
        navigation_{"navigation", global.Get("navigation", kDefaultNavigation), "rackscan-navigation"},
        inventory_{"inventory mapping", global.Get("inventory", kDefaultInventory), "rackscan-inventory-mapping"},
        vehicle_(global.Get("vehicle", kDefaultVehicle)),
        deadline_s_(deadline_s),
        json_(json) {}

  int Run(const std::string& command, const ParsedArgs& args) {
    if (command == "say") return Say(args);
    if (command == "mode") return Mode(args);
    if (command == "move") return Move(args);
    if (command == "stop") return Stop();
    if (command == "status") return Status(args);
    if (command == "start-session") return StartSession(args);
    if (command == "end-session") return EndSession(args);
    return Usage(absl::StrCat("unknown subcommand '", command, "'"));
  }

 private:
  static std::shared_ptr<grpc::Channel> Channel(const cli::Endpoint& endpoint) {
    return CreateClientChannel(endpoint.address);
  }
  void Prepare(grpc::ClientContext* context) const { context->set_deadline(cli::DeadlineIn(deadline_s_)); }
  int Fail(const cli::Endpoint& endpoint, const grpc::Status& status) const {
    std::cerr << "rackscan-operator: " << cli::DescribeRpcError(endpoint, status) << "\n";
    return cli::ExitCodeFor(status);
  }

  int Say(const ParsedArgs& args) {
    v1::RecognizeRequest request;
    request.set_vehicle_id(vehicle_);
    request.set_dispatch(true);
    if (args.Has("wav") == args.Has("text")) return Usage("say needs exactly one of --wav FILE or --text \"...\"");
    if (args.Has("wav")) {
      std::ifstream file(args.Get("wav"), std::ios::binary);
      if (!file) {
        std::cerr << "rackscan-operator: cannot read WAV file " << args.Get("wav") << "\n";
        return cli::kExitInvalid;
      }
      std::stringstream bytes;
      bytes << file.rdbuf();
      request.set_wav(bytes.str());
    } else {
      if (args.Get("text").empty()) return Usage("say --text needs a non-empty command");
      request.set_text(args.Get("text"));
    }
    auto stub = v1::SpeechIntentService::NewStub(Channel(speech_));
    grpc::ClientContext context;
    Prepare(&context);
    v1::RecognizeResponse response;
    const grpc::Status status = stub->Recognize(&context, request, &response);
    if (!status.ok()) return Fail(speech_, status);
    const v1::Intent& intent = response.intent();
    if (json_) {
      std::cout << json{{"transcript", response.transcript()},
                        {"intent",
                         {{"kind", IntentName(intent.kind())},
                          {"confidence", intent.confidence()},
                          {"zone", intent.zone()},
                          {"direction", v1::MoveDirection_Name(intent.direction())},
                          {"amount", v1::MoveAmount_Name(intent.amount())},
                          {"metres", intent.metres()}}},
                        {"outcome", response.outcome()},
                        {"dispatched", response.dispatched()}}
                       .dump()
                << "\n";
    } else {
      std::cout << "transcript: " << response.transcript() << "\n"
                << "intent:     " << IntentName(intent.kind()) << absl::StrFormat(" (confidence %.2f)", intent.confidence())
                << "\n"
                << "outcome:    " << response.outcome() << (response.dispatched() ? "" : " (not dispatched)") << "\n";
    }
    // A command that was not carried out (not understood, or its dispatch failed) is no success: a script's
    // `say --text stop || alarm` must raise the alarm.
    return response.dispatched() ? cli::kExitOk : cli::kExitOther;
  }

  int Mode(const ParsedArgs& args) {
    static const std::map<std::string, v1::NavigationMode> kModes = {{"idle", v1::NAVIGATION_MODE_IDLE},
                                                                    {"manual", v1::NAVIGATION_MODE_MANUAL},
                                                                    {"explore", v1::NAVIGATION_MODE_EXPLORE},
                                                                    {"stopped", v1::NAVIGATION_MODE_STOPPED}};
    if (args.positionals.size() != 1) return Usage("mode needs one of idle, manual, explore, stopped");
    auto it = kModes.find(args.positionals[0]);
    if (it == kModes.end()) return Usage(absl::StrCat("unknown mode '", args.positionals[0], "'"));
    v1::SetModeRequest request;
    request.set_vehicle_id(vehicle_);
    request.set_mode(it->second);
    auto stub = v1::NavigationService::NewStub(Channel(navigation_));
    grpc::ClientContext context;
    Prepare(&context);
    v1::SetModeResponse response;
    const grpc::Status status = stub->SetMode(&context, request, &response);
    if (!status.ok()) return Fail(navigation_, status);
    if (json_) {
      std::cout << json{{"vehicle_id", vehicle_}, {"mode", ModeName(response.mode())}}.dump() << "\n";
    } else {
      std::cout << vehicle_ << " mode " << ModeName(response.mode()) << "\n";
    }
    return cli::kExitOk;
  }

  int Move(const ParsedArgs& args) {
    static const std::map<std::string, v1::MoveDirection> kDirections = {{"forward", v1::MOVE_DIRECTION_FORWARD},
                                                                        {"backward", v1::MOVE_DIRECTION_BACKWARD},
                                                                        {"left", v1::MOVE_DIRECTION_LEFT},
                                                                        {"right", v1::MOVE_DIRECTION_RIGHT}};
    static const std::map<std::string, v1::MoveAmount> kAmounts = {
        {"little", v1::MOVE_AMOUNT_LITTLE}, {"normal", v1::MOVE_AMOUNT_NORMAL}, {"lot", v1::MOVE_AMOUNT_LOT}};
    if (args.positionals.size() != 1) return Usage("move needs one of forward, backward, left, right");
    auto direction = kDirections.find(args.positionals[0]);
    if (direction == kDirections.end()) return Usage(absl::StrCat("unknown direction '", args.positionals[0], "'"));
    if (args.Has("amount") && args.Has("metres")) return Usage("move takes --amount or --metres, not both");
    v1::MoveRequest request;
    request.set_vehicle_id(vehicle_);
    request.set_direction(direction->second);
    if (args.Has("metres")) {
      double metres = 0;
      if (!absl::SimpleAtod(args.Get("metres"), &metres) || !std::isfinite(metres) || metres <= 0 ||
          metres > kMaxMoveM) {
        return Usage(absl::StrCat("--metres must be a number in (0, ", kMaxMoveM, "], got '", args.Get("metres"), "'"));
      }
      request.set_metres(metres);
    } else {
      auto amount = kAmounts.find(args.Get("amount", "normal"));
      if (amount == kAmounts.end()) return Usage("--amount must be little, normal or lot");
      request.set_amount(amount->second);
    }
    auto stub = v1::NavigationService::NewStub(Channel(navigation_));
    grpc::ClientContext context;
    Prepare(&context);
    v1::MoveResponse response;
    const grpc::Status status = stub->Move(&context, request, &response);
    if (!status.ok()) return Fail(navigation_, status);
    if (json_) {
      std::cout << json{{"vehicle_id", vehicle_}, {"direction", args.positionals[0]},
                        {"planned_commands", response.planned_size()}}
                       .dump()
                << "\n";
    } else {
      std::cout << vehicle_ << " moving " << args.positionals[0] << " (" << response.planned_size()
                << " planned command(s))\n";
    }
    return cli::kExitOk;
  }

  int Stop() {
    v1::StopRequest request;
    request.set_vehicle_id(vehicle_);
    request.set_source("rackscan-operator");
    auto stub = v1::NavigationService::NewStub(Channel(navigation_));
    grpc::ClientContext context;
    Prepare(&context);
    v1::StopResponse response;
    const grpc::Status status = stub->Stop(&context, request, &response);
    if (!status.ok()) return Fail(navigation_, status);
    std::vector<std::string> stopped(response.stopped_vehicle_ids().begin(), response.stopped_vehicle_ids().end());
    if (json_) {
      std::cout << json{{"stopped_vehicle_ids", stopped}}.dump() << "\n";
    } else {
      std::string joined;
      for (const auto& id : stopped) absl::StrAppend(&joined, joined.empty() ? "" : ", ", id);
      std::cout << "stopped " << (joined.empty() ? "(none)" : joined) << "\n";
    }
    return cli::kExitOk;
  }

  int Status(const ParsedArgs& args) {
    double interval_s = kDefaultStatusIntervalS;
    if (args.Has("interval_s")) {
      auto parsed = cli::ParsePositiveSeconds("interval_s", args.Get("interval_s"));
      if (!parsed.ok()) return Usage(std::string(parsed.status().message()));
      interval_s = *parsed;
    }
    const bool watch = args.Has("watch");
    if (watch) {
      std::signal(SIGINT, OnInterrupt);
      std::signal(SIGTERM, OnInterrupt);
    }
    auto stub = v1::NavigationService::NewStub(Channel(navigation_));
    do {
      v1::GetStatusRequest request;
      request.set_vehicle_id(vehicle_);
      grpc::ClientContext context;
      Prepare(&context);
      v1::GetStatusResponse response;
      const grpc::Status status = stub->GetStatus(&context, request, &response);
      if (!status.ok()) return Fail(navigation_, status);
      PrintStatus(response);
      const auto until = cli::DeadlineIn(interval_s);
      while (watch && !g_interrupted && std::chrono::system_clock::now() < until) {
        std::this_thread::sleep_for(kInterruptPoll);
      }
    } while (watch && !g_interrupted);
    return cli::kExitOk;
  }

  void PrintStatus(const v1::GetStatusResponse& s) const {
    const auto& pose = s.pose();
    const auto& last = s.last_command();
    if (json_) {
      std::cout << json{{"vehicle_id", s.vehicle_id()},
                        {"mode", ModeName(s.mode())},
                        {"pose", {{"frame", pose.frame()}, {"x_m", pose.x_m()}, {"y_m", pose.y_m()}, {"yaw_rad", pose.yaw_rad()}}},
                        {"last_command",
                         {{"action", last.action()}, {"speed_mps", last.speed_mps()}, {"steering_rad", last.steering_rad()}}},
                        {"safety_reason", s.safety_reason()}}
                       .dump()
                << std::endl;
      return;
    }
    std::cout << absl::StrFormat("%s mode=%s pose=(%.2f m, %.2f m, %.2f rad) speed=%.2f m/s steering=%.2f rad%s",
                                 s.vehicle_id(), ModeName(s.mode()), pose.x_m(), pose.y_m(), pose.yaw_rad(),
                                 last.speed_mps(), last.steering_rad(),
                                 s.safety_reason().empty() ? "" : absl::StrCat(" safety: ", s.safety_reason()))
              << std::endl;
  }

  int StartSession(const ParsedArgs& args) {
    const std::string warehouse = args.Get("warehouse");
    v1::StartSessionRequest request;
    request.set_parent(warehouse.rfind("warehouses/", 0) == 0 ? warehouse : absl::StrCat("warehouses/", warehouse));
    request.set_zone(args.Get("zone"));
    request.add_vehicle_ids(vehicle_);
    auto stub = v1::InventoryMappingService::NewStub(Channel(inventory_));
    grpc::ClientContext context;
    Prepare(&context);
    v1::StartSessionResponse response;
    const grpc::Status status = stub->StartSession(&context, request, &response);
    if (!status.ok()) return Fail(inventory_, status);
    if (json_) {
      std::cout << json{{"session", response.session().name()}}.dump() << "\n";
    } else {
      std::cout << "started " << response.session().name() << " for " << vehicle_ << "\n";
    }
    return cli::kExitOk;
  }

  int EndSession(const ParsedArgs& args) {
    v1::EndSessionRequest request;
    request.set_name(args.Get("session"));
    auto stub = v1::InventoryMappingService::NewStub(Channel(inventory_));
    grpc::ClientContext context;
    Prepare(&context);
    v1::EndSessionResponse response;
    const grpc::Status status = stub->EndSession(&context, request, &response);
    if (!status.ok()) return Fail(inventory_, status);
    if (json_) {
      std::cout << json{{"session", response.session().name()}, {"counted_items", response.session().counted_items()}}
                       .dump()
                << "\n";
    } else {
      std::cout << "ended " << response.session().name() << " with " << response.session().counted_items()
                << " counted item(s)\n";
    }
    return cli::kExitOk;
  }

  cli::Endpoint speech_;
  cli::Endpoint navigation_;
  cli::Endpoint inventory_;
  std::string vehicle_;
  double deadline_s_;
  bool json_;
};

struct CommandSpec {
  std::set<std::string> value_flags;
  std::set<std::string> boolean_flags;
  std::set<std::string> required;
};

const std::map<std::string, CommandSpec>& Commands() {
  static const auto* commands = new std::map<std::string, CommandSpec>{
      {"say", {{"wav", "text"}, {}, {}}},
      {"mode", {{}, {}, {}}},
      {"move", {{"amount", "metres"}, {}, {}}},
      {"stop", {{}, {}, {}}},
      {"status", {{"interval_s"}, {"watch"}, {}}},
      {"start-session", {{"warehouse", "zone"}, {}, {"warehouse"}}},
      {"end-session", {{"session"}, {}, {"session"}}},
  };
  return *commands;
}

int Main(int argc, char** argv) {
  const std::vector<std::string> words(argv + 1, argv + argc);
  auto global = cli::ParseArgs(words, {"speech", "navigation", "inventory", "vehicle", "deadline_s"}, {"json", "help"},
                               /*stop_at_positional=*/true);
  if (!global.ok()) return Usage(std::string(global.status().message()));
  if (global->Has("help")) {
    std::cout << kUsage;
    return cli::kExitOk;
  }
  if (global->positionals.empty()) return Usage("missing SUBCOMMAND");
  const std::string command = global->positionals.front();
  auto spec = Commands().find(command);
  if (spec == Commands().end()) return Usage(absl::StrCat("unknown subcommand '", command, "'"));
  const std::vector<std::string> rest(global->positionals.begin() + 1, global->positionals.end());
  // --json also after the subcommand, as rackscan-wms takes it.
  std::set<std::string> boolean_flags = spec->second.boolean_flags;
  boolean_flags.insert("json");
  auto args = cli::ParseArgs(rest, spec->second.value_flags, boolean_flags, /*stop_at_positional=*/false);
  if (!args.ok()) return Usage(absl::StrCat(command, ": ", args.status().message()));
  const bool takes_word = command == "mode" || command == "move";
  if (!takes_word && !args->positionals.empty()) {
    return Usage(absl::StrCat(command, ": unexpected argument '", args->positionals[0], "'"));
  }
  for (const auto& flag : spec->second.required) {
    if (args->Get(flag).empty()) return Usage(absl::StrCat(command, " needs --", flag));
  }
  if (global->Get("vehicle", kDefaultVehicle).empty()) return Usage("--vehicle must not be empty");
  double deadline_s = kDefaultDeadlineS;
  if (global->Has("deadline_s")) {
    auto parsed = cli::ParsePositiveSeconds("deadline_s", global->Get("deadline_s"));
    if (!parsed.ok()) return Usage(std::string(parsed.status().message()));
    deadline_s = *parsed;
  }
  OperatorClient client(*global, deadline_s, global->Has("json") || args->Has("json"));
  return client.Run(command, *args);
}

}  // namespace
}  // namespace rackscan::operator_cli

int main(int argc, char** argv) { return rackscan::operator_cli::Main(argc, argv); }
