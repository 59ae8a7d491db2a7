// WorkerPool (fork-join for one swarm decision) and swarm_probabilities over it.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <thread>
#include <vector>

#include "hetuav/model/random.hpp"
#include "hetuav/policy/actor.hpp"
#include "hetuav/policy/observation.hpp"
#include "hetuav/runtime/worker_pool.hpp"

namespace {

using namespace hetuav;

TEST(WorkerPool, RunsEveryIndexExactlyOnce) {
  for (int threads : {1, 2, 4}) {
    WorkerPool pool(threads);
    EXPECT_EQ(pool.threads(), threads);
    for (int n : {0, 1, 2, 7, 1000}) {
      std::vector<std::atomic<int>> hits(static_cast<std::size_t>(n));
      pool.run(n, [&](int i) { hits[static_cast<std::size_t>(i)]++; });
      for (int i = 0; i < n; ++i)
        ASSERT_EQ(hits[static_cast<std::size_t>(i)].load(), 1)
            << "threads " << threads << " n " << n << " i " << i;
    }
  }
}

TEST(WorkerPool, HelpersRunAtTheSameTimeAsTheCaller) {
  // Two indices that each wait (bounded) until both are in flight: only a pool whose helper
  // takes the second index while the caller runs the first sees both at once.
  WorkerPool pool(2);
  std::atomic<int> in_flight{0}, saw_both{0};
  pool.run(2, [&](int) {
    in_flight++;
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (in_flight.load() < 2 && std::chrono::steady_clock::now() < until)
      std::this_thread::yield();
    if (in_flight.load() == 2) saw_both++;
  });
  EXPECT_EQ(saw_both.load(), 2);
}

TEST(WorkerPool, ConcurrentCallersEachGetTheirWholeLoop) {
  // Eight callers share a pool of 2: one at a time gets the helper, the others run serially;
  // every caller's loop must still run each of its indices exactly once.
  WorkerPool pool(2);
  std::vector<std::thread> callers;
  std::atomic<int> failures{0};
  for (int c = 0; c < 8; ++c) {
    callers.emplace_back([&] {
      for (int rep = 0; rep < 200; ++rep) {
        std::vector<std::atomic<int>> hits(16);
        pool.run(16, [&](int i) { hits[static_cast<std::size_t>(i)]++; });
        for (auto& h : hits)
          if (h.load() != 1) failures++;
      }
    });
  }
  for (auto& t : callers) t.join();
  EXPECT_EQ(failures.load(), 0);
}

TEST(WorkerPool, AnExceptionReachesTheCallerAndThePoolStaysUsable) {
  WorkerPool pool(2);
  for (int bad : {0, 1, 63}) {
    EXPECT_THROW(pool.run(64,
                          [&](int i) {
                            if (i == bad) throw std::runtime_error("task failed");
                          }),
                 std::runtime_error);
  }
  std::atomic<int> sum{0};
  pool.run(100, [&](int i) { sum += i; });
  EXPECT_EQ(sum.load(), 4950);
}

TEST(WorkerPool, RefusesBadThreadCounts) {
  EXPECT_THROW(WorkerPool(0), std::invalid_argument);
  EXPECT_THROW(WorkerPool(65), std::invalid_argument);
}

SwarmState random_swarm(Rng& rng, int uavs, int gts, int eves) {
  SwarmState s;
  s.area_m = 500;
  for (int k = 0; k < uavs; ++k) {
    s.uav_positions.push_back({rng.uniform() * 500, rng.uniform() * 500});
    s.coverage_m.push_back(40 + 60 * rng.uniform());
    s.capacity.push_back(1 + k % 6);
  }
  for (int i = 0; i < gts; ++i) s.gts.push_back({rng.uniform() * 500, rng.uniform() * 500});
  for (int e = 0; e < eves; ++e) s.eves.push_back({rng.uniform() * 500, rng.uniform() * 500});
  return s;
}

TEST(SwarmProbabilities, ParallelMatchesEachActorRunAlone) {
  // Reference: a fresh engine per UAV on its own encoded observation (no shared workspaces), in
  // both layouts (v2: the GT claims computed once for the swarm, the velocities set).
  constexpr float kRelTol = 1e-5f;
  for (const TokenVersion version : {TokenVersion::kV1, TokenVersion::kV2}) {
    TokenLayout layout;
    layout.version = version;
    layout.speed_scale_mps = 25;
    ActorConfig config;
    config.features = layout.features();
    std::vector<std::shared_ptr<const ActorWeights>> pool_of_actors;
    for (int a = 0; a < 3; ++a) pool_of_actors.push_back(random_actor(config, 11 + a));
    WorkerPool pool(2);
    Rng rng(7);
    std::vector<VecF> probs;
    for (int trial = 0; trial < 20; ++trial) {
      const int K = 1 + trial % 10;
      SwarmState s = random_swarm(rng, K, trial * 5 % 60, trial % 4);
      for (int k = 0; k < K; ++k) s.previous_velocity_mps.push_back({25.0 * (k % 3 - 1), 4.0 * k});
      std::vector<std::shared_ptr<const ActorWeights>> actors;
      for (int k = 0; k < K; ++k) actors.push_back(pool_of_actors[(k + trial) % 3]);
      swarm_probabilities(s, actors, probs, layout, trial % 2 ? &pool : nullptr);
      ASSERT_GE(static_cast<int>(probs.size()), K);
      for (int k = 0; k < K; ++k) {
        TokenMatrix tok;
        encode_observation(s, k, tok, layout);
        ActorNetwork net(actors[static_cast<std::size_t>(k)]);
        VecF logits, want;
        net.logits(tok, logits);
        softmax(logits, want);
        const VecF& got = probs[static_cast<std::size_t>(k)];
        ASSERT_EQ(got.size(), want.size());
        EXPECT_NEAR(got.sum(), 1.0f, 1e-5f);
        for (int i = 0; i < want.size(); ++i)
          EXPECT_NEAR(got[i], want[i], kRelTol * std::max(want[i], 1e-3f))
              << layout.name() << " trial " << trial << " uav " << k << " action " << i;
      }
    }
  }
}

TEST(SwarmProbabilities, RefusesAMissingOrNullActor) {
  Rng rng(3);
  const SwarmState s = random_swarm(rng, 3, 5, 1);
  std::vector<VecF> probs;
  std::vector<std::shared_ptr<const ActorWeights>> two = {random_actor(ActorConfig{}, 1),
                                                          random_actor(ActorConfig{}, 2)};
  EXPECT_THROW(swarm_probabilities(s, two, probs), std::invalid_argument);
  two.push_back(nullptr);
  EXPECT_THROW(swarm_probabilities(s, two, probs), std::invalid_argument);
}

}  // namespace
