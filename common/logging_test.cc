#include "common/logging.h"

#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace rackscan {
namespace {

TEST(EveryNthEventTest, CountsEveryEventAndLogsTheFirstThenEveryNth) {
  EveryNthEvent every_three(3);
  std::vector<uint64_t> logged;
  for (int i = 0; i < 7; ++i) {
    uint64_t n = 0;
    if (every_three.Count(&n)) logged.push_back(n);
  }
  EXPECT_EQ(logged, (std::vector<uint64_t>{1, 4, 7}));
}

TEST(EveryNthEventTest, ManyThreadsLogExactlyOncePerNEvents) {
  EveryNthEvent every_hundred(100);
  std::atomic<int> logged{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < 2500; ++i) {
        uint64_t n = 0;
        if (every_hundred.Count(&n)) ++logged;
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  EXPECT_EQ(logged, 100);  // events 1, 101, ..., 9901 of 10000
}

}  // namespace
}  // namespace rackscan
