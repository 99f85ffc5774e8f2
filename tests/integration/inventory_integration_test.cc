// rackscan-inventory-mapping as a real binary on loopback, fed by rackscan-sim through rackscan-sensing:
// sessions, WMS queries with their error codes, the map render, a SIGKILL and a resume, and refusal of a
// foreign database file.

#include <signal.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <sqlite3.h>

#include "rackscan/v1/inventory_mapping.grpc.pb.h"
#include "tests/integration/test_process.h"

namespace rackscan::testing {
namespace {

using ::testing::HasSubstr;

auto In(int seconds) { return std::chrono::system_clock::now() + std::chrono::seconds(seconds); }

class InventoryIntegrationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = MakeTempDir("inventory");
    const char* data = std::getenv("RACKSCAN_SHARED_DATA_DIR");
    const std::string models = std::string(data != nullptr ? data : "../shared/data") + "/models/yolo-fastest-1.1-coco";
    // A real detector on the real model; it is not trained on cardboard boxes, so counts are not asserted here
    // (accuracy is the job of rackscan-eval inventory), only the service's behaviour.
    detector_ = "yolo:" + models + "/yolo-fastest-1.1.cfg:" + models + "/yolo-fastest-1.1.weights";
    auto sensing = ChildProcess::Start(BinaryPath("rackscan-sensing"),
                                       {"--listen", "127.0.0.1:0", "--ports_file", dir_ + "/sensing.ports"},
                                       dir_ + "/sensing.log");
    ASSERT_TRUE(sensing.ok());
    sensing_.emplace(std::move(*sensing));
    auto ports = WaitForPortsFile(dir_ + "/sensing.ports", std::chrono::seconds(20));
    ASSERT_TRUE(ports.ok());
    sensing_address_ = ports->grpc_address;
  }

  // `extra_config`: more lines of the options text.
  ServerPorts StartInventory(const std::string& listen = "127.0.0.1:0", const std::string& extra_config = "") {
    const std::string config = dir_ + "/inventory.pbtxt";
    std::ofstream(config) << "server { listen_address: \"" << listen << "\" ports_file: \"" << dir_
                          << "/inventory.ports\" shutdown_grace_s: 2 }\n"
                          << "sensing_address: \"" << sensing_address_ << "\"\n"
                          << "database_path: \"" << dir_ << "/inventory.db\"\n"
                          << "detector: \"" << detector_ << "\"\n"
                          << extra_config;
    std::remove((dir_ + "/inventory.ports").c_str());
    auto child = ChildProcess::Start(BinaryPath("rackscan-inventory-mapping"), {"--config", config},
                                     dir_ + "/inventory.log");
    EXPECT_TRUE(child.ok());
    inventory_.emplace(std::move(*child));
    auto ports = WaitForPortsFile(dir_ + "/inventory.ports", std::chrono::seconds(60));
    EXPECT_TRUE(ports.ok()) << ports.status();
    stub_ = v1::InventoryMappingService::NewStub(
        grpc::CreateChannel(ports->grpc_address, grpc::InsecureChannelCredentials()));
    return *ports;
  }

  // rackscan-sim drives the small warehouse's scripted route (seed 9) for `duration_s` simulated seconds at
  // twice real time, its frames going through sensing; the exit code, with its output in `output`.
  int DriveRoute(const std::string& duration_s, std::string* output) {
    return RunCommand(BinaryPath("rackscan-sim"), {"--sensing", sensing_address_, "--route", "--duration_s", duration_s,
                                                   "--speed_factor", "2", "--warehouse", "small", "--seed", "9"},
                      output);
  }

  // StartSession with a 10 s deadline; the session started goes to `session` when given.
  grpc::Status StartSession(const v1::StartSessionRequest& request, v1::Session* session = nullptr) {
    grpc::ClientContext context;
    context.set_deadline(In(10));
    v1::StartSessionResponse response;
    const grpc::Status status = stub_->StartSession(&context, request, &response);
    if (session != nullptr) *session = response.session();
    return status;
  }

  // StartSession of the whole of warehouses/test.
  grpc::Status StartWarehouseSession(v1::Session* session) {
    v1::StartSessionRequest request;
    request.set_parent("warehouses/test");
    return StartSession(request, session);
  }

  // DeleteSession with a 10 s deadline.
  grpc::Status DeleteSession(const std::string& name) {
    grpc::ClientContext context;
    context.set_deadline(In(10));
    v1::DeleteSessionRequest request;
    request.set_name(name);
    v1::DeleteSessionResponse response;
    return stub_->DeleteSession(&context, request, &response);
  }

  // GetSession with a 10 s deadline.
  grpc::Status GetSession(const std::string& name, v1::GetSessionResponse* response) {
    grpc::ClientContext context;
    context.set_deadline(In(10));
    v1::GetSessionRequest request;
    request.set_name(name);
    return stub_->GetSession(&context, request, response);
  }

  // Every item name of the session, over all pages; empty on any failure (the test then fails on its counts).
  std::vector<std::string> ItemNames(const std::string& session) {
    std::vector<std::string> names;
    v1::ListItemsRequest request;
    request.set_session(session);
    request.set_page_size(7);  // several pages
    do {
      grpc::ClientContext context;
      context.set_deadline(In(10));
      v1::ListItemsResponse response;
      const grpc::Status status = stub_->ListItems(&context, request, &response);
      EXPECT_TRUE(status.ok()) << status.error_message();
      if (!status.ok()) return {};
      for (const v1::Item& item : response.items()) names.push_back(item.name());
      request.set_page_token(response.next_page_token());
    } while (!request.page_token().empty());
    return names;
  }

  // Every uncertain area name of the session, over all pages.
  std::vector<std::string> UncertainAreaNames(const std::string& session) {
    std::vector<std::string> names;
    v1::ListUncertainAreasRequest request;
    request.set_session(session);
    request.set_page_size(7);
    do {
      grpc::ClientContext context;
      context.set_deadline(In(10));
      v1::ListUncertainAreasResponse response;
      const grpc::Status status = stub_->ListUncertainAreas(&context, request, &response);
      EXPECT_TRUE(status.ok()) << status.error_message();
      if (!status.ok()) return {};
      for (const v1::UncertainArea& area : response.areas()) names.push_back(area.name());
      request.set_page_token(response.next_page_token());
    } while (!request.page_token().empty());
    return names;
  }

  // CountItems' total of the session; -1 when the call fails.
  int64_t CountTotal(const std::string& session) {
    grpc::ClientContext context;
    context.set_deadline(In(10));
    v1::CountItemsRequest request;
    request.set_session(session);
    v1::CountItemsResponse response;
    const grpc::Status status = stub_->CountItems(&context, request, &response);
    EXPECT_TRUE(status.ok()) << status.error_message();
    return status.ok() ? static_cast<int64_t>(response.total()) : -1;
  }

  // Waits (up to 60 s) until the session's frames_mapped has stopped growing for a second: the pipeline has
  // mapped and stored every frame that came. Returns the count.
  uint64_t FramesMappedOnceIdle(const std::string& session) {
    uint64_t last = 0;
    int unchanged = 0;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (unchanged < 4 && std::chrono::steady_clock::now() < deadline) {
      v1::GetSessionResponse response;
      if (!GetSession(session, &response).ok()) return 0;
      unchanged = response.session().frames_mapped() == last ? unchanged + 1 : 0;
      last = response.session().frames_mapped();
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
    return last;
  }

  std::string dir_;
  std::string detector_;
  std::string sensing_address_;
  std::optional<ChildProcess> sensing_;
  std::optional<ChildProcess> inventory_;
  std::unique_ptr<v1::InventoryMappingService::Stub> stub_;
};

TEST_F(InventoryIntegrationTest, SessionsQueriesErrorsKillAndResume) {
  detector_ = "builtin";  // it counts boxes in the simulator's warehouse, so the resume has a map to keep
  const ServerPorts first = StartInventory();
  v1::Session session;
  {
    v1::StartSessionRequest request;
    request.set_parent("warehouses/test");
    request.add_vehicle_ids("agv-1");
    ASSERT_TRUE(StartSession(request, &session).ok());
    EXPECT_EQ(session.state(), v1::SESSION_STATE_OPEN);
    EXPECT_THAT(session.name(), HasSubstr("warehouses/test/sessions/"));
  }
  {
    // A second session, even of another zone, would take the frames from the first while it stays open.
    v1::StartSessionRequest request;
    request.set_parent("warehouses/test");
    request.set_zone("B");
    const grpc::Status status = StartSession(request);
    EXPECT_EQ(status.error_code(), grpc::FAILED_PRECONDITION);
    EXPECT_THAT(status.error_message(), HasSubstr(session.name()));
  }
  {
    // A malformed one is told what is wrong with it, not to end the open session first; a vehicle id that
    // sensing would never admit is malformed.
    v1::StartSessionRequest request;
    request.set_parent("warehouses/test");
    request.add_vehicle_ids("AGV_1");
    const grpc::Status status = StartSession(request);
    EXPECT_EQ(status.error_code(), grpc::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(), HasSubstr("'AGV_1' must be 1..63 lowercase letters"));
  }
  // The simulator drives its route and its frames go through sensing into the pipeline.
  std::string output;
  ASSERT_EQ(DriveRoute("8", &output), 0) << output;
  // At twice real time the simulator's stamps (its start on the wall clock plus simulated time) end 4 s ahead
  // of the wall clock; a second drive sooner would start behind them, and sensing would refuse its frames.
  const auto stamps_caught_up = std::chrono::steady_clock::now() + std::chrono::milliseconds(4500);
  ASSERT_GT(FramesMappedOnceIdle(session.name()), 0u);
  const int64_t counted_before_kill = CountTotal(session.name());
  const std::vector<std::string> items_before_kill = ItemNames(session.name());
  const std::vector<std::string> areas_before_kill = UncertainAreaNames(session.name());
  ASSERT_GT(counted_before_kill, 0) << "the builtin detector counted nothing in 8 s of the route";
  EXPECT_EQ(items_before_kill.size(), static_cast<size_t>(counted_before_kill));
  {
    grpc::ClientContext context;
    context.set_deadline(In(10));
    v1::CountItemsRequest request;
    request.set_session(session.name());
    request.set_group_by(v1::GROUP_BY_RACK);
    v1::CountItemsResponse response;
    ASSERT_TRUE(stub_->CountItems(&context, request, &response).ok());
    EXPECT_EQ(static_cast<int64_t>(response.total()), counted_before_kill);
    uint64_t summed = 0;
    for (const v1::ItemCount& count : response.counts()) summed += count.count();
    EXPECT_EQ(static_cast<int64_t>(summed), counted_before_kill);  // the groups add up to the total
  }
  {
    // The session reports its progress: frames mapped; no layout was imported, so no face coverage.
    v1::GetSessionResponse response;
    ASSERT_TRUE(GetSession(session.name(), &response).ok());
    EXPECT_GT(response.session().frames_mapped(), 0u);
    EXPECT_EQ(response.session().face_coverage(), 0.0);
  }
  // Bad requests get the right codes, with messages that say what is wrong, and the service keeps serving.
  {
    v1::GetSessionResponse response;
    const grpc::Status status = GetSession("warehouses/test/sessions/nope", &response);
    EXPECT_EQ(status.error_code(), grpc::NOT_FOUND);
    EXPECT_THAT(status.error_message(), HasSubstr("session 'warehouses/test/sessions/nope' does not exist"));
  }
  {
    // Watching a session that does not exist is NOT_FOUND at once, not a stream that never says anything.
    grpc::ClientContext context;
    context.set_deadline(In(10));
    v1::WatchInventoryRequest request;
    request.set_session("warehouses/test/sessions/nope");
    std::unique_ptr<grpc::ClientReader<v1::WatchInventoryResponse>> watch = stub_->WatchInventory(&context, request);
    v1::WatchInventoryResponse change;
    EXPECT_FALSE(watch->Read(&change));
    const grpc::Status status = watch->Finish();
    EXPECT_EQ(status.error_code(), grpc::NOT_FOUND);
    EXPECT_THAT(status.error_message(), HasSubstr("session 'warehouses/test/sessions/nope' does not exist"));
  }
  {
    // A group_by outside the enum (a newer client's, say) is refused, naming the groupings there are, not
    // counted as some other grouping.
    grpc::ClientContext context;
    context.set_deadline(In(10));
    v1::CountItemsRequest request;
    request.set_session(session.name());
    request.set_group_by(static_cast<v1::GroupBy>(99));
    v1::CountItemsResponse response;
    const grpc::Status status = stub_->CountItems(&context, request, &response);
    EXPECT_EQ(status.error_code(), grpc::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(), HasSubstr("group_by must be NONE, ZONE, RACK or LOCATION"));
  }
  {
    // So is an export format outside the enum: it is not exported as CSV.
    grpc::ClientContext context;
    context.set_deadline(In(10));
    v1::ExportSessionRequest request;
    request.set_session(session.name());
    request.set_format(static_cast<v1::ExportFormat>(99));
    v1::ExportSessionResponse response;
    const grpc::Status status = stub_->ExportSession(&context, request, &response);
    EXPECT_EQ(status.error_code(), grpc::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(), HasSubstr("format must be CSV or JSON"));
    EXPECT_TRUE(response.content().empty());
  }
  // A scale outside [1, 200] pixels per metre, below or above, is refused with the range and the value given.
  // This is the service's own check, sent here directly: rackscan-wms refuses only a scale that is not positive.
  for (const auto& [pixels_per_metre, named] :
       {std::pair<double, std::string>{0.5, "got 0.5"}, {500.0, "got 500"}}) {
    grpc::ClientContext context;
    context.set_deadline(In(10));
    v1::RenderMapRequest request;
    request.set_session(session.name());
    request.set_pixels_per_metre(pixels_per_metre);
    v1::RenderMapResponse response;
    const grpc::Status status = stub_->RenderMap(&context, request, &response);
    EXPECT_EQ(status.error_code(), grpc::INVALID_ARGUMENT) << pixels_per_metre;
    EXPECT_THAT(status.error_message(), HasSubstr("pixels_per_metre must be in [1, 200]"));
    EXPECT_THAT(status.error_message(), HasSubstr(named));
    EXPECT_TRUE(response.png().empty());
  }
  // None of the refused requests changed what is stored.
  EXPECT_EQ(CountTotal(session.name()), counted_before_kill);
  {
    grpc::ClientContext context;
    context.set_deadline(In(10));
    v1::CountItemsRequest request;
    request.set_session(session.name());
    request.set_filter("colour=red");
    v1::CountItemsResponse response;
    const grpc::Status status = stub_->CountItems(&context, request, &response);
    EXPECT_EQ(status.error_code(), grpc::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(), HasSubstr("colour"));
  }
  {
    grpc::ClientContext context;
    context.set_deadline(In(10));
    v1::ListItemsRequest request;
    request.set_session(session.name());
    request.set_page_size(1000000);
    v1::ListItemsResponse response;
    const grpc::Status status = stub_->ListItems(&context, request, &response);
    EXPECT_EQ(status.error_code(), grpc::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(), HasSubstr("page_size 1000000 is out of range"));
  }
  {
    grpc::ClientContext context;
    context.set_deadline(In(10));
    v1::RenderMapRequest request;
    request.set_session(session.name());
    v1::RenderMapResponse response;
    ASSERT_TRUE(stub_->RenderMap(&context, request, &response).ok());
    const std::vector<uchar> bytes(response.png().begin(), response.png().end());
    const cv::Mat png = cv::imdecode(bytes, cv::IMREAD_COLOR);
    EXPECT_FALSE(png.empty());
  }
  {
    grpc::ClientContext context;
    context.set_deadline(In(10));
    v1::ExportSessionRequest request;
    request.set_session(session.name());
    request.set_format(v1::EXPORT_FORMAT_CSV);
    v1::ExportSessionResponse response;
    ASSERT_TRUE(stub_->ExportSession(&context, request, &response).ok());
    EXPECT_EQ(response.mime_type(), "text/csv");
    // One line per item and one per uncertain area, after the header.
    std::istringstream csv(response.content());
    int64_t item_lines = 0;
    size_t area_lines = 0;
    for (std::string line; std::getline(csv, line);) {
      if (line.rfind("item,", 0) == 0) ++item_lines;
      if (line.rfind("uncertain_", 0) == 0) ++area_lines;
    }
    EXPECT_EQ(item_lines, counted_before_kill) << response.content();
    EXPECT_EQ(area_lines, areas_before_kill.size()) << response.content();
  }

  // SIGKILL, then a restart on the same database resumes the open session.
  inventory_->Signal(SIGKILL);
  ASSERT_TRUE(inventory_->WaitForExit(std::chrono::seconds(10)).has_value());
  StartInventory();
  {
    v1::GetSessionResponse response;
    ASSERT_TRUE(GetSession(session.name(), &response).ok());
    EXPECT_EQ(response.session().state(), v1::SESSION_STATE_OPEN);
    EXPECT_EQ(static_cast<int64_t>(response.session().counted_items()), counted_before_kill);
    EXPECT_EQ(response.session().uncertain_areas(), areas_before_kill.size());
  }
  // Nothing that was stored before the kill is lost.
  EXPECT_EQ(CountTotal(session.name()), counted_before_kill);
  EXPECT_EQ(ItemNames(session.name()), items_before_kill);
  EXPECT_EQ(UncertainAreaNames(session.name()), areas_before_kill);
  // The resumed map goes on where it stopped: items counted from now on get ids of their own, so none
  // overwrites an item stored before the kill.
  std::this_thread::sleep_until(stamps_caught_up);
  ASSERT_EQ(DriveRoute("8", &output), 0) << output;
  FramesMappedOnceIdle(session.name());
  const auto id_of = [](const std::string& name) -> int64_t { return std::stoll(name.substr(name.rfind('/') + 1)); };
  int64_t largest_id_before_kill = 0;
  for (const std::string& name : items_before_kill) largest_id_before_kill = std::max(largest_id_before_kill, id_of(name));
  const std::set<std::string> before(items_before_kill.begin(), items_before_kill.end());
  const std::vector<std::string> items_after_resume = ItemNames(session.name());
  // The same stretch of the route again: a map restored from the store merges what it sees into the items it
  // has (12 before and 12 after, when this was written); a map started empty would count them all again.
  EXPECT_LE(items_after_resume.size(), items_before_kill.size() + items_before_kill.size() / 4);
  for (const std::string& name : items_after_resume) {
    if (before.count(name) == 0) {
      EXPECT_GT(id_of(name), largest_id_before_kill) << name;
    }
  }
  {
    // An open session is not deleted, and keeps its items.
    const grpc::Status refused = DeleteSession(session.name());
    EXPECT_EQ(refused.error_code(), grpc::FAILED_PRECONDITION);
    EXPECT_THAT(refused.error_message(), HasSubstr("end it before deleting it"));
    EXPECT_GE(CountTotal(session.name()), counted_before_kill);
  }
  // A watcher of the session sees it end, and its stream finishes.
  bool watcher_saw_the_end = false;
  grpc::Status watch_status;
  grpc::ClientContext watch_context;
  watch_context.set_deadline(In(30));
  v1::WatchInventoryRequest watch_request;
  watch_request.set_session(session.name());
  std::unique_ptr<grpc::ClientReader<v1::WatchInventoryResponse>> watch =
      stub_->WatchInventory(&watch_context, watch_request);
  watch->WaitForInitialMetadata();  // the watcher is registered once the server has sent its metadata
  std::thread watcher([&] {
    v1::WatchInventoryResponse change;
    while (watch->Read(&change)) {
      if (change.change() == v1::INVENTORY_CHANGE_SESSION_ENDED) watcher_saw_the_end = true;
    }
    watch_status = watch->Finish();
  });
  {
    grpc::ClientContext context;
    context.set_deadline(In(10));
    v1::EndSessionRequest request;
    request.set_name(session.name());
    v1::EndSessionResponse response;
    ASSERT_TRUE(stub_->EndSession(&context, request, &response).ok());
    EXPECT_EQ(response.session().state(), v1::SESSION_STATE_ENDED);
  }
  watcher.join();
  EXPECT_TRUE(watcher_saw_the_end);
  EXPECT_TRUE(watch_status.ok()) << watch_status.error_message();
  {
    // Watching an ended session is refused.
    grpc::ClientContext context;
    context.set_deadline(In(10));
    std::unique_ptr<grpc::ClientReader<v1::WatchInventoryResponse>> late = stub_->WatchInventory(&context, watch_request);
    v1::WatchInventoryResponse change;
    EXPECT_FALSE(late->Read(&change));
    const grpc::Status status = late->Finish();
    EXPECT_EQ(status.error_code(), grpc::FAILED_PRECONDITION);
    EXPECT_THAT(status.error_message(), HasSubstr(session.name() + " has ended; nothing to watch"));
  }
  {
    // So is streaming its uncertain areas (it used to stay open until the client's deadline).
    grpc::ClientContext context;
    context.set_deadline(In(10));
    v1::StreamUncertainAreasRequest request;
    request.set_session(session.name());
    std::unique_ptr<grpc::ClientReader<v1::StreamUncertainAreasResponse>> areas =
        stub_->StreamUncertainAreas(&context, request);
    v1::StreamUncertainAreasResponse response;
    EXPECT_FALSE(areas->Read(&response));
    const grpc::Status status = areas->Finish();
    EXPECT_EQ(status.error_code(), grpc::FAILED_PRECONDITION);
    EXPECT_THAT(status.error_message(), HasSubstr(session.name() + " has ended; its uncertain areas no longer change"));
  }
  {
    grpc::ClientContext context;
    context.set_deadline(In(10));
    v1::EndSessionRequest request;
    request.set_name(session.name());
    v1::EndSessionResponse response;
    const grpc::Status status = stub_->EndSession(&context, request, &response);
    EXPECT_EQ(status.error_code(), grpc::FAILED_PRECONDITION);
    EXPECT_THAT(status.error_message(), HasSubstr("session '" + session.name() + "' has already ended"));
  }
  {
    // The ended session is deleted with what was stored for it; then it is unknown.
    ASSERT_TRUE(DeleteSession(session.name()).ok());
    v1::GetSessionResponse response;
    EXPECT_EQ(GetSession(session.name(), &response).error_code(), grpc::NOT_FOUND);
    EXPECT_EQ(DeleteSession(session.name()).error_code(), grpc::NOT_FOUND);
    grpc::ClientContext context;
    context.set_deadline(In(10));
    v1::CountItemsRequest request;
    request.set_session(session.name());
    v1::CountItemsResponse counts;
    EXPECT_EQ(stub_->CountItems(&context, request, &counts).error_code(), grpc::NOT_FOUND);
  }
  inventory_->Signal(SIGTERM);
  EXPECT_EQ(inventory_->WaitForExit(std::chrono::seconds(15)).value_or(-1), 0);
  (void)first;
}

// With the simulator's layout imported and the builtin detector, the items a watcher is told of carry the
// location the store gives them (until 2026-12-25 every watched item's location code was empty).
TEST_F(InventoryIntegrationTest, WatchedItemsCarryTheirLayoutLocation) {
  std::string output;
  ASSERT_EQ(RunCommand(BinaryPath("rackscan-sim"), {"--sensing", sensing_address_, "--duration_s", "0.1",
                                                    "--warehouse", "small", "--seed", "9", "--layout_out",
                                                    dir_ + "/layout.json"},
                       &output),
            0)
      << output;
  detector_ = "builtin";
  StartInventory("127.0.0.1:0", "layout_path: \"" + dir_ + "/layout.json\"\nlayout_warehouse: \"warehouses/test\"\n");
  v1::Session session;
  ASSERT_TRUE(StartWarehouseSession(&session).ok());
  int item_changes = 0;
  int located_item_changes = 0;
  grpc::ClientContext watch_context;
  watch_context.set_deadline(In(60));
  v1::WatchInventoryRequest watch_request;
  watch_request.set_session(session.name());
  std::unique_ptr<grpc::ClientReader<v1::WatchInventoryResponse>> watch =
      stub_->WatchInventory(&watch_context, watch_request);
  watch->WaitForInitialMetadata();
  std::thread watcher([&] {
    v1::WatchInventoryResponse change;
    while (watch->Read(&change)) {
      if (change.change() != v1::INVENTORY_CHANGE_ITEM_ADDED && change.change() != v1::INVENTORY_CHANGE_ITEM_UPDATED) {
        continue;
      }
      ++item_changes;
      if (!change.item().location_code().empty()) ++located_item_changes;
    }
    (void)watch->Finish();
  });
  ASSERT_EQ(DriveRoute("8", &output), 0) << output;
  {
    grpc::ClientContext context;
    context.set_deadline(In(20));
    v1::EndSessionRequest request;
    request.set_name(session.name());
    v1::EndSessionResponse response;
    ASSERT_TRUE(stub_->EndSession(&context, request, &response).ok());
  }
  watcher.join();
  EXPECT_GT(item_changes, 0) << "the builtin detector counted nothing in 8 s of the route";
  EXPECT_GT(located_item_changes, 0) << "of " << item_changes << " watched item changes";
  inventory_->Signal(SIGTERM);
  EXPECT_EQ(inventory_->WaitForExit(std::chrono::seconds(15)).value_or(-1), 0);
}

// Streams that the shutdown ends say so: UNAVAILABLE, not OK, since the watched session is still open. Until
// 2026-12-25 both ended OK, and `rackscan-wms watch` exited 0 as if the session had ended.
TEST_F(InventoryIntegrationTest, StreamsEndedByTheShutdownAreUnavailable) {
  StartInventory();
  v1::Session session;
  ASSERT_TRUE(StartWarehouseSession(&session).ok());
  grpc::ClientContext watch_context;
  watch_context.set_deadline(In(30));
  v1::WatchInventoryRequest watch_request;
  watch_request.set_session(session.name());
  std::unique_ptr<grpc::ClientReader<v1::WatchInventoryResponse>> watch =
      stub_->WatchInventory(&watch_context, watch_request);
  watch->WaitForInitialMetadata();
  grpc::ClientContext areas_context;
  areas_context.set_deadline(In(30));
  v1::StreamUncertainAreasRequest areas_request;
  areas_request.set_session(session.name());
  std::unique_ptr<grpc::ClientReader<v1::StreamUncertainAreasResponse>> areas =
      stub_->StreamUncertainAreas(&areas_context, areas_request);
  v1::StreamUncertainAreasResponse first_areas;
  ASSERT_TRUE(areas->Read(&first_areas));  // the stream is live: it sends the current areas first
  inventory_->Signal(SIGTERM);
  v1::WatchInventoryResponse change;
  while (watch->Read(&change)) {
  }
  const grpc::Status watch_status = watch->Finish();
  EXPECT_EQ(watch_status.error_code(), grpc::UNAVAILABLE);
  EXPECT_THAT(watch_status.error_message(), HasSubstr("shutting down"));
  while (areas->Read(&first_areas)) {
  }
  const grpc::Status areas_status = areas->Finish();
  EXPECT_EQ(areas_status.error_code(), grpc::UNAVAILABLE);
  EXPECT_THAT(areas_status.error_message(), HasSubstr("shutting down"));
  EXPECT_EQ(inventory_->WaitForExit(std::chrono::seconds(15)).value_or(-1), 0);
}

// Runs `sql` on the database file through a connection of the test's own, as another program would.
bool RunSql(const std::string& database, const std::string& sql, std::string* error) {
  sqlite3* db = nullptr;
  bool ok = sqlite3_open_v2(database.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr) == SQLITE_OK;
  if (ok) {
    sqlite3_busy_timeout(db, 5000);
    char* message = nullptr;
    ok = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &message) == SQLITE_OK;
    if (message != nullptr) *error = message;
    sqlite3_free(message);
  }
  sqlite3_close(db);
  return ok;
}

// A stream of the uncertain areas whose reads of the store keep failing retries with a backoff and logs a line
// now and then, and it sends the areas again once the store reads again. Until 2026-12-25 it retried at once,
// for ever: a core spun and the log grew by tens of thousands of lines a second (found in review).
TEST_F(InventoryIntegrationTest, UncertainAreasStreamBacksOffWhileTheStoreCannotBeRead) {
  detector_ = "builtin";
  StartInventory();
  v1::Session session;
  ASSERT_TRUE(StartWarehouseSession(&session).ok());
  grpc::ClientContext context;
  context.set_deadline(In(60));
  v1::StreamUncertainAreasRequest request;  // no session: the active one's, as navigation asks
  std::unique_ptr<grpc::ClientReader<v1::StreamUncertainAreasResponse>> areas =
      stub_->StreamUncertainAreas(&context, request);
  v1::StreamUncertainAreasResponse response;
  ASSERT_TRUE(areas->Read(&response));
  std::string error;
  ASSERT_TRUE(RunSql(dir_ + "/inventory.db", "ALTER TABLE uncertain_areas RENAME TO hidden_uncertain_areas", &error))
      << error;
  std::string output;
  (void)DriveRoute("0.5", &output);  // frames change the map, so the stream reads the areas again
  std::this_thread::sleep_for(std::chrono::seconds(3));  // the time over which the failures are counted
  const auto log_lines_with = [&](const std::string& text) {
    std::ifstream log(dir_ + "/inventory.log");
    int lines = 0;
    for (std::string line; std::getline(log, line);) lines += line.find(text) != std::string::npos ? 1 : 0;
    return lines;
  };
  const int failure_lines = log_lines_with("cannot read the uncertain areas");
  EXPECT_GE(failure_lines, 1);
  EXPECT_LE(failure_lines, 3);
  ASSERT_TRUE(RunSql(dir_ + "/inventory.db", "ALTER TABLE hidden_uncertain_areas RENAME TO uncertain_areas", &error))
      << error;
  EXPECT_TRUE(areas->Read(&response));  // the next retry reads, and sends
  context.TryCancel();
  (void)areas->Finish();
  inventory_->Signal(SIGTERM);
  EXPECT_EQ(inventory_->WaitForExit(std::chrono::seconds(15)).value_or(-1), 0);
}

TEST_F(InventoryIntegrationTest, RefusesAForeignDatabaseWithoutTouchingIt) {
  const std::string database = dir_ + "/inventory.db";
  std::ofstream(database) << "this is somebody else's file, not a database";
  const std::string before = "this is somebody else's file, not a database";
  const std::string config = dir_ + "/foreign.pbtxt";
  std::ofstream(config) << "database_path: \"" << database << "\"\ndetector: \"" << detector_ << "\"\n";
  std::string output;
  EXPECT_NE(RunCommand(BinaryPath("rackscan-inventory-mapping"), {"--config", config}, &output), 0);
  EXPECT_THAT(output, HasSubstr(database));
  std::ifstream file(database);
  std::string after((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
  EXPECT_EQ(after, before);
}

}  // namespace
}  // namespace rackscan::testing
