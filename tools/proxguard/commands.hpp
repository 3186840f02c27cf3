// Subcommands of the `proxguard` multi-tool. Each add_* declares its subcommand's options on
// `parent` (tools/common/cli.hpp) and returns what runs it once the command line is parsed. A
// run returns the process exit code (0 ok, 1 rejected input or failed check) and throws
// cli::UsageError for a rule between options (exit 2). Not real-time code.
#pragma once

#include <functional>

namespace CLI {
class App;
}

namespace proxguard::tool {

struct Command {
  CLI::App* app = nullptr;  ///< the subcommand (owned by the parent App)
  std::function<int()> run;
};

Command add_config_command(CLI::App& parent);
Command add_classify_command(CLI::App& parent);
Command add_bench_command(CLI::App& parent);
Command add_kin_command(CLI::App& parent);
Command add_calibrate_command(CLI::App& parent);
Command add_simulate_command(CLI::App& parent);
Command add_study_command(CLI::App& parent);
Command add_view_command(CLI::App& parent);
Command add_coverage_command(CLI::App& parent);

}  // namespace proxguard::tool
