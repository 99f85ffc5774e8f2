// rackscan-wms: the warehouse-management command line for rackscan-inventory-mapping.
//
//   rackscan-wms --address HOST:PORT [--deadline_s S] [--json] SUBCOMMAND [FLAGS]
//     sessions [--warehouse W]   (default warehouse: main)
//     counts --session NAME [--group-by none|zone|rack|location] [--filter F]
//     items --session NAME [--filter F] [--page-size N]
//     discrepancies --session NAME [--expected FILE.csv]
//     import-expected --warehouse W --file FILE.csv
//     export --session NAME --format csv|json [--out FILE]
//     watch --session NAME [--max_s S]
//     start --warehouse W [--zone Z] [--vehicle agv-1 ...]
//     end --session NAME
//     delete --session NAME
//
// Every RPC carries a deadline (--deadline_s, default 10 s; watch: --max_s, default 3600 s). Exit codes: 0 ok,
// 2 usage, 3 unreachable or deadline, 4 not found, 5 invalid argument or failed precondition, 1 other.

#include <atomic>
#include <csignal>
#include <fstream>
#include <iostream>
#include <sstream>
#include <variant>
#include <thread>

#include <grpcpp/grpcpp.h>
#include <nlohmann/json.hpp>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "clients/cli_common/cli_common.h"
#include "common/client_channel.h"
#include "rackscan/v1/inventory_mapping.grpc.pb.h"

namespace rackscan::wms {
namespace {

using ::nlohmann::json;
using cli::ParsedArgs;

constexpr double kDefaultDeadlineS = 10.0;
constexpr double kDefaultWatchMaxS = 3600.0;
constexpr int kDefaultPageSize = 100;
// The warehouse `sessions` lists without --warehouse (the one the speech service's default config uses).
constexpr char kDefaultWarehouse[] = "main";
constexpr int kMaxPageSize = 1000;
// How often watch checks for Ctrl-C.
constexpr std::chrono::milliseconds kInterruptPoll(100);

constexpr char kUsage[] =
    "usage: rackscan-wms --address HOST:PORT [--deadline_s S] [--json] SUBCOMMAND [FLAGS]\n"
    "  sessions [--warehouse W]                               list a warehouse's sessions (default main)\n"
    "  counts --session NAME [--group-by none|zone|rack|location] [--filter F]\n"
    "  items --session NAME [--filter F] [--page-size N]      every item, following pages\n"
    "  discrepancies --session NAME [--expected FILE.csv]     counted vs expected per location (without\n"
    "                                                         --expected: the counts stored by import-expected)\n"
    "  import-expected --warehouse W --file FILE.csv          store the WMS's expected counts of a warehouse\n"
    "  export --session NAME --format csv|json [--out FILE]   the session's items\n"
    "  render --session NAME --out FILE.png [--pixels-per-metre P]  the map as a top-down PNG\n"
    "  watch --session NAME [--max_s S]                       print changes until Ctrl-C or the session ends\n"
    "  start --warehouse W [--zone Z] [--vehicle agv-1 ...]   start a counting session\n"
    "  end --session NAME                                     end a session\n"
    "  delete --session NAME                                  delete an ended session and all it stored\n"
    "Session names are warehouses/W/sessions/S (as printed by start and sessions).\n"
    "Exit codes: 0 ok, 2 usage, 3 unreachable/deadline, 4 not found, 5 invalid argument/failed precondition, "
    "1 other.\n";

// Writes `content` to `path` (replacing it); false, with a message on stderr, when it cannot.
bool WriteFile(const std::string& path, const std::string& content) {
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  file << content;
  file.close();
  if (!file) std::cerr << "rackscan-wms: cannot write " << path << "\n";
  return static_cast<bool>(file);
}

std::atomic<bool> g_interrupted{false};
void OnInterrupt(int) { g_interrupted = true; }

int Usage(const std::string& message) {
  std::cerr << "rackscan-wms: " << message << "\n" << kUsage;
  return cli::kExitUsage;
}

std::string WarehouseParent(const std::string& warehouse) {
  return warehouse.rfind("warehouses/", 0) == 0 ? warehouse : absl::StrCat("warehouses/", warehouse);
}

int64_t Seconds(const google::protobuf::Timestamp& t) { return t.seconds(); }

std::string StateName(v1::SessionState state) {
  switch (state) {
    case v1::SESSION_STATE_OPEN: return "open";
    case v1::SESSION_STATE_ENDED: return "ended";
    default: return "unspecified";
  }
}

json SessionJson(const v1::Session& s) {
  return json{{"name", s.name()},
              {"zone", s.zone()},
              {"state", StateName(s.state())},
              {"start_time", cli::FormatUnixSeconds(Seconds(s.start_time()))},
              {"end_time", cli::FormatUnixSeconds(Seconds(s.end_time()))},
              {"counted_items", s.counted_items()},
              {"uncertain_areas", s.uncertain_areas()},
              {"frames_mapped", s.frames_mapped()},
              {"face_coverage", s.face_coverage()},
              {"vehicle_ids", std::vector<std::string>(s.vehicle_ids().begin(), s.vehicle_ids().end())}};
}

json ItemJson(const v1::Item& item) {
  const auto& c = item.cuboid();
  return json{{"name", item.name()},
              {"location_code", item.location_code()},
              {"confidence", item.confidence()},
              {"observations", item.observations()},
              {"vehicle_id", item.vehicle_id()},
              {"first_seen", cli::FormatUnixSeconds(Seconds(item.first_seen()))},
              {"last_seen", cli::FormatUnixSeconds(Seconds(item.last_seen()))},
              {"center_m", {c.center().x(), c.center().y(), c.center().z()}},
              {"size_m", {c.size().x(), c.size().y(), c.size().z()}}};
}

std::string Join(const google::protobuf::RepeatedPtrField<std::string>& values) {
  std::string out;
  for (const auto& v : values) absl::StrAppend(&out, out.empty() ? "" : ",", v);
  return out;
}

class WmsClient {
 public:
  WmsClient(std::string address, double deadline_s, bool json_output)
      : endpoint_{"inventory mapping", std::move(address), "rackscan-inventory-mapping"},
        deadline_s_(deadline_s),
        json_(json_output),
        stub_(v1::InventoryMappingService::NewStub(
            CreateClientChannel(endpoint_.address, {.keepalive = true}))) {}

  int Run(const std::string& command, const ParsedArgs& args) {
    if (command == "sessions") return Sessions(args);
    if (command == "counts") return Counts(args);
    if (command == "items") return Items(args);
    if (command == "discrepancies") return Discrepancies(args);
    if (command == "import-expected") return ImportExpected(args);
    if (command == "export") return Export(args);
    if (command == "render") return Render(args);
    if (command == "watch") return Watch(args);
    if (command == "start") return Start(args);
    if (command == "end") return End(args);
    if (command == "delete") return Delete(args);
    return Usage(absl::StrCat("unknown subcommand '", command, "'"));
  }

 private:
  void Prepare(grpc::ClientContext* context) const { context->set_deadline(cli::DeadlineIn(deadline_s_)); }

  int Fail(const grpc::Status& status) const {
    std::cerr << "rackscan-wms: " << cli::DescribeRpcError(endpoint_, status) << "\n";
    if (status.error_code() == grpc::NOT_FOUND) {
      std::cerr << "rackscan-wms: list the known sessions with `rackscan-wms --address " << endpoint_.address
                << " sessions --warehouse W`\n";
    }
    return cli::ExitCodeFor(status);
  }

  int Sessions(const ParsedArgs& args) {
    v1::ListSessionsRequest request;
    request.set_parent(WarehouseParent(args.Get("warehouse", kDefaultWarehouse)));
    std::vector<v1::Session> sessions;
    do {
      grpc::ClientContext context;
      Prepare(&context);
      v1::ListSessionsResponse response;
      const grpc::Status status = stub_->ListSessions(&context, request, &response);
      if (!status.ok()) return Fail(status);
      sessions.insert(sessions.end(), response.sessions().begin(), response.sessions().end());
      request.set_page_token(response.next_page_token());
    } while (!request.page_token().empty());
    if (json_) {
      json out = json::array();
      for (const auto& s : sessions) out.push_back(SessionJson(s));
      std::cout << json{{"sessions", out}}.dump() << "\n";
      return cli::kExitOk;
    }
    std::vector<std::vector<std::string>> rows;
    for (const auto& s : sessions) {
      rows.push_back({s.name(), StateName(s.state()), s.zone(), cli::FormatUnixSeconds(Seconds(s.start_time())),
                      cli::FormatUnixSeconds(Seconds(s.end_time())), absl::StrCat(s.counted_items()),
                      absl::StrCat(s.uncertain_areas()), absl::StrCat(s.frames_mapped()),
                      absl::StrFormat("%.3f", s.face_coverage()), Join(s.vehicle_ids())});
    }
    std::cout << cli::FormatTable({"name", "state", "zone", "started", "ended", "counted", "uncertain", "frames",
                                   "coverage", "vehicles"},
                                  rows);
    return cli::kExitOk;
  }

  int Counts(const ParsedArgs& args) {
    static const std::map<std::string, v1::GroupBy> kGroupBy = {{"none", v1::GROUP_BY_NONE},
                                                               {"zone", v1::GROUP_BY_ZONE},
                                                               {"rack", v1::GROUP_BY_RACK},
                                                               {"location", v1::GROUP_BY_LOCATION}};
    const std::string group = args.Get("group-by", "none");
    auto it = kGroupBy.find(group);
    if (it == kGroupBy.end()) return Usage(absl::StrCat("--group-by must be none, zone, rack or location, got '", group, "'"));
    v1::CountItemsRequest request;
    request.set_session(args.Get("session"));
    request.set_group_by(it->second);
    request.set_filter(args.Get("filter"));
    grpc::ClientContext context;
    Prepare(&context);
    v1::CountItemsResponse response;
    const grpc::Status status = stub_->CountItems(&context, request, &response);
    if (!status.ok()) return Fail(status);
    if (json_) {
      json counts = json::array();
      for (const auto& c : response.counts()) counts.push_back(json{{"key", c.key()}, {"count", c.count()}});
      std::cout << json{{"session", request.session()}, {"group_by", group}, {"total", response.total()},
                        {"counts", counts}}
                       .dump()
                << "\n";
      return cli::kExitOk;
    }
    std::vector<std::vector<std::string>> rows;
    for (const auto& c : response.counts()) rows.push_back({c.key().empty() ? "(all)" : c.key(), absl::StrCat(c.count())});
    std::cout << cli::FormatTable({group == "none" ? "key" : group, "count"}, rows);
    std::cout << "total " << response.total() << "\n";
    return cli::kExitOk;
  }

  int Items(const ParsedArgs& args) {
    int page_size = kDefaultPageSize;
    if (args.Has("page-size") &&
        (!absl::SimpleAtoi(args.Get("page-size"), &page_size) || page_size < 1 || page_size > kMaxPageSize)) {
      return Usage(absl::StrCat("--page-size must be an integer in 1..", kMaxPageSize));
    }
    v1::ListItemsRequest request;
    request.set_session(args.Get("session"));
    request.set_filter(args.Get("filter"));
    request.set_page_size(page_size);
    std::vector<v1::Item> items;
    do {
      grpc::ClientContext context;
      Prepare(&context);
      v1::ListItemsResponse response;
      const grpc::Status status = stub_->ListItems(&context, request, &response);
      if (!status.ok()) return Fail(status);
      items.insert(items.end(), response.items().begin(), response.items().end());
      request.set_page_token(response.next_page_token());
    } while (!request.page_token().empty());
    if (json_) {
      json out = json::array();
      for (const auto& item : items) out.push_back(ItemJson(item));
      std::cout << json{{"session", request.session()}, {"items", out}}.dump() << "\n";
      return cli::kExitOk;
    }
    std::vector<std::vector<std::string>> rows;
    for (const auto& item : items) {
      const auto& c = item.cuboid().center();
      rows.push_back({item.name(), item.location_code(), absl::StrFormat("%.2f", item.confidence()),
                      absl::StrCat(item.observations()), item.vehicle_id(),
                      absl::StrFormat("%.2f,%.2f,%.2f", c.x(), c.y(), c.z())});
    }
    std::cout << cli::FormatTable({"name", "location", "confidence", "observations", "vehicle", "center_m"}, rows);
    std::cout << items.size() << " item(s)\n";
    return cli::kExitOk;
  }

  // The expected-counts CSV at `path`, or an exit code after saying why it cannot be read.
  static std::variant<std::string, int> ReadExpectedCounts(const std::string& path) {
    std::ifstream file(path, std::ios::binary);
    if (!file) {
      std::cerr << "rackscan-wms: cannot read expected-counts file " << path << "\n";
      return cli::kExitInvalid;
    }
    std::stringstream csv;
    csv << file.rdbuf();
    return csv.str();
  }

  int ImportExpected(const ParsedArgs& args) {
    std::variant<std::string, int> csv = ReadExpectedCounts(args.Get("file"));
    if (const int* exit_code = std::get_if<int>(&csv)) return *exit_code;
    v1::ImportExpectedCountsRequest request;
    request.set_warehouse(WarehouseParent(args.Get("warehouse")));
    request.set_expected_counts_csv(std::get<std::string>(csv));
    grpc::ClientContext context;
    Prepare(&context);
    v1::ImportExpectedCountsResponse response;
    const grpc::Status status = stub_->ImportExpectedCounts(&context, request, &response);
    if (!status.ok()) return Fail(status);
    if (json_) {
      std::cout << json{{"warehouse", request.warehouse()}, {"locations", response.locations()}}.dump() << "\n";
    } else {
      std::cout << "stored the expected counts of " << response.locations() << " location(s) for "
                << request.warehouse() << "\n";
    }
    return cli::kExitOk;
  }

  int Discrepancies(const ParsedArgs& args) {
    v1::GetDiscrepanciesRequest request;
    request.set_session(args.Get("session"));
    if (const std::string path = args.Get("expected"); !path.empty()) {
      std::variant<std::string, int> csv = ReadExpectedCounts(path);
      if (const int* exit_code = std::get_if<int>(&csv)) return *exit_code;
      request.set_expected_counts_csv(std::get<std::string>(csv));
    }
    grpc::ClientContext context;
    Prepare(&context);
    v1::GetDiscrepanciesResponse response;
    const grpc::Status status = stub_->GetDiscrepancies(&context, request, &response);
    if (!status.ok()) return Fail(status);
    if (json_) {
      json out = json::array();
      for (const auto& d : response.discrepancies()) {
        out.push_back(json{{"location_code", d.location_code()}, {"expected", d.expected()}, {"counted", d.counted()},
                           {"difference", static_cast<int64_t>(d.counted()) - static_cast<int64_t>(d.expected())}});
      }
      std::cout << json{{"session", request.session()}, {"discrepancies", out}}.dump() << "\n";
      return cli::kExitOk;
    }
    std::vector<std::vector<std::string>> rows;
    for (const auto& d : response.discrepancies()) {
      rows.push_back({d.location_code(), absl::StrCat(d.expected()), absl::StrCat(d.counted()),
                      absl::StrCat(static_cast<int64_t>(d.counted()) - static_cast<int64_t>(d.expected()))});
    }
    std::cout << cli::FormatTable({"location", "expected", "counted", "difference"}, rows);
    std::cout << response.discrepancies_size() << " discrepanc" << (response.discrepancies_size() == 1 ? "y" : "ies")
              << "\n";
    return cli::kExitOk;
  }

  int Export(const ParsedArgs& args) {
    const std::string format = args.Get("format", "csv");
    v1::ExportSessionRequest request;
    request.set_session(args.Get("session"));
    if (format == "csv") {
      request.set_format(v1::EXPORT_FORMAT_CSV);
    } else if (format == "json") {
      request.set_format(v1::EXPORT_FORMAT_JSON);
    } else {
      return Usage(absl::StrCat("--format must be csv or json, got '", format, "'"));
    }
    grpc::ClientContext context;
    Prepare(&context);
    v1::ExportSessionResponse response;
    const grpc::Status status = stub_->ExportSession(&context, request, &response);
    if (!status.ok()) return Fail(status);
    const std::string out = args.Get("out");
    if (out.empty()) {
      std::cout << response.content();
      return cli::kExitOk;
    }
    if (!WriteFile(out, response.content())) return cli::kExitOther;
    std::cerr << "rackscan-wms: wrote " << response.content().size() << " bytes (" << response.mime_type() << ") to "
              << out << "\n";
    return cli::kExitOk;
  }

  int Render(const ParsedArgs& args) {
    v1::RenderMapRequest request;
    request.set_session(args.Get("session"));
    if (args.Has("pixels-per-metre")) {
      double pixels_per_metre = 0.0;
      if (!absl::SimpleAtod(args.Get("pixels-per-metre"), &pixels_per_metre) || !(pixels_per_metre > 0.0)) {
        return Usage(absl::StrCat("--pixels-per-metre must be a positive number, got '", args.Get("pixels-per-metre"),
                                  "'"));
      }
      request.set_pixels_per_metre(pixels_per_metre);
    }
    grpc::ClientContext context;
    Prepare(&context);
    v1::RenderMapResponse response;
    const grpc::Status status = stub_->RenderMap(&context, request, &response);
    if (!status.ok()) return Fail(status);
    const std::string out = args.Get("out");
    if (!WriteFile(out, response.png())) return cli::kExitOther;
    if (json_) {
      std::cout << json{{"out", out}, {"bytes", response.png().size()}}.dump() << "\n";
    } else {
      std::cerr << "rackscan-wms: wrote the map (" << response.png().size() << " bytes of PNG) to " << out << "\n";
    }
    return cli::kExitOk;
  }

  int Watch(const ParsedArgs& args) {
    double max_s = kDefaultWatchMaxS;
    if (args.Has("max_s")) {
      auto parsed = cli::ParsePositiveSeconds("max_s", args.Get("max_s"));
      if (!parsed.ok()) return Usage(std::string(parsed.status().message()));
      max_s = *parsed;
    }
    {
      // Fails fast (with the usual deadline) on a dead address or an unknown session.
      v1::GetSessionRequest request;
      request.set_name(args.Get("session"));
      grpc::ClientContext context;
      Prepare(&context);
      v1::GetSessionResponse response;
      const grpc::Status status = stub_->GetSession(&context, request, &response);
      if (!status.ok()) return Fail(status);
    }
    std::signal(SIGINT, OnInterrupt);
    std::signal(SIGTERM, OnInterrupt);
    grpc::ClientContext context;
    context.set_deadline(cli::DeadlineIn(max_s));
    v1::WatchInventoryRequest request;
    request.set_session(args.Get("session"));
    std::atomic<bool> done{false};
    std::thread canceller([&] {
      while (!done) {
        if (g_interrupted) {
          context.TryCancel();
          return;
        }
        std::this_thread::sleep_for(kInterruptPoll);
      }
    });
    auto reader = stub_->WatchInventory(&context, request);
    v1::WatchInventoryResponse change;
    bool ended = false;
    while (reader->Read(&change)) {
      PrintChange(change);
      if (change.change() == v1::INVENTORY_CHANGE_SESSION_ENDED) ended = true;
    }
    const grpc::Status status = reader->Finish();
    done = true;
    canceller.join();
    if (ended) {
      std::cerr << "rackscan-wms: session " << request.session() << " ended\n";
      return cli::kExitOk;
    }
    if (g_interrupted) return cli::kExitOk;
    if (status.error_code() == grpc::DEADLINE_EXCEEDED) {
      std::cerr << "rackscan-wms: stopped watching after --max_s " << max_s << " s\n";
      return cli::kExitOk;
    }
    if (!status.ok()) return Fail(status);
    return cli::kExitOk;
  }

  void PrintChange(const v1::WatchInventoryResponse& change) const {
    static const std::map<v1::InventoryChange, std::string> kNames = {
        {v1::INVENTORY_CHANGE_ITEM_ADDED, "item_added"},
        {v1::INVENTORY_CHANGE_ITEM_UPDATED, "item_updated"},
        {v1::INVENTORY_CHANGE_ITEM_REMOVED, "item_removed"},
        {v1::INVENTORY_CHANGE_UNCERTAIN_ADDED, "uncertain_added"},
        {v1::INVENTORY_CHANGE_UNCERTAIN_REMOVED, "uncertain_removed"},
        {v1::INVENTORY_CHANGE_SESSION_ENDED, "session_ended"}};
    auto it = kNames.find(change.change());
    const std::string kind = it == kNames.end() ? "unspecified" : it->second;
    if (json_) {
      json out{{"change", kind}, {"counted_items", change.counted_items()}};
      if (change.has_item()) out["item"] = ItemJson(change.item());
      if (change.has_area()) {
        out["area"] = json{{"name", change.area().name()}, {"confidence", change.area().confidence()}};
      }
      std::cout << out.dump() << std::endl;
      return;
    }
    std::string subject;
    if (change.has_item()) {
      subject = absl::StrCat(change.item().name(), " ", change.item().location_code(),
                             absl::StrFormat(" confidence %.2f", change.item().confidence()));
    } else if (change.has_area()) {
      subject = change.area().name();
    }
    std::cout << absl::StrFormat("%-18s counted=%d %s", kind, change.counted_items(), subject) << std::endl;
  }

  int Start(const ParsedArgs& args) {
    const std::string warehouse = args.Get("warehouse");
    if (warehouse.empty()) return Usage("start needs --warehouse W");
    v1::StartSessionRequest request;
    request.set_parent(WarehouseParent(warehouse));
    request.set_zone(args.Get("zone"));
    for (const auto& vehicle : args.GetAll("vehicle")) request.add_vehicle_ids(vehicle);
    grpc::ClientContext context;
    Prepare(&context);
    v1::StartSessionResponse response;
    const grpc::Status status = stub_->StartSession(&context, request, &response);
    if (!status.ok()) return Fail(status);
    if (json_) {
      std::cout << json{{"session", SessionJson(response.session())}}.dump() << "\n";
    } else {
      std::cout << "started " << response.session().name() << "\n";
    }
    return cli::kExitOk;
  }

  int End(const ParsedArgs& args) {
    v1::EndSessionRequest request;
    request.set_name(args.Get("session"));
    grpc::ClientContext context;
    Prepare(&context);
    v1::EndSessionResponse response;
    const grpc::Status status = stub_->EndSession(&context, request, &response);
    if (!status.ok()) return Fail(status);
    if (json_) {
      std::cout << json{{"session", SessionJson(response.session())}}.dump() << "\n";
    } else {
      std::cout << "ended " << response.session().name() << " with " << response.session().counted_items()
                << " counted item(s)\n";
    }
    return cli::kExitOk;
  }

  int Delete(const ParsedArgs& args) {
    v1::DeleteSessionRequest request;
    request.set_name(args.Get("session"));
    grpc::ClientContext context;
    Prepare(&context);
    v1::DeleteSessionResponse response;
    const grpc::Status status = stub_->DeleteSession(&context, request, &response);
    if (!status.ok()) return Fail(status);
    if (json_) {
      std::cout << json{{"deleted", request.name()}}.dump() << "\n";
    } else {
      std::cout << "deleted " << request.name() << "\n";
    }
    return cli::kExitOk;
  }

  cli::Endpoint endpoint_;
  double deadline_s_;
  bool json_;
  std::unique_ptr<v1::InventoryMappingService::Stub> stub_;
};

// The flags each subcommand takes, and which of them are required.
struct CommandSpec {
  std::set<std::string> value_flags;
  std::set<std::string> required;
};

const std::map<std::string, CommandSpec>& Commands() {
  static const auto* commands = new std::map<std::string, CommandSpec>{
      {"sessions", {{"warehouse"}, {}}},
      {"counts", {{"session", "group-by", "filter"}, {"session"}}},
      {"items", {{"session", "filter", "page-size"}, {"session"}}},
      {"discrepancies", {{"session", "expected"}, {"session"}}},
      {"import-expected", {{"warehouse", "file"}, {"warehouse", "file"}}},
      {"export", {{"session", "format", "out"}, {"session", "format"}}},
      {"render", {{"session", "out", "pixels-per-metre"}, {"session", "out"}}},
      {"watch", {{"session", "max_s"}, {"session"}}},
      {"start", {{"warehouse", "zone", "vehicle"}, {"warehouse"}}},
      {"end", {{"session"}, {"session"}}},
      {"delete", {{"session"}, {"session"}}},
  };
  return *commands;
}

int Main(int argc, char** argv) {
  const std::vector<std::string> words(argv + 1, argv + argc);
  auto global = cli::ParseArgs(words, {"address", "deadline_s"}, {"json", "help"}, /*stop_at_positional=*/true);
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
  // The global --json and --deadline_s are accepted after the subcommand too ("sessions --json").
  std::set<std::string> value_flags = spec->second.value_flags;
  value_flags.insert("deadline_s");
  auto args = cli::ParseArgs(rest, value_flags, {"json"}, /*stop_at_positional=*/false);
  if (!args.ok()) return Usage(absl::StrCat(command, ": ", args.status().message()));
  if (!args->positionals.empty()) return Usage(absl::StrCat(command, ": unexpected argument '", args->positionals[0], "'"));
  for (const auto& flag : spec->second.required) {
    if (args->Get(flag).empty()) return Usage(absl::StrCat(command, " needs --", flag));
  }
  const std::string address = global->Get("address");
  if (address.empty()) return Usage("--address HOST:PORT of rackscan-inventory-mapping is required");
  double deadline_s = kDefaultDeadlineS;
  const std::string deadline_text = args->Get("deadline_s", global->Get("deadline_s"));
  if (!deadline_text.empty()) {
    auto parsed = cli::ParsePositiveSeconds("deadline_s", deadline_text);
    if (!parsed.ok()) return Usage(std::string(parsed.status().message()));
    deadline_s = *parsed;
  }
  WmsClient client(address, deadline_s, global->Has("json") || args->Has("json"));
  return client.Run(command, *args);
}

}  // namespace
}  // namespace rackscan::wms

int main(int argc, char** argv) { return rackscan::wms::Main(argc, argv); }
