// proxguard: offline multi-tool (config check, classify, kin, simulate, bench, calibrate).
#include <cstdio>
#include <cstring>
#include <exception>
#include <string_view>

#include "commands.hpp"

namespace {

struct Command {
  const char* name;
  int (*run)(int, char**);
  const char* help;
};

constexpr Command kCommands[] = {
    {"config", proxguard::tool::cmd_config,
     "config check FILE [--set KEY=VALUE ...]: validate, print the effective config"},
    {"classify", proxguard::tool::cmd_classify,
     "classify --config FILE --depth FILE --joints q1,...,qn [--json] [--out-png F] [--out-ply F]: label a "
     "depth frame"},
    {"bench", proxguard::tool::cmd_bench, "bench [--case NAME] [--iterations N] --json: hot-path benchmarks"},
    {"calibrate", proxguard::tool::cmd_calibrate,
     "calibrate --depth FILE [--config FILE] [--format F] [--out-png FILE]: sensor roll/pitch/height from a "
     "plane"},
    {"kin", proxguard::tool::cmd_kin,
     "kin (--robot FILE | --config FILE) --joints q1,...,qn [--json]: FK, flange Jacobian, cylinder frames"},
    {"simulate", proxguard::tool::cmd_simulate,
     "simulate --config FILE --scenario FILE [--baseline none|repulsive|full] [--seed N] [--json]: closed "
     "loop"},
};

void usage(std::FILE* out) {
  std::fprintf(out, "usage: proxguard COMMAND [ARGS...]\n\ncommands:\n");
  for (const auto& c : kCommands) std::fprintf(out, "  %-10s %s\n", c.name, c.help);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    usage(stderr);
    return 2;
  }
  const std::string_view name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    usage(stdout);
    return 0;
  }
  for (const auto& c : kCommands) {
    if (name == c.name) {
      try {
        return c.run(argc - 1, argv + 1);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "proxguard %s: %s\n", c.name, e.what());
        return 1;
      }
    }
  }
  std::fprintf(stderr, "proxguard: unknown command '%s'\n", argv[1]);
  usage(stderr);
  return 2;
}
