// proxguard config check FILE [--set KEY=VALUE ...] | proxguard config schema [--markdown]
// `config check` loads FILE exactly as proxguardd does at start (config file, sim scenario,
// overrides file, --set: load_effective_config) and applies the same start rules
// (validate_for_start), then prints every key with where its value came from.
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"
#include "proxguard/config/config.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/sim/effective_config.hpp"

namespace proxguard::tool {

namespace {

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

Command add_config_command(CLI::App& parent) {
  struct Options {
    std::string file;
    std::vector<Override> overrides;
    bool markdown = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* app =
      parent.add_subcommand("config", "validate a config, print the effective config or the schema");
  app->require_subcommand(1);
  CLI::App* check = app->add_subcommand("check",
                                        "validate FILE as proxguardd does at start, print the effective "
                                        "config (every key, where it came from)");
  check->add_option("FILE", o->file, "configuration file (YAML)")->required();
  cli::add_set(*check, o->overrides);
  CLI::App* schema =
      app->add_subcommand("schema", "print the schema (key, type, unit, default, rule, run time)");
  schema->add_flag("--markdown", o->markdown, "as a Markdown table (docs/configuration.md)");
  return {app, [o, schema]() -> int {
            if (schema->parsed()) return print_schema(o->markdown);
            try {
              const Config cfg = load_effective_config(o->file, o->overrides);
              (void)validate_for_start(cfg);
              std::cout << dump_config(cfg, true);
              std::cout << "\n# overrides file: " << cfg.control_socket.overrides_file.string()
                        << (cfg.overrides_loaded.empty() ? " (absent)" : " (read)") << "\n";
              const auto scenario = scenario_overrides(cfg);
              if (!scenario.empty()) {
                std::cout << "# the scenario " << cfg.sensor().sim_scenario.string()
                          << " sets (sensor.source is sim; edits of these keys in the config file have no "
                             "effect):\n";
                for (const auto& [key, src] : scenario)
                  std::cout << "#   " << key << " = " << src.value << "  (" << src.where
                            << (src.replaced.empty() ? "" : "; replaces " + src.replaced) << ")\n";
              }
              return 0;
            } catch (const ConfigError& e) {
              std::cerr << e.what() << "\n";
              return 1;
            }
          }};
}

}  // namespace proxguard::tool
