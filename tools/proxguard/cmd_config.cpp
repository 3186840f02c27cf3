// proxguard config check FILE [--set KEY=VALUE ...] | proxguard config schema [--markdown]
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"
#include "proxguard/config/config.hpp"
#include "proxguard/core/error.hpp"

namespace proxguard::tool {

namespace {

int usage() {
  std::fprintf(stderr,
               "usage: proxguard config check FILE [--set KEY=VALUE ...]\n"
               "       proxguard config schema [--markdown]\n");
  return 2;
}

int print_schema(bool markdown) {
  const auto rows = config_schema();
  if (markdown) {
    std::cout
        << "| key | type | unit | default | rule | run time | description |\n|---|---|---|---|---|---|---|\n";
    for (const auto& r : rows) {
      std::cout << "| `" << r.key << "` | " << r.type << " | " << r.unit << " | `" << r.default_value
                << "` | " << r.rule << " | " << (r.runtime ? "yes" : "restart") << " | " << r.doc << " |\n";
    }
  } else {
    for (const auto& r : rows) {
      std::cout << r.key << "\t" << r.type << "\t" << r.unit << "\t" << r.default_value << "\t" << r.rule
                << "\t" << (r.runtime ? "runtime" : "restart") << "\t" << r.doc << "\n";
    }
  }
  return 0;
}

}  // namespace

int cmd_config(int argc, char** argv) {
  if (argc < 2) return usage();
  const std::string verb = argv[1];
  if (verb == "schema") return print_schema(argc > 2 && std::string(argv[2]) == "--markdown");
  if (verb != "check") return usage();
  std::string file;
  std::vector<Override> overrides;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--set" && i + 1 < argc) {
      overrides.push_back(parse_override(argv[++i]));
    } else if (a.rfind("--set=", 0) == 0) {
      overrides.push_back(parse_override(a.substr(6)));
    } else if (!a.empty() && a[0] == '-') {
      return usage();
    } else if (file.empty()) {
      file = a;
    } else {
      return usage();
    }
  }
  if (file.empty()) return usage();
  try {
    const Config cfg = load_config(file, overrides);
    std::cout << dump_config(cfg);
    return 0;
  } catch (const ConfigError& e) {
    std::cerr << e.what() << "\n";
    return 1;
  }
}

}  // namespace proxguard::tool
