// Inference allocates nothing after warm-up: this executable compiles the actor and the
// observation encoder itself with EIGEN_RUNTIME_NO_MALLOC (and assertions on), so any Eigen
// heap allocation while malloc is forbidden aborts the test. It also replaces the global
// operator new with a counting one, for what Eigen's check does not see (the worker pool and
// the standard containers).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <memory>
#include <new>
#include <random>

#include "hetuav/policy/actor.hpp"
#include "hetuav/policy/observation.hpp"
#include "hetuav/runtime/worker_pool.hpp"

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_news{0};
}  // namespace

// Not inlined: GCC's -Wmismatched-new-delete would otherwise see free() of a pointer from
// operator new at the call sites (this pair is matched: malloc and free underneath).
__attribute__((noinline)) void* operator new(std::size_t n) {
  if (g_counting.load(std::memory_order_relaxed)) g_news++;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
__attribute__((noinline)) void operator delete(void* p) noexcept { std::free(p); }
__attribute__((noinline)) void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace {

// Counts operator new calls (any thread) while alive.
struct CountNews {
  CountNews() {
    g_news = 0;
    g_counting = true;
  }
  ~CountNews() { g_counting = false; }
  long count() const { return g_news.load(); }
};

using namespace hetuav;

std::shared_ptr<ActorWeights> random_weights(std::uint64_t seed, int features = kTokenFeatures) {
  auto w = std::make_shared<ActorWeights>();
  w->config.features = features;
  allocate_actor(*w);
  std::mt19937 rng(static_cast<unsigned>(seed));
  std::normal_distribution<float> n(0.0f, 0.1f);
  for (const auto& spec : actor_tensor_specs(w->config)) {
    float* p = actor_tensor_data(*w, spec.name);
    std::size_t size = 1;
    for (int d : spec.shape) size *= static_cast<std::size_t>(d);
    for (std::size_t i = 0; i < size; ++i) p[i] = n(rng);
  }
  return w;
}

SwarmState swarm(int uavs, int gts, int eves) {
  SwarmState s;
  s.area_m = 400;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 400);
  for (int k = 0; k < uavs; ++k) {
    s.uav_positions.push_back({u(rng), u(rng)});
    s.coverage_m.push_back(50 + k);
    s.capacity.push_back(5);
  }
  for (int i = 0; i < gts; ++i) s.gts.push_back({u(rng), u(rng)});
  for (int e = 0; e < eves; ++e) s.eves.push_back({u(rng), u(rng)});
  return s;
}

TEST(NoMalloc, InferenceAfterWarmUpAllocatesNothing) {
  ActorNetwork net(random_weights(1));
  const SwarmState big = swarm(10, 100, 5), small = swarm(4, 32, 5);
  TokenMatrix tok;
  VecF logits, probs;
  // Warm-up at the largest size: workspaces, token matrix and outputs reach their capacity.
  net.logits(tok.topRows(encode_observation_into(big, 0, tok)), logits);
  softmax(logits, probs);
  Eigen::internal::set_is_malloc_allowed(false);
  for (const SwarmState* s : {&big, &small, &big}) {
    for (int k = 0; k < static_cast<int>(s->uav_positions.size()); ++k) {
      const int n = encode_observation_into(*s, k, tok);
      net.logits(tok.topRows(n), logits);
      softmax(logits, probs);
    }
  }
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_NEAR(probs.sum(), 1.0f, 1e-5f);
}

TEST(NoMalloc, SwarmProbabilitiesAfterWarmUpAllocatesNothing) {
  const std::vector<std::shared_ptr<const ActorWeights>> actors = {
      random_weights(1), random_weights(2), random_weights(1), random_weights(3)};
  const SwarmState big = swarm(4, 100, 5), small = swarm(4, 20, 2);
  std::vector<VecF> probs;
  swarm_probabilities(big, actors, probs);
  long news = 0;
  {
    CountNews count;
    Eigen::internal::set_is_malloc_allowed(false);
    for (const SwarmState* s : {&small, &big, &small}) swarm_probabilities(*s, actors, probs);
    Eigen::internal::set_is_malloc_allowed(true);
    news = count.count();
  }
  EXPECT_EQ(news, 0);
  EXPECT_NEAR(probs[3].sum(), 1.0f, 1e-5f);
}

// v2 tokens add the GT claims (per-thread storage that only grows) and previous velocities:
// after warm-up on the largest swarm, fewer UAVs and other capacities allocate nothing either.
TEST(NoMalloc, V2SwarmProbabilitiesAfterWarmUpAllocatesNothing) {
  const auto actor = random_weights(1, kTokenFeaturesV2);
  auto actors_for = [&](const SwarmState& s) {
    return std::vector<std::shared_ptr<const ActorWeights>>(s.uav_positions.size(), actor);
  };
  SwarmState big = swarm(10, 100, 5), small = swarm(4, 20, 2), mid = swarm(6, 60, 3);
  big.previous_velocity_mps.assign(10, Vec2(25, 0));
  small.capacity = {50, 0, 0, 0};  // one UAV claims every GT
  mid.capacity.assign(6, 9);
  mid.previous_velocity_mps.assign(6, Vec2(0, -4));
  const auto a_big = actors_for(big), a_small = actors_for(small), a_mid = actors_for(mid);
  TokenLayout v2;
  v2.version = TokenVersion::kV2;
  v2.speed_scale_mps = 25;
  std::vector<VecF> probs;
  swarm_probabilities(big, a_big, probs, v2);
  long news = 0;
  {
    CountNews count;
    Eigen::internal::set_is_malloc_allowed(false);
    for (int round = 0; round < 2; ++round) {
      swarm_probabilities(small, a_small, probs, v2);
      swarm_probabilities(big, a_big, probs, v2);
      swarm_probabilities(mid, a_mid, probs, v2);
    }
    Eigen::internal::set_is_malloc_allowed(true);
    news = count.count();
  }
  EXPECT_EQ(news, 0);
  EXPECT_NEAR(probs[5].sum(), 1.0f, 1e-5f);
  // A v1 actor under the v2 layout is refused, not run on the wrong columns.
  auto mixed = a_small;
  mixed[0] = random_weights(1);
  EXPECT_THROW(swarm_probabilities(small, mixed, probs, v2), std::invalid_argument);
}

TEST(NoMalloc, WorkerPoolRunAllocatesNothing) {
  WorkerPool pool(2);
  std::atomic<int> sum{0};
  auto f = [&](int i) { sum += i; };
  pool.run(64, f);  // warm-up: the helper thread is started and has run once
  long news = 0;
  {
    CountNews count;
    for (int rep = 0; rep < 100; ++rep) pool.run(64, f);
    news = count.count();
  }
  EXPECT_EQ(news, 0);
  EXPECT_EQ(sum.load(), 101 * 2016);
}

TEST(NoMalloc, TheCountingOperatorNewSeesAnAllocation) {
  long news = 0;
  {
    CountNews count;
    auto p = std::make_unique<std::vector<int>>(100);
    news = count.count();
  }
  EXPECT_GE(news, 2);
}

TEST(NoMalloc, TheCheckItselfCatchesAnAllocation) {
  // Death test: an Eigen allocation while forbidden must abort (so the test above can fail).
  EXPECT_DEATH(
      {
        Eigen::internal::set_is_malloc_allowed(false);
        Eigen::MatrixXf m(64, 64);
        m.setZero();
      },
      "");
}

}  // namespace
