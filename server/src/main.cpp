// hetuav-server: flags/env -> ServerConfig -> Service. SIGTERM/SIGINT drain and exit 0; SIGHUP
// reloads policies and scenarios. The signal handler only writes the signal number to a pipe
// (async-signal-safe); a thread reads it and acts. (sigwait alone is not enough: OpenBLAS starts
// threads before main, and a process signal may land on one of them.)
#include <fcntl.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <iostream>
#include <thread>

#include "hetuav/server/service.hpp"

namespace {

int g_signal_pipe[2] = {-1, -1};

extern "C" void on_signal(int sig) {
  const int saved = errno;
  const unsigned char b = static_cast<unsigned char>(sig);
  [[maybe_unused]] const auto n = ::write(g_signal_pipe[1], &b, 1);
  errno = saved;
}

void install(int sig) {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  ::sigaction(sig, &sa, nullptr);
}

}  // namespace

int main(int argc, char** argv) {
  hetuav::server::ServerConfig config;
  CLI::App app{"hetuav-server: S2DC secrecy precoding and swarm planning over HTTP"};
  hetuav::server::add_server_options(app, config);
  std::string probe_path;
  app.add_option("--probe", probe_path,
                 "Do not serve: GET this path (e.g. /readyz) of the server at --host/--port and "
                 "exit 0 if it answers 200 (container health checks)");
  CLI11_PARSE(app, argc, argv);
  if (!probe_path.empty()) return hetuav::server::probe(config, probe_path);

  if (::pipe2(g_signal_pipe, O_CLOEXEC) != 0) {
    std::cerr << "hetuav-server: cannot create the signal pipe\n";
    return 1;
  }
  std::signal(SIGPIPE, SIG_IGN);
  install(SIGTERM);
  install(SIGINT);
  install(SIGHUP);

  try {
    hetuav::server::Service service(config);
    service.bind();
    std::thread waiter([&] {
      for (;;) {
        unsigned char sig = 0;
        const auto n = ::read(g_signal_pipe[0], &sig, 1);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) return;
        if (sig == SIGHUP) {
          service.reload();
          continue;
        }
        // SIGTERM, SIGINT, or 0 when the listener failed. Requests still in flight after the
        // drain timeout (a solve that does not end) would keep run() joining its workers: the
        // process exits now, as the drain timeout promises.
        if (service.shutdown() > 0) std::_Exit(0);
        return;
      }
    });
    const bool ok = service.run();
    if (!ok) {
      std::cerr << "hetuav-server: listener failed\n";
      on_signal(0);
    }
    waiter.join();
    return ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::cerr << "hetuav-server: " << e.what() << "\n";
    return 1;
  }
}
