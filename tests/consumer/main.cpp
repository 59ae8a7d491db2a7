// toy_sim URL: one short paper-like episode whose precoding runs on the service.
#include <hetuav/client/client.hpp>
#include <hetuav/model/scenario.hpp>
#include <hetuav/planning/environment.hpp>
#include <hetuav/planning/simple_policies.hpp>
#include <iostream>
#include <memory>

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: toy_sim http://127.0.0.1:8080\n";
    return 2;
  }
  hetuav::client::ClientOptions o;
  o.base_url = argv[1];
  auto client = std::make_shared<hetuav::client::Client>(o);
  const auto ready = client->ready();
  if (!ready.ok() || !ready.value()) {
    std::cerr << "service not ready: " << (ready.ok() ? "draining" : ready.error().message())
              << "\n";
    return 1;
  }
  hetuav::Scenario sc = hetuav::make_builtin_scenario("paper-4uav", 30);
  sc.params.slots = 3;
  hetuav::MethodOptions mo;
  mo.deadline_ms = 2000;
  hetuav::Environment env(sc, std::make_shared<hetuav::client::RemotePrecoder>(client, "s2dc", mo));
  env.reset(30);
  try {
    while (!env.done()) {
      const auto r = env.step(hetuav::random_actions(env.action_space(), 4, 30, env.state().slot));
      std::cout << "slot " << r.slot << ": served " << r.served << ", F " << r.objective << " ("
                << to_string(r.precode.status) << ")\n";
    }
  } catch (const hetuav::client::RemoteError& e) {
    std::cerr << "precoding failed: " << e.what() << "\n";
    return 1;
  }
  std::cout << "episode: cumulative secrecy " << env.totals().cumulative_secrecy << " b/s/Hz over "
            << client->stats().requests << " requests\n";
  return 0;
}
