// hetuav: the offline command-line tool (thin: all logic lives in the libraries).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>

#include "hetuav/api/errors.hpp"
#include "hetuav/cli/commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{"hetuav: secrecy precoding and trajectories for heterogeneous UAV swarms"};
  app.require_subcommand(1);
  hetuav::cli::register_commands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return hetuav::cli::run_selected(app);
}
