// Benchmarks of the inventory store on a file in a temporary directory:
//  - BM_CountItemsUnderConcurrentClients/<query>/<clients>: one session with 100k counted items in a
//    30k-location layout (10 zones x 50 racks x 60 locations); each benchmark iteration starts 1 or 32 client
//    threads that each run the query's queries_per_client CountItems calls; the counters report the latency
//    percentiles over every call (p99_us is the figure the goal is about, at 32 clients).
//  - BM_ApplyFrameBatch: one frame batch (20 item upserts, half new and half updates, 4 uncertain-area upserts
//    and 2 deletes, 1 pose sample) per iteration, on a second session of the same file.
// Seeded (kSeed), so every run stores the same data.

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "benchmark/benchmark.h"
#include "services/inventory_mapping/store/inventory_store.h"

namespace rackscan::inventory {
namespace {

constexpr uint32_t kSeed = 20261212;
constexpr int kZones = 10;
constexpr int kRacksPerZone = 50;
constexpr int kLocationsPerRack = 60;
constexpr int kStoredItems = 100000;
constexpr int kItemsPerLoadBatch = 1000;
constexpr int kClients = 32;
constexpr double kLocationSizeM = 1.5;
constexpr double kRackPitchM = 3.0;
constexpr char kWarehouse[] = "warehouses/bench";

Cuboid Box(const Eigen::Vector3d& center, const Eigen::Vector3d& size) {
  Cuboid cuboid;
  cuboid.center_m = center;
  cuboid.size_m = size;
  return cuboid;
}

// A store with one session of kStoredItems items, built once per process.
struct Fixture {
  std::string dir;
  std::unique_ptr<InventoryStore> store;
  std::string counted_session;
  std::string write_session;
  std::vector<LayoutLocation> locations;
  double load_seconds = 0.0;
};

Fixture& SharedFixture() {
  static Fixture* fixture = [] {
    auto* f = new Fixture;
    std::string pattern = "/tmp/inventory_store_benchmark_XXXXXX";
    if (mkdtemp(pattern.data()) == nullptr) std::abort();
    f->dir = pattern;
    // The 100k-item database is about 40 MB; it goes when the benchmark exits (the open store's files are
    // unlinked under it, which SQLite tolerates at exit).
    std::atexit([] {
      std::error_code ignored;
      std::filesystem::remove_all(SharedFixture().dir, ignored);
    });
    InventoryStoreOptions options;
    // RACKSCAN_BENCH_READERS overrides the number of read-only connections (default: the store's default).
    if (const char* readers = std::getenv("RACKSCAN_BENCH_READERS")) options.reader_connections = std::atoi(readers);
    fprintf(stderr, "reader_connections=%d\n", options.reader_connections);
    absl::StatusOr<std::unique_ptr<InventoryStore>> store = InventoryStore::Open(f->dir + "/bench.db", options);
    if (!store.ok()) {
      fprintf(stderr, "%s\n", std::string(store.status().message()).c_str());
      std::abort();
    }
    f->store = std::move(*store);
    WarehouseLayout layout;
    for (int z = 0; z < kZones; ++z) {
      const std::string zone(1, static_cast<char>('A' + z));
      for (int r = 0; r < kRacksPerZone; ++r) {
        const std::string rack = absl::StrFormat("%s-%02d", zone, r);
        for (int k = 0; k < kLocationsPerRack; ++k) {
          const Eigen::Vector3d center((k + 0.5) * kLocationSizeM, ((z * kRacksPerZone + r) + 0.5) * kRackPitchM, 1.0);
          layout.locations.push_back({absl::StrFormat("%s-%02d", rack, k), rack, zone,
                                      Box(center, Eigen::Vector3d(kLocationSizeM, kLocationSizeM, 2.0))});
        }
      }
    }
    f->locations = layout.locations;
    if (!f->store->ImportLayout(kWarehouse, layout).ok()) std::abort();
    f->counted_session = f->store->StartSession(kWarehouse, "", {"agv-1"})->name;
    f->write_session = f->store->StartSession(kWarehouse, "Z", {"agv-2"})->name;
    std::mt19937 random(kSeed);
    std::uniform_real_distribution<double> confidence(0.5, 1.0);
    std::uniform_int_distribution<size_t> pick(0, f->locations.size() - 1);
    const auto start = std::chrono::steady_clock::now();
    for (int first = 0; first < kStoredItems; first += kItemsPerLoadBatch) {
      FrameBatch batch;
      for (int id = first; id < first + kItemsPerLoadBatch; ++id) {
        ItemRecord item;
        item.object_id = id;
        item.cuboid = Box(f->locations[pick(random)].cuboid.center_m, Eigen::Vector3d(0.8, 0.6, 0.5));
        item.confidence = confidence(random);
        item.observations = 2;
        item.first_seen = item.last_seen = absl::FromUnixSeconds(id);
        item.vehicle_id = "agv-1";
        batch.upsert_items.push_back(item);
      }
      if (!f->store->ApplyFrameBatch(f->counted_session, batch).ok()) std::abort();
    }
    f->load_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    fprintf(stderr, "loaded %d items in %.2f s (%.0f items/s in batches of %d)\n", kStoredItems, f->load_seconds,
            kStoredItems / f->load_seconds, kItemsPerLoadBatch);
    return f;
  }();
  return *fixture;
}

struct Query {
  const char* label;
  GroupBy group_by;
  const char* filter;
  int queries_per_client;  // fewer for the answers of hundreds of groups, to keep the run short
};

const Query kQueries[] = {
    {"total", GroupBy::kNone, "", 100},
    {"by_zone", GroupBy::kZone, "", 100},
    {"by_rack_in_zone", GroupBy::kRack, "zone=C", 100},
    {"by_location_in_rack", GroupBy::kLocation, "rack=C-07", 100},
    {"total_location_prefix", GroupBy::kNone, "location=C-07-1*", 100},
    {"by_rack_all_500", GroupBy::kRack, "", 20},
    {"by_zone_min_confidence", GroupBy::kZone, "min_confidence=0.9", 100},
    {"rack_and_min_confidence", GroupBy::kNone, "rack=C-07 AND min_confidence=0.9", 100},
    {"by_rack_in_zone_min_confidence", GroupBy::kRack, "zone=C AND min_confidence=0.9", 100},
    // Thresholds inside a band: the band counts and the band's items above the threshold.
    {"by_zone_min_confidence_in_band", GroupBy::kZone, "min_confidence=0.905", 100},
    {"rack_and_min_confidence_in_band", GroupBy::kNone, "rack=C-07 AND min_confidence=0.905", 100},
};

void BM_CountItemsUnderConcurrentClients(benchmark::State& state) {
  Fixture& f = SharedFixture();
  const Query& query = kQueries[state.range(0)];
  const int clients = static_cast<int>(state.range(1));
  state.SetLabel(absl::StrCat(query.label, " clients=", clients));
  std::vector<double> latencies_us;
  uint64_t last_total = 0;
  bool failed = false;
  for (auto _ : state) {
    std::mutex mutex;
    std::vector<std::thread> client_threads;
    for (int c = 0; c < clients; ++c) {
      client_threads.emplace_back([&] {
        std::vector<double> mine;
        mine.reserve(query.queries_per_client);
        uint64_t total = 0;
        bool ok = true;
        for (int q = 0; q < query.queries_per_client; ++q) {
          const auto start = std::chrono::steady_clock::now();
          absl::StatusOr<CountResult> result = f.store->CountItems(f.counted_session, query.group_by, query.filter);
          mine.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count());
          if (!result.ok()) ok = false;
          else total = result->total;
        }
        std::lock_guard<std::mutex> lock(mutex);
        latencies_us.insert(latencies_us.end(), mine.begin(), mine.end());
        last_total = total;
        failed = failed || !ok;
      });
    }
    for (std::thread& client : client_threads) client.join();
  }
  if (failed) {
    state.SkipWithError("CountItems failed");
    return;
  }
  std::sort(latencies_us.begin(), latencies_us.end());
  auto percentile = [&](double p) {
    return latencies_us[std::min(latencies_us.size() - 1, static_cast<size_t>(p * latencies_us.size()))];
  };
  state.counters["p50_us"] = percentile(0.50);
  state.counters["p99_us"] = percentile(0.99);
  state.counters["max_us"] = latencies_us.back();
  state.counters["queries"] = static_cast<double>(latencies_us.size());
  state.counters["qps"] = benchmark::Counter(static_cast<double>(latencies_us.size()), benchmark::Counter::kIsRate);
  state.counters["total"] = static_cast<double>(last_total);
}
BENCHMARK(BM_CountItemsUnderConcurrentClients)
    ->ArgsProduct({benchmark::CreateDenseRange(0, static_cast<int>(std::size(kQueries)) - 1, 1), {1, kClients}})
    ->Iterations(1)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

void BM_ApplyFrameBatch(benchmark::State& state) {
  Fixture& f = SharedFixture();
  constexpr int kItemsPerBatch = 20;
  constexpr int kAreasPerBatch = 4;
  std::mt19937 random(kSeed + 1);
  std::uniform_int_distribution<size_t> pick(0, f.locations.size() - 1);
  int64_t next_id = 0;
  int64_t next_area = -1;
  int64_t frame = 0;
  for (auto _ : state) {
    FrameBatch batch;
    for (int i = 0; i < kItemsPerBatch; ++i) {
      ItemRecord item;
      // Half new objects, half updates of recent ones (the map creator merging observations).
      item.object_id = (i % 2 == 0 || next_id < kItemsPerBatch) ? next_id++ : next_id - 1 - i;
      item.cuboid = Box(f.locations[pick(random)].cuboid.center_m, Eigen::Vector3d(0.8, 0.6, 0.5));
      item.confidence = 0.9;
      item.observations = 3;
      item.first_seen = item.last_seen = absl::FromUnixMillis(frame);
      item.vehicle_id = "agv-2";
      batch.upsert_items.push_back(item);
    }
    for (int i = 0; i < kAreasPerBatch; ++i) {
      UncertainAreaRecord area;
      area.area_id = next_area--;
      area.cuboid = Box(Eigen::Vector3d(1, 1, 1), Eigen::Vector3d(1, 1, 1));
      batch.upsert_uncertain_areas.push_back(area);
    }
    batch.delete_uncertain_area_ids = {next_area + kAreasPerBatch + 1, next_area + kAreasPerBatch + 2};
    batch.poses = {PoseSample{"agv-2", absl::FromUnixMillis(frame), Pose2{0.01 * frame, 0.0, 0.0}}};
    ++frame;
    if (!f.store->ApplyFrameBatch(f.write_session, batch).ok()) {
      state.SkipWithError("ApplyFrameBatch failed");
      return;
    }
  }
  state.SetItemsProcessed(state.iterations() * kItemsPerBatch);
  state.counters["batches_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()),
                                                       benchmark::Counter::kIsRate);
  state.counters["load_items_per_s_1000_batches"] = kStoredItems / f.load_seconds;
}
BENCHMARK(BM_ApplyFrameBatch)->UseRealTime()->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace rackscan::inventory
