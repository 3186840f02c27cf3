// proxguard: offline multi-tool (config check, classify, kin, simulate, bench, calibrate).
#include <cstdio>
#include <exception>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"

int main(int argc, char** argv) {
  namespace tool = proxguard::tool;
  namespace cli = proxguard::cli;
  CLI::App app{"proxguard: offline tools (configuration, classification, kinematics, simulation, benchmarks)",
               "proxguard"};
  cli::init_app(app);
  app.require_subcommand(1);
  const std::vector<tool::Command> commands = {
      tool::add_config_command(app),    tool::add_classify_command(app), tool::add_bench_command(app),
      tool::add_calibrate_command(app), tool::add_kin_command(app),      tool::add_simulate_command(app),
      tool::add_study_command(app),     tool::add_view_command(app),     tool::add_coverage_command(app),
  };
  if (const auto code = cli::parse(app, argc, argv)) return *code;
  for (const auto& c : commands) {
    if (!c.app->parsed()) continue;
    try {
      return c.run();
    } catch (const cli::UsageError& e) {
      return cli::usage_error(*c.app, e.what());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "proxguard %s: %s\n", c.app->get_name().c_str(), e.what());
      return 1;
    }
  }
  return cli::usage_error(app, "no command");
}
