// The client library and the harness against the real service, in-process on an ephemeral
// port: typed calls give exactly what the core computes locally, retries honour Retry-After
// and stop after their budget, a dead server is a clear error, and hetuav-sim gives the same
// metrics through the service as --local.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "hetuav/api/client_json.hpp"
#include "hetuav/api/plan_json.hpp"
#include "hetuav/api/scenario_json.hpp"
#include "hetuav/client/client.hpp"
#include "hetuav/client/sim.hpp"
#include "hetuav/planning/environment.hpp"
#include "hetuav/precoding/baselines.hpp"
#include "hetuav/server/service.hpp"
#include "hetuav/testing/random_problem.hpp"

namespace {

namespace fs = std::filesystem;
using hetuav::client::Client;
using hetuav::client::ClientError;
using hetuav::client::ClientOptions;
using Clock = std::chrono::steady_clock;

// A live service for one test.
class LiveServer {
 public:
  explicit LiveServer(hetuav::server::ServerConfig cfg = {}) {
    cfg.port = 0;
    // The service caps every solve at its maximum deadline (10 s by default) while a local
    // precoder has none: under a sanitizer an S2DC solve can take longer, and the results
    // compared here must not depend on timing.
    cfg.max_deadline_ms = 3.6e6;
    cfg.log_level = "warn";
    cfg.access_log = false;
    if (cfg.policies_dir.empty()) cfg.policies_dir = HETUAV_TEST_POLICY_DIR;
    service_ = std::make_unique<hetuav::server::Service>(cfg);
    port_ = service_->bind();
    thread_ = std::thread([this] { service_->run(); });
  }
  ~LiveServer() { stop(); }
  void stop() {
    if (thread_.joinable()) {
      service_->shutdown();
      thread_.join();
    }
  }
  std::string url(const char* scheme = "http") const {
    return std::string(scheme) + "://127.0.0.1:" + std::to_string(port_);
  }

 private:
  std::unique_ptr<hetuav::server::Service> service_;
  std::thread thread_;
  int port_ = 0;
};

hetuav::Scenario scenario(const std::string& name) {
  return hetuav::api::resolve_scenario(name, HETUAV_SCENARIOS_DIR);
}

// Slot 0 of a scenario's episode (channels of seed 30), as the environment builds it.
hetuav::PrecodingProblem slot_problem(const std::string& name) {
  const auto sc = scenario(name);
  hetuav::Environment env(sc, std::make_shared<hetuav::MrtPrecoder>());
  env.reset(30);
  std::vector<hetuav::Vec2> pos;
  for (const auto& u : sc.uavs) pos.push_back(u.position);
  return env.problem_at(pos, 0);
}

ClientOptions fast(const std::string& url) {
  ClientOptions o;
  o.base_url = url;
  o.backoff_initial_ms = 10;
  o.backoff_max_ms = 50;
  o.jitter_seed = 1;
  return o;
}

TEST(Client, PrecodeThroughTheServiceEqualsTheLocalPrecoder) {
  LiveServer srv;
  Client c(fast(srv.url()));
  const auto problem = slot_problem("paper-4uav");
  for (const std::string method : {"mrt", "zf", "s2dc"}) {
    hetuav::MethodOptions mo;
    const auto remote = c.precode(problem, method, mo);
    ASSERT_TRUE(remote.ok()) << remote.error().message();
    const auto local = hetuav::make_precoder(method, mo)->precode(problem, nullptr);
    const auto& r = remote.value();
    EXPECT_EQ(r.method, method);
    EXPECT_EQ(r.status, local.status);
    // Same problem, same code: bit-identical precoders and objective.
    EXPECT_EQ(r.evaluation.objective, local.evaluation.objective) << method;
    ASSERT_EQ(r.precoders.size(), local.precoders.size());
    for (std::size_t k = 0; k < r.precoders.size(); ++k) {
      EXPECT_EQ(r.precoders[k].common, local.precoders[k].common);
      ASSERT_EQ(r.precoders[k].priv.size(), local.precoders[k].priv.size());
      for (std::size_t s = 0; s < r.precoders[k].priv.size(); ++s)
        EXPECT_EQ(r.precoders[k].priv[s], local.precoders[k].priv[s]);
    }
  }
}

TEST(Client, EvaluateAndPlanMatchTheCore) {
  LiveServer srv;
  Client c(fast(srv.url()));
  const auto problem = slot_problem("paper-4uav");
  const auto w = hetuav::MrtPrecoder().precode(problem, nullptr).precoders;
  const auto ev = c.evaluate(problem, w);
  ASSERT_TRUE(ev.ok()) << ev.error().message();
  const auto local = hetuav::evaluate(problem, w);
  EXPECT_EQ(ev.value().objective_bps_hz, local.objective);
  EXPECT_EQ(ev.value().sum_secrecy_bps_hz, local.sum_secrecy);
  EXPECT_EQ(ev.value().served, local.served);

  const auto sc = scenario("paper-4uav");
  hetuav::api::PlanRequest pr;
  pr.policy = "testpol";
  std::vector<hetuav::Vec2> start;
  for (const auto& u : sc.uavs) start.push_back(u.position);
  pr.state = hetuav::swarm_state(sc, start);
  const auto plan = c.plan(pr);
  ASSERT_TRUE(plan.ok()) << plan.error().message();
  const auto reg = hetuav::api::PolicyRegistry::load_dir(HETUAV_TEST_POLICY_DIR);
  const auto want = hetuav::api::parse_plan_response(hetuav::api::plan(reg, pr));
  ASSERT_EQ(plan.value().actions.size(), 4u);
  for (std::size_t k = 0; k < 4; ++k) {
    EXPECT_EQ(plan.value().actions[k].action, want.actions[k].action);
    EXPECT_EQ(plan.value().actions[k].probabilities, want.actions[k].probabilities);
  }
  EXPECT_EQ(plan.value().policy_sha256, want.policy_sha256);
}

TEST(Client, PoliciesAndScenariosAreTyped) {
  LiveServer srv;
  Client c(fast(srv.url()));
  const auto policies = c.policies();
  ASSERT_TRUE(policies.ok()) << policies.error().message();
  const auto reg = hetuav::api::PolicyRegistry::load_dir(HETUAV_TEST_POLICY_DIR);
  ASSERT_EQ(policies.value().size(), reg.names().size());
  const hetuav::api::PolicyInfo& p = policies.value().front();
  const hetuav::api::Policy* want = reg.find(p.name);
  ASSERT_NE(want, nullptr) << p.name;
  EXPECT_EQ(p.sha256, want->sha256);
  EXPECT_EQ(p.agents, static_cast<int>(want->agents.size()));
  EXPECT_EQ(p.uav_agent, want->uav_agent);
  EXPECT_EQ(p.actions, want->config.actions);
  EXPECT_EQ(p.speed_levels_mps, want->speed_levels_mps);
  EXPECT_EQ(p.coupled, want->codebook > 0);

  const auto sc = c.scenario("paper-4uav");
  ASSERT_TRUE(sc.ok()) << sc.error().message();
  const auto local = scenario("paper-4uav");
  ASSERT_EQ(sc.value().uavs.size(), local.uavs.size());
  for (std::size_t k = 0; k < local.uavs.size(); ++k) {
    EXPECT_EQ(sc.value().uavs[k].position.x(), local.uavs[k].position.x());
    EXPECT_EQ(sc.value().uavs[k].capacity, local.uavs[k].capacity);
  }
  EXPECT_EQ(sc.value().gts.size(), local.gts.size());
  EXPECT_EQ(sc.value().eves.size(), local.eves.size());
  EXPECT_EQ(sc.value().params.slots, local.params.slots);
}

TEST(Client, HttpErrorsCarryCodeAndPointerWithoutRetrying) {
  LiveServer srv;
  Client c(fast(srv.url()));
  const std::string bad = R"({"uavs": []})";
  const auto r = c.call("POST", "/v1/precode", &bad);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ClientError::Kind::kHttp);
  EXPECT_EQ(r.error().status, 400);
  EXPECT_EQ(r.error().code, "invalid_dimension");
  EXPECT_EQ(r.error().pointer, "/uavs");
  EXPECT_EQ(r.error().attempts, 1);
  EXPECT_NE(r.error().message().find("/uavs"), std::string::npos);
  const auto unknown = c.scenario("nope");
  ASSERT_FALSE(unknown.ok());
  EXPECT_EQ(unknown.error().code, "unknown_scenario");
}

TEST(Client, RetriesStopAfterTheBudgetWithAClearConnectionError) {
  // A port nobody listens on (bound, then closed).
  int port = 0;
  {
    LiveServer srv;
    port = std::stoi(srv.url().substr(srv.url().rfind(':') + 1));
  }
  auto o = fast("http://127.0.0.1:" + std::to_string(port));
  o.max_attempts = 3;
  Client c(o);
  const auto t0 = Clock::now();
  const auto r = c.live();
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ClientError::Kind::kConnection);
  EXPECT_EQ(r.error().attempts, 3);
  EXPECT_EQ(c.stats().retries, 2u);
  EXPECT_LT(s, 2.0);
  EXPECT_NE(r.error().message().find("3 attempts"), std::string::npos) << r.error().message();
}

TEST(Client, SaturatedServiceRetryAfterIsHonoured) {
  hetuav::server::ServerConfig cfg;
  cfg.solver_workers = 1;
  cfg.solver_queue = 0;
  LiveServer srv(cfg);
  const auto problem = slot_problem("paper-4uav");
  // One long solve holds the only worker: population instance 76 (4 UAVs, M = 4,
  // 18 GTs) takes seconds, so its 2.5 s deadline ends it. (A paper-4uav slot-0 problem took
  // ~0.3 s on a fast machine and sometimes freed the worker before the request below.)
  const auto long_problem = hetuav::random_precoding_problem(7000 + 76);
  std::thread busy([&] {
    Client c(fast(srv.url()));
    hetuav::MethodOptions mo;
    mo.deadline_ms = 2500;
    const auto r = c.precode(long_problem, "s2dc", mo);
    EXPECT_TRUE(r.ok());
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  // No retries: the 503 comes back at once with its Retry-After.
  auto once = fast(srv.url());
  once.max_attempts = 1;
  Client c1(once);
  const auto t0 = Clock::now();
  const auto r1 = c1.precode(problem, "s2dc");
  const double s1 = std::chrono::duration<double>(Clock::now() - t0).count();
  ASSERT_FALSE(r1.ok());
  EXPECT_EQ(r1.error().kind, ClientError::Kind::kSaturated);
  EXPECT_EQ(r1.error().status, 503);
  EXPECT_LT(s1, 0.5);
  // With retries: waits at least the Retry-After (>= 1 s), then succeeds.
  Client c2(fast(srv.url()));
  const auto t1 = Clock::now();
  hetuav::MethodOptions quick;
  quick.deadline_ms = 300;
  const auto r2 = c2.precode(problem, "s2dc", quick);
  const double s2 = std::chrono::duration<double>(Clock::now() - t1).count();
  busy.join();
  ASSERT_TRUE(r2.ok()) << r2.error().message();
  EXPECT_GE(c2.stats().saturated, 1u);
  EXPECT_GE(s2, 1.0);
}

TEST(Client, OptionsAreValidated) {
  for (const std::string url :
       {"127.0.0.1:8080", "ftp://x:1", "http://:80", "http://h:99999", "http://h:80/path"}) {
    ClientOptions o;
    o.base_url = url;
    EXPECT_THROW(Client{o}, std::invalid_argument) << url;
  }
  ClientOptions o;
  o.max_attempts = 0;
  EXPECT_THROW(Client{o}, std::invalid_argument);
  o = {};
  o.ca_cert_file = "/nonexistent/ca.pem";
  EXPECT_THROW(Client{o}, std::invalid_argument);
  o = {};
  o.api_key = "two\nlines";
  EXPECT_THROW(Client{o}, std::invalid_argument);
}

// The client over https, verified with the test CA, sending its key; refused without the key,
// and refusing a certificate it cannot verify without retrying.
TEST(Client, TlsAndApiKeyAgainstASecuredService) {
  const fs::path dir =
      fs::temp_directory_path() / ("hetuav-client-tls-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "keys") << "client-test-key-0123456789\n";
  hetuav::server::ServerConfig cfg;
  cfg.tls_cert = std::string(HETUAV_TEST_TLS_DIR) + "/server.pem";
  cfg.tls_key = std::string(HETUAV_TEST_TLS_DIR) + "/server.key";
  cfg.api_keys_file = (dir / "keys").string();
  LiveServer srv(cfg);
  ClientOptions o = fast(srv.url("https"));
  o.ca_cert_file = std::string(HETUAV_TEST_TLS_DIR) + "/ca.pem";
  o.api_key = "client-test-key-0123456789";
  const auto policies = Client(o).policies();
  ASSERT_TRUE(policies.ok()) << policies.error().message();
  EXPECT_FALSE(policies.value().empty());

  o.api_key.clear();
  const auto refused = Client(o).policies();
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().status, 401);
  EXPECT_EQ(refused.error().code, "unauthorized");

  o.ca_cert_file = std::string(HETUAV_TEST_TLS_DIR) + "/other-ca.pem";
  const auto untrusted = Client(o).live();
  ASSERT_FALSE(untrusted.ok());
  EXPECT_EQ(untrusted.error().kind, ClientError::Kind::kConnection);
  EXPECT_EQ(untrusted.error().attempts, 1);
  fs::remove_all(dir);
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Rows without their timing fields.
std::string rows_without_times(const fs::path& p) {
  std::stringstream in(slurp(p)), out;
  std::string line;
  while (std::getline(in, line)) {
    auto j = nlohmann::json::parse(line);
    for (const char* k : {"precode_ms", "solver_ms", "plan_ms"}) j.erase(k);
    out << j.dump() << "\n";
  }
  return out.str();
}

TEST(Sim, ServiceAndLocalGiveIdenticalEpisodes) {
  LiveServer srv;
  const fs::path tmp = fs::temp_directory_path() / "hetuav-sim-test";
  fs::remove_all(tmp);
  hetuav::client::SimOptions o;
  o.scenario = "paper-4uav";
  o.scenarios_dir = HETUAV_SCENARIOS_DIR;
  o.seeds = {30};
  o.methods = {"policy", "random"};
  o.policy = "testpol";
  o.policies_dir = HETUAV_TEST_POLICY_DIR;
  o.slots = 3;
  // The test is about local == service, not S2DC's optimum: a small DC budget keeps each call
  // far inside the client's 60 s timeout under the sanitizers on a loaded machine.
  o.max_iterations = 8;
  o.progress = false;
  std::ostringstream log;
  o.out_dir = (tmp / "local").string();
  const auto local = hetuav::client::run_sim(o, log);
  o.server = srv.url();
  o.out_dir = (tmp / "server").string();
  const auto remote = hetuav::client::run_sim(o, log);
  ASSERT_EQ(local.size(), 2u);
  ASSERT_EQ(remote.size(), 2u);
  for (std::size_t i = 0; i < local.size(); ++i) {
    EXPECT_EQ(local[i].cumulative_secrecy_bps_hz, remote[i].cumulative_secrecy_bps_hz);
    EXPECT_EQ(local[i].energy_j, remote[i].energy_j);
    EXPECT_EQ(local[i].reward, remote[i].reward);
    EXPECT_GT(local[i].cumulative_secrecy_bps_hz, 0.0);
    const std::string f = local[i].method + "-seed" + std::to_string(local[i].seed) + ".jsonl";
    EXPECT_EQ(rows_without_times(tmp / "local" / f), rows_without_times(tmp / "server" / f));
  }
  const auto summary = nlohmann::json::parse(slurp(tmp / "server" / "summary.json"));
  EXPECT_EQ(summary["mode"], "server");
  EXPECT_EQ(summary["runs"].size(), 2u);
  for (const char* k :
       {"cumulative_secrecy_bps_hz", "energy_j", "reward", "collisions", "out_of_area", "wall_s"})
    EXPECT_TRUE(summary["runs"][0].contains(k)) << k;
  EXPECT_NE(slurp(tmp / "server" / "summary.md").find("| policy | 1 |"), std::string::npos);
}

TEST(Sim, MethodsAreValidated) {
  auto error_of = [](std::vector<std::string> methods, std::string policy) -> std::string {
    hetuav::client::SimOptions o;
    o.methods = std::move(methods);
    o.policy = std::move(policy);
    o.server = "http://127.0.0.1:1";
    try {
      o.validate();
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "accepted";
  };
  EXPECT_EQ(error_of({"policy:paper-4uav", "expert"}, ""), "accepted");
  EXPECT_NE(error_of({"policy:"}, "").find("needs --policy NAME (or use policy:NAME)"),
            std::string::npos);
  EXPECT_NE(error_of({"policy"}, "").find("needs --policy NAME"), std::string::npos);
  EXPECT_NE(error_of({"polisy:x"}, "")
                .find("unknown method 'polisy:x' (available: policy, "
                      "policy:NAME, expert, sca, hover, random)"),
            std::string::npos);
}

TEST(Sim, ServerKilledMidEpisodeIsAClearErrorNotAHang) {
  auto srv = std::make_unique<LiveServer>();
  hetuav::client::SimOptions o;
  o.scenario = "paper-4uav";
  o.scenarios_dir = HETUAV_SCENARIOS_DIR;
  o.methods = {"hover"};
  o.slots = 40;
  o.precoder = "s2dc";
  o.server = srv->url();
  o.progress = false;
  o.out_dir = (fs::temp_directory_path() / "hetuav-sim-kill").string();
  std::thread killer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    srv->stop();
  });
  std::ostringstream log;
  const auto t0 = Clock::now();
  try {
    hetuav::client::run_sim(o, log);
    ADD_FAILURE() << "the episode finished although the server was stopped";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("/v1/precode failed at slot"), std::string::npos) << m;
    EXPECT_NE(m.find("connection error"), std::string::npos) << m;
  }
  killer.join();
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 60.0);
}

}  // namespace
